# The four motor boards at a glance (topic /motors/status).

std_msgs/Header header
bool connected              # serial line open and answering
string port                 # device path
MotorStatus[] motors
