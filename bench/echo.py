"""The DDS floor: raw rclpy publish->reply round trips between two processes.

The parent publishes a ``BatchState`` of N trials on ``ping`` and waits for the child's copy
on ``pong`` before publishing the next (lockstep, as the agent and the simulator step).
Prints one JSON line: {"roundtrips_per_s": ...}. Run by ``bench/bench.py``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

from l3_common.lifecycle import spin_node
from l3_msgs.msg import BatchState

ECHO_TIMEOUT_S = 5.0  # one round trip takes < 1 ms; a lost echo must not hang the bench
QOS = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE)


class EchoNode(Node):
    """Publishes every ``ping`` back on ``pong``; exits when its parent process is gone."""

    def __init__(self):
        super().__init__("bench_echo", start_parameter_services=False, enable_rosout=False)
        pub = self.create_publisher(BatchState, "pong", QOS)
        self.create_subscription(BatchState, "ping", pub.publish, QOS)
        self._parent_pid = os.getppid()
        self.create_timer(1.0, self._exit_if_orphaned)

    def _exit_if_orphaned(self) -> None:  # the parent was killed (a bench timeout): do not outlive it
        if os.getppid() != self._parent_pid:
            rclpy.try_shutdown()


def parent(trials: int, seconds: float) -> float:
    proc = subprocess.Popen([sys.executable, __file__, "--child"])
    rclpy.init()
    node = rclpy.create_node("bench_ping", start_parameter_services=False, enable_rosout=False)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    got = []
    pub = node.create_publisher(BatchState, "ping", QOS)
    node.create_subscription(BatchState, "pong", got.append, QOS)
    msg = BatchState(domain="mountain_car_3d", num_trials=trials, dimension=4, states=[0.1] * (4 * trials),
                     episode=[0] * trials, step=[0] * trials)  # fmt: skip
    try:
        deadline = time.monotonic() + 30
        while not got:  # discovery: ping until the first echo arrives
            if time.monotonic() > deadline:
                raise RuntimeError("no echo within 30 s")
            pub.publish(msg)
            executor.spin_once(timeout_sec=0.1)
        count, t0 = 0, time.perf_counter()
        while time.perf_counter() - t0 < seconds:
            got.clear()
            pub.publish(msg)
            deadline = time.monotonic() + ECHO_TIMEOUT_S
            while not got:
                if time.monotonic() > deadline:
                    raise RuntimeError(f"no echo within {ECHO_TIMEOUT_S:.0f} s after {count} round trips")
                executor.spin_once(timeout_sec=0.1)
            count += 1
        return count / (time.perf_counter() - t0)
    finally:
        proc.terminate()
        proc.wait(10)
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    parser = argparse.ArgumentParser()
    parser.add_argument("--child", action="store_true")
    parser.add_argument("--trials", type=int, default=30)
    parser.add_argument("--seconds", type=float, default=5.0)
    a = parser.parse_args()
    if a.child:
        spin_node(EchoNode)
    else:
        print(json.dumps({"roundtrips_per_s": parent(a.trials, a.seconds), "trials": a.trials}))
