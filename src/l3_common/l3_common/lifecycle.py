"""The ``main`` of every L3 node: init, spin, and an explicit Jazzy-style shutdown.

Stopping is clean however it comes: the first SIGINT/SIGTERM ends the spin, and any further
ones (``ros2 launch`` + Ctrl-C and ``timeout -s INT`` signal the whole process group, often
more than once) are ignored while the node is destroyed, so it exits with code 0 and no
traceback. A node started by ``l3`` (``l3_bringup.experiments.graph``) is told its parent's pid in
``L3_PARENT_PID`` and asks Linux for a SIGTERM when that parent dies, however it dies. SIGUSR1
prints the stack of each of the node's threads to its stderr (``faulthandler``): a node that
does not stop is asked for that before it is killed.
"""

from __future__ import annotations

import contextlib
import ctypes
import faulthandler
import os
import signal
import sys

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy


def spin_until_shutdown(node, executor) -> None:
    """``executor.spin()``, ``node`` in it, until Ctrl-C, SIGINT/SIGTERM or a shutdown from
    elsewhere.

    rclpy's signal handler shuts the context down at any moment; when that lands while the
    executor builds its next wait set, rclpy 7.1 raises ``RCLError`` ("the given context is not
    valid") instead of ``ExternalShutdownException``. With the context down that is a
    shutdown too; with the context still up it is a real error and propagates.
    """
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except _rclpy.RCLError:
        if node.context.ok():
            raise


PARENT_PID_ENV = "L3_PARENT_PID"
STACKS_SIGNAL = signal.SIGUSR1  # every node prints all its threads' stacks to stderr on it
_PR_SET_PDEATHSIG = 1  # linux/prctl.h


AUTOGROUP = "/proc/self/autogroup"


def lower_priority(niceness: int, group_niceness: int) -> bool:
    """Run this process at ``niceness`` (``os.nice``) and, where the kernel schedules by
    autogroup (``/proc/sys/kernel/sched_autogroup_enabled``, sched(7)), its autogroup at
    ``group_niceness``: a process in a session of its own (``start_new_session``, as every
    process ``l3`` starts) shares the CPU with the other sessions as a group whatever its own
    nice value, so only the group's value makes it yield to them (a group at 19 gets about 1.5 %
    of a core that a group at 0 wants, one at 10 about 10 %). The group's value is set only when
    this process leads its session (its group is its own: from a terminal, ``l3 record`` must not
    lower the terminal's). Raising a nice value needs no privilege; a step the system refuses is
    skipped. True when the autogroup's value was set."""
    with contextlib.suppress(OSError):
        os.nice(niceness - os.nice(0))
    if os.getsid(0) != os.getpid():
        return False
    try:
        with open(AUTOGROUP, "w") as fh:
            fh.write(str(group_niceness))
        return True
    except OSError:
        return False


def die_with_parent() -> None:
    """If ``L3_PARENT_PID`` names this process's parent, have Linux send SIGTERM when it dies
    (``prctl(PR_SET_PDEATHSIG)``); if that parent is already gone, exit now."""
    expected = os.environ.get(PARENT_PID_ENV)
    if not expected or not sys.platform.startswith("linux"):
        return
    ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, int(signal.SIGTERM), 0, 0, 0)
    if os.getppid() != int(expected):  # the parent died before the request took effect
        sys.exit(0)


def _ignore_stop_signals() -> None:
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, signal.SIG_IGN)


def spin_node(node_class, args=None, *, threads: int = 1) -> None:
    """Construct ``node_class()``, spin it until Ctrl-C/shutdown, then destroy and shut down.

    ``threads`` > 1 spins a ``MultiThreadedExecutor`` with that many threads, for a node whose
    long callbacks (an action's goal) must not stop its other callbacks. The executor is built
    before the node: a node announces it is ready in its constructor, and a signal that lands
    while rclpy builds an executor (``rclpy.spin`` builds its global one at the first spin)
    leaves a half-made object whose ``__del__`` prints a traceback.
    """
    from rclpy.executors import MultiThreadedExecutor, SingleThreadedExecutor

    die_with_parent()
    faulthandler.register(STACKS_SIGNAL, all_threads=True)  # a node that will not stop says where it is
    rclpy.init(args=args)
    node = executor = None
    try:
        executor = MultiThreadedExecutor(num_threads=threads) if threads > 1 else SingleThreadedExecutor()
        node = node_class()
        executor.add_node(node)
        spin_until_shutdown(node, executor)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass  # (a signal during construction)
    except Exception:
        if rclpy.ok():
            raise
        # the context was shut down under the construction (a signal, the parent gone): rclpy
        # then fails whatever the constructor was publishing; that is the stop, not an error
    finally:
        _ignore_stop_signals()  # stopping already: a second Ctrl-C must not cut the teardown short
        if executor is not None:
            executor.shutdown(timeout_sec=5.0)
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
