"""Pure Hebbian action-mapping core (numpy only, no rclpy)."""

from l3_mapper.core.hebbian import (
    ACTIVATIONS,
    AFTER_RESET,
    ActionMapping,
    HebbianSettings,
    VelocityChangeProbe,
    learn_mapping,
    read_out,
)

__all__ = [
    "ACTIVATIONS",
    "AFTER_RESET",
    "ActionMapping",
    "HebbianSettings",
    "VelocityChangeProbe",
    "learn_mapping",
    "read_out",
]
