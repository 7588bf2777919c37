# State of N parallel trials of one domain (published by l3_sim for observers and the recorder).
std_msgs/Header header
string domain
uint32 num_trials
uint32 dimension
string[] state_names
float64[] states          # row-major num_trials x dimension, order given by state_names
uint64[] episode          # per trial: episode index (0-based)
uint64[] step             # per trial: steps taken in the current episode
