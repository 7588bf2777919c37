# One L3 case (P, A, R) with its scope (paper Sec. 4, after Ros et al. 2009).
float64[] problem         # P: source-domain state, order of the case base's state_names
int32 action              # A: source-domain action index
string action_name
float64 expected_return   # R: Q(P, A) of the learned source agent
float64[] scope           # per-attribute scope radii tau (Eq. 14); empty = unbounded
