"""Pure Hebbian action-mapping core (numpy only, no rclpy)."""

from l3_mapper.core.hebbian import (
    ACTIVATIONS,
    ActionMapping,
    HebbianSettings,
    VelocityChangeProbe,
    learn_mapping,
    read_out,
)

__all__ = ["ACTIVATIONS", "ActionMapping", "HebbianSettings", "VelocityChangeProbe", "learn_mapping", "read_out"]
