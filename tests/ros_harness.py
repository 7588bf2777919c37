"""Test harness for ROS: isolated domains, in-process nodes, real processes, bounded waits.

* ``isolated_domain_id()`` picks a ROS domain no other test run on this host uses (a lock
  file per id under /tmp), so parallel runs never cross-talk.
* ``NodeSpinner`` spins in-process nodes of one rclpy Context in a background thread.
* real processes are started by ``l3_bringup.experiments.graph.launch_graph`` (the production path);
  ``l3_common.shm.clean_stale_shm`` removes what killed ones left in /dev/shm.
* ``wait_until`` polls a condition with a deadline instead of sleeping a fixed time.
"""

from __future__ import annotations

import fcntl
import os
import threading
import time

import rclpy
from rclpy.context import Context
from rclpy.executors import MultiThreadedExecutor


def wait_until(predicate, timeout_s: float = 20.0, interval_s: float = 0.02, message: str = "condition"):
    deadline = time.monotonic() + timeout_s
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > deadline:
            raise TimeoutError(f"timed out after {timeout_s:.0f} s waiting for {message}")
        time.sleep(interval_s)


_locks = []


def isolated_domain_id() -> int:
    """A domain id in 1..100 whose lock this process holds for its lifetime."""
    start = os.getpid() % 100
    for k in range(100):
        domain = (start + k) % 100 + 1
        fh = open(f"/tmp/l3-ros-domain-{domain}.lock", "w")  # noqa: SIM115 - held until exit
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            fh.close()
            continue
        _locks.append(fh)
        return domain
    raise RuntimeError("no free ROS domain id")


def new_context(domain_id: int) -> Context:
    context = Context()
    rclpy.init(context=context, domain_id=domain_id)
    return context


class NodeSpinner:
    def __init__(self, context: Context, nodes):
        self.executor = MultiThreadedExecutor(num_threads=4, context=context)
        self.nodes = list(nodes)
        for node in self.nodes:
            self.executor.add_node(node)
        self._thread = threading.Thread(target=self.executor.spin, daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self.executor.shutdown(timeout_sec=5.0)
        for node in self.nodes:
            node.destroy_node()
        self._thread.join(timeout=5.0)


def mc_learn_goal(seed: int = 0, **overrides):
    """A LearnMapping goal 2D -> 3D mountain car; ``overrides`` go to its overrides_yaml (the
    settings left out take the mapper's parameters)."""
    import yaml

    from l3_msgs.action import LearnMapping

    return LearnMapping.Goal(
        source_domain="mountain_car_2d",
        target_domain="mountain_car_3d",
        seed=seed,
        overrides_yaml=yaml.safe_dump(overrides) if overrides else "",
    )


def stop_report(graph) -> str:
    """What a graph's stop left to look at: each node that did not exit 0, its code and its
    log's end (with the threads' stacks ``Graph.stop`` asked a stuck node for)."""
    from pathlib import Path

    lines = []
    for proc, log in zip(graph.processes, graph.logs, strict=False):
        if proc.returncode != 0:
            text = Path(log.name).read_text(errors="replace") if Path(log.name).exists() else ""
            lines.append(f"{log.name}: exit {proc.returncode}\n{text[-4000:]}")
    return "\n".join(lines) or "every node exited 0"
