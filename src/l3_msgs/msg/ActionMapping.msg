# Learned target->source action mapping (paper Algorithm 4, Eqs. 5-7; Table 1).
string source_domain
string target_domain
string[] source_actions
string[] target_actions
int32[] target_to_source  # per target action: source action index
float64[] weights         # Hebbian weights, row-major target_actions x source_actions
float64 bias              # beta_0 of Eq. 6
uint64 iterations
