# State of the track-tension servo (b2p2_control/tension_servo, /front_part/state).

uint8 MODE_TENSIONED = 1
uint8 MODE_RELAXED = 2

# Bits of active_limits: which limit shapes the current set-points.
uint16 LIMIT_NONE = 0
uint16 LIMIT_THETA_LOWER = 1
uint16 LIMIT_THETA_UPPER = 2
uint16 LIMIT_THETA_RATE = 4
uint16 LIMIT_ELONGATION_LOWER = 8
uint16 LIMIT_ELONGATION_UPPER = 16
uint16 LIMIT_ELONGATION_RATE = 32
uint16 LIMIT_TRACK_MIN = 64      # perimeter at L_min: the track would derail
uint16 LIMIT_TRACK_MAX = 128     # perimeter at L_max: the track would be over-stretched

std_msgs/Header header           # frame_id: base_link
uint8 mode                       # MODE_*
float64 theta_command            # rad, last operator command C_theta (after NaN handling)
float64 elongation_command       # m, last operator command C_l
float64 theta_setpoint           # rad, set-point sent to the front-part motor this cycle
float64 elongation_setpoint      # m, set-point sent to the lead-screw motor this cycle
float64 theta_measured           # rad, from joint feedback
float64 elongation_measured      # m, from joint feedback
float64 perimeter                # m, hull perimeter of the measured posture (3.1 left side)
float64 perimeter_setpoint       # m, hull perimeter of the set-point posture
float64 perimeter_min            # m, L_min
float64 perimeter_max            # m, L_max
float64 slack                    # m, nominal length K minus measured perimeter (> 0 slack)
float64 elongation_band_low      # m, lowest feasible l at the current theta
float64 elongation_band_high     # m, highest feasible l at the current theta
uint16 active_limits             # LIMIT_* bits
bool holding                     # true: the watchdog holds the motors
string hold_reason               # why it holds ("" when not holding)
uint32 violations                # count of measured perimeters outside [L_min, L_max]
