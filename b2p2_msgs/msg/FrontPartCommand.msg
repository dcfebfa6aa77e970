# Operator or controller command to the track-tension servo (thesis Fig. 3.5: C_theta,
# C_l and the switch S). Consumed by b2p2_control/tension_servo on /front_part/command.

uint8 MODE_KEEP = 0        # keep the servo's current mode
uint8 MODE_TENSIONED = 1   # switch S in position 1: l follows f(theta), one posture per theta
uint8 MODE_RELAXED = 2     # switch S in position 2: theta and l set independently

uint8 COMMAND_POSITION = 0 # theta / elongation are set-points
uint8 COMMAND_RATE = 1     # theta_rate / elongation_rate are rates, integrated by the servo

std_msgs/Header header     # stamp: when the command was issued; frame_id unused
uint8 mode                 # one of MODE_*
uint8 command_type         # one of COMMAND_*
float64 theta              # rad, front-part angle set-point, > 0 lifts the front part; NaN = keep
float64 elongation         # m, lead-screw elongation set-point l (relaxed mode only); NaN = keep
float64 theta_rate         # rad/s, with COMMAND_RATE
float64 elongation_rate    # m/s, with COMMAND_RATE (relaxed mode only)
string source              # who commands: "teleop", "stair_climber", "planner", ...
