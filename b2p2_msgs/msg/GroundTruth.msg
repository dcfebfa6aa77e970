# Simulator ground truth (topic /sim/ground_truth): what no sensor on the robot sees.

std_msgs/Header header               # frame_id: odom (the world frame of the simulation)
geometry_msgs/Pose pose              # base_link in odom
geometry_msgs/Twist twist            # base_link velocity, expressed in base_link
geometry_msgs/Point centre_of_gravity    # whole-robot CoG in odom, m
geometry_msgs/Point zmp              # zero-moment point in odom (on the ground plane), m
geometry_msgs/Point[] contacts       # contact points with the world, odom, m
float64 stability_margin             # m, signed distance of the CoG projection to the support polygon edge
float64 track_perimeter              # m, hull perimeter from the joint positions
bool tipped_over
uint32 steps_climbed                 # stair steps whose tread the whole robot has reached (above its start)
uint32 steps_descended               # stair steps the whole robot has come down (below the highest tread it was on)
