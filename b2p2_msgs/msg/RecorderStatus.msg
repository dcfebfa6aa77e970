# Recorder state (topic /recorder/status).

std_msgs/Header header
string bag_path             # current bag directory
string current_file         # current .mcap file (changes on split)
bool paused
uint64 bytes_written
TopicStatistics[] topics
