# How one learner used a case base's cases over all its trials (l3_agent.core.schedule.CaseStatistics).
# One entry per case of the case base, in case order.
string experiment
string label                        # the learner, e.g. "L3-SARSA(λ)[adaptive,argmax]"
string case_base
uint64[] uses                       # decisions that followed the case
uint64[] episodes_used              # episodes in which it was followed
float64[] mean_return_after_use     # mean return of those episodes; NaN where never used
float64[] credit                    # c_k of the adaptive schedule, mean over trials; NaN where untested
float64[] weight                    # w_k in [0, 1], mean over trials; NaN where untested
