"""Shared fixtures: an isolated ROS domain per test run, in-process node graphs, peers."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

pytest_plugins = ["ci_guard", "pytester"]

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")


@pytest.fixture(scope="session")
def domain_id():
    from ros_harness import isolated_domain_id

    from l3_common.shm import clean_stale_shm

    clean_stale_shm()
    domain = isolated_domain_id()
    os.environ["ROS_DOMAIN_ID"] = str(domain)
    yield domain
    clean_stale_shm()


@pytest.fixture()
def ros_context(domain_id):
    import rclpy
    from ros_harness import new_context

    context = new_context(domain_id)
    yield context
    rclpy.try_shutdown(context=context)


@pytest.fixture()
def graph(ros_context):
    """Start in-process nodes: ``graph.start(NodeClass, namespace=..., parameters=...)``."""
    from rclpy.parameter import Parameter
    from ros_harness import NodeSpinner

    class Graph:
        def __init__(self):
            self.nodes = []
            self.spinner = None

        def add(self, cls, namespace: str = "", parameters: dict | None = None):
            overrides = [Parameter(k, value=v) for k, v in (parameters or {}).items()]
            node = cls(context=ros_context, namespace=namespace, parameter_overrides=overrides)
            self.nodes.append(node)
            return node

        def spin(self):
            self.spinner = NodeSpinner(ros_context, self.nodes)

    g = Graph()
    yield g
    if g.spinner is not None:
        g.spinner.stop()
    else:
        for node in g.nodes:
            node.destroy_node()


@pytest.fixture()
def caller(ros_context):
    from l3_common.caller import ServiceCaller

    c = ServiceCaller("test_caller", context=ros_context, timeout_s=30.0)
    yield c
    c.destroy()
