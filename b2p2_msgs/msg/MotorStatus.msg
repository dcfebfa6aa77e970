# Status of one motor power board (part of MotorBoardStatus).

uint16 FAULT_NONE = 0
uint16 FAULT_OVERCURRENT = 1
uint16 FAULT_OVERTEMPERATURE = 2
uint16 FAULT_UNDERVOLTAGE = 4
uint16 FAULT_ENCODER = 8
uint16 FAULT_LIMIT_SWITCH = 16
uint16 FAULT_COMMUNICATION = 32   # no or bad reply from the board
uint16 FAULT_DERAILED = 64        # track off the pulleys (simulator or detection)

string name                 # joint name
bool enabled
uint8 mode                  # MotorCommand.MODE_* in force
uint16 faults               # FAULT_* bits
float64 position            # rad or m (tracks: integrated belt travel, m)
float64 velocity            # rad/s or m/s
float64 current             # A, motor current (NaN if not measured)
float64 temperature         # degC, board temperature (NaN if not measured)
uint32 timeouts             # replies that did not come in time
uint32 retries              # commands re-sent
uint32 errors               # replies rejected (malformed, error code)
