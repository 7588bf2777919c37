# Actions for N parallel trials (published by l3_sim after each lockstep step).
std_msgs/Header header
string domain
int32[] actions           # one per trial; -1 holds the trial (it is not stepped)
