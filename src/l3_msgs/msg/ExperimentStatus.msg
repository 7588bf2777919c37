# Progress of the experiment the agent node is running.
std_msgs/Header header
string experiment
string algorithm
string stage              # source | casebase | mapping | target | done
string state              # idle | running | done | cancelled | stopped | failed
uint64 episodes_done
uint64 episodes_total
string message
