# Per-topic counters of the recorder (part of RecorderStatus).

string topic
string type
uint64 received             # messages delivered to the recorder
uint64 written              # messages written to the bag
uint64 lost                 # messages the publisher sent that never arrived (sequence gaps)
float64 rate                # Hz over the last second
