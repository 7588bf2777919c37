"""Pure learning cores of the L3 agent (numpy + numba, no rclpy)."""
