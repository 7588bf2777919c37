"""The ``main`` of every L3 node: init, spin, and an explicit Jazzy-style shutdown."""

from __future__ import annotations

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy


def spin_until_shutdown(node) -> None:
    """``rclpy.spin(node)`` until Ctrl-C, SIGINT/SIGTERM or a shutdown from elsewhere.

    rclpy's signal handler shuts the context down at any moment; when that lands while the
    executor builds its next wait set, rclpy 7.1 raises ``RCLError`` ("the given context is not
    valid") instead of ``ExternalShutdownException``. With the context down that is a
    shutdown too; with the context still up it is a real error and propagates.
    """
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except _rclpy.RCLError:
        if node.context.ok():
            raise


def spin_node(node_class, args=None) -> None:
    """Construct ``node_class()``, spin it until Ctrl-C/shutdown, then destroy and shut down."""
    rclpy.init(args=args)
    node = None
    try:
        node = node_class()
        spin_until_shutdown(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass  # (a signal during construction)
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
