# An n-stage VGSTV for the constrained joint-space planner (thesis chapter 4).
# q = [q1, ..., q2n]: odd entries (q1, q3, ...) are angles in rad, even ones lengths.
# Lengths are in the unit of base_length (the thesis examples use cm-like units).

string name                 # a named configuration from the planner's YAML, or "" for inline
uint32 stages               # n >= 1
float64 base_length         # B: distance wheel 1 - wheel 2
float64[] lower             # 2n lower bounds of q
float64[] upper             # 2n upper bounds of q
float64 track_min           # L_min on the hull perimeter (2 pi R dropped, 4.14)
float64 track_max           # L_max
