# State of the autonomous stair climber (b2p2_control/stair_climber, /stair_climber/state).

uint8 STATE_DISENGAGED = 0
uint8 STATE_APPROACH = 1        # thesis chapter 5 phase A1: approaching the first step (descent: the top edge)
uint8 STATE_INTERMEDIATE = 2    # phase A2: intermediate steps, one mass transfer per step (descent: going down)
uint8 STATE_LAST_STEP = 3       # phase A3: the last step
uint8 STATE_DONE = 4            # at the top (descent: at the bottom)
uint8 STATE_FAULT = 5           # disengaged by a safety rule; see reason
uint8 STATE_TURNING = 6         # turning around in place (stair_climber/turn_around); then DONE or FAULT

std_msgs/Header header
uint8 state                     # STATE_*
bool engaged
bool descending                 # engaged (or last engaged) to go down the stair
string reason                   # why the last engage/disengage happened
float64 distance_input          # m, fused distance from the nose to the step (NaN if invalid)
float64 inclination_input       # rad, chassis inclination beta = gamma - theta (5.5), nose up > 0
float64 theta_command           # rad, network output sent to the tension servo
float64 forward_speed           # m/s, propulsion command while engaged
uint32 steps_climbed            # mass transfers counted since engagement
string controller               # weights artifact in use (name and version)
