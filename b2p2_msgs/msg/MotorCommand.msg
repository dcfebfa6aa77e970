# One motor's set-point (part of ActuatorCommand).

uint8 MODE_DISABLED = 0   # power stage off, motor free
uint8 MODE_VELOCITY = 1   # setpoint is a velocity: m/s for tracks (belt speed), rad/s or m/s for joints
uint8 MODE_POSITION = 2   # setpoint is a position: rad for front_joint, m for elongation_joint
uint8 MODE_HOLD = 3       # hold the current position (brake)

string name               # joint name: left_track_joint, right_track_joint, front_joint, elongation_joint
uint8 mode                # MODE_*
float64 setpoint          # SI, meaning given by mode
float64 velocity_limit    # SI rate limit for MODE_POSITION (rad/s or m/s); 0 = the motor's own limit
