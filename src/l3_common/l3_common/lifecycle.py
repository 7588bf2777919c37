"""The ``main`` of every L3 node: init, spin, and an explicit Jazzy-style shutdown."""

from __future__ import annotations

import rclpy
from rclpy.executors import ExternalShutdownException


def spin_node(node_class, args=None) -> None:
    """Construct ``node_class()``, spin it until Ctrl-C/shutdown, then destroy and shut down."""
    rclpy.init(args=args)
    node = None
    try:
        node = node_class()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
