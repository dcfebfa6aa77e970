# A track-tension event in the simulator (topic /sim/tension_events).

uint8 OVER_STRETCHED = 1    # perimeter above L_max
uint8 DERAILED = 2          # perimeter below L_min: the track left the pulleys; it stops driving
uint8 RECOVERED = 3         # back inside [L_min, L_max]

std_msgs/Header header
uint8 kind
float64 perimeter           # m
float64 perimeter_min       # m
float64 perimeter_max       # m
float64 theta               # rad
float64 elongation          # m
