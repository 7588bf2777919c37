# Description of a stored case base.
string name
string source_domain
string construction       # argmax | non_worst | best_q | argmin | manual
uint32 num_cases
uint32 dimension
string[] state_names
string[] action_names
string created            # ISO 8601 UTC
string metadata_json      # free-form settings (seed, source run, ...)
