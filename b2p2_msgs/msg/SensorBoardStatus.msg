# Health of the serial sensor board link (topic /sensor_board/status). diagnostic_msgs
# carries the same figures for the generic tools; this message keeps them typed.

std_msgs/Header header
bool connected              # device open and frames arriving
string port
uint8 protocol_version      # version field of the last valid frame
uint64 frames_ok            # frames decoded and published
uint64 frames_rejected      # all rejected frames (sum of the reasons below)
uint64 checksum_errors
uint64 length_errors        # truncated or over-long frames
uint64 version_errors       # unknown protocol version
uint64 sequence_gaps        # frames missing according to the sequence counter
uint64 bytes_discarded      # bytes skipped while hunting for a frame start
uint32 reconnects           # times the device vanished and came back
float64 frame_rate          # Hz, valid frames over the last second
