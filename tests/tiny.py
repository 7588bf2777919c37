"""Experiment overrides small enough for end-to-end tests (seconds, not minutes)."""

TINY = {
    "trials": 2,
    "source": {"episodes": 10, "domain_options": {"max_steps": 400}},
    "target": {"episodes": 6, "domain_options": {"max_steps": 300}},
    "casebase": {"num_cases": 50},
    "mapping": {"iterations": 20000},
}
