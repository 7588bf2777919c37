"""Pure simulation cores (numpy and numba, no rclpy): vectorised domains over N trials."""

from l3_sim.core.domain import Domain, ResetResult, StepResult
from l3_sim.core.registry import DOMAINS, make_domain

__all__ = ["DOMAINS", "Domain", "ResetResult", "StepResult", "make_domain"]
