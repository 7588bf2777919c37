# Episodes that ended during one lockstep tick (batched: one entry per finished episode).
std_msgs/Header header
string experiment
string algorithm
uint32[] trial
uint32[] episode          # 0-based episode index within the trial
float64[] total_reward    # undiscounted return of the episode
uint32[] steps
float64[] xi              # heuristic weight xi (Eq. 3) in force during the episode
float64[] heuristic_fraction  # share of decisions where the heuristic changed the argmax
