"""The node executables as real processes, talking over DDS (what `make demo` starts)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

pytestmark = pytest.mark.ros
rclpy = pytest.importorskip("rclpy")

from ros_harness import mc_learn_request, wait_until  # noqa: E402

from l3_msgs.msg import Status  # noqa: E402
from l3_msgs.srv import (  # noqa: E402
    DescribeCaseBase,
    ExperimentControl,
    GetMappingTable,
    LearnMapping,
    QueryCases,
    ResetDomain,
    StepDomain,
)


def test_executables_discover_each_other_and_answer(ros_context, tmp_path):
    from l3_bringup.graph import GraphClient, launch_graph
    from l3_common.shm import SHM

    graph = launch_graph("proc", tmp_path / "logs")
    client = GraphClient("proc", context=ros_context, timeout_s=30)
    try:
        client.wait_for_graph(timeout_s=60)
        names = wait_until(
            lambda: (
                {f"{ns}/{n}" for n, ns in client.caller.node.get_node_names_and_namespaces()}
                >= {
                    "/proc/source/sim",
                    "/proc/target/sim",
                    "/proc/casebase/casebase",
                    "/proc/mapper/mapper",
                    "/proc/agent/agent",
                }
            ),
            30,
            message="all five nodes",
        )
        assert names
        c = client.caller
        reset = c.call(
            ResetDomain, "/proc/target/reset", ResetDomain.Request(domain="mountain_car_3d", num_trials=2, seed=1)
        )
        assert reset.num_trials == 2 and len(reset.states) == 8
        step = c.call(StepDomain, "/proc/target/step", StepDomain.Request(actions=[1, 4]))
        assert step.rewards.tolist() == [-1.0, -1.0]
        assert c.call(DescribeCaseBase, "/proc/casebase/describe", DescribeCaseBase.Request()).case_bases == []
        empty = c.call(
            QueryCases,
            "/proc/casebase/query",
            QueryCases.Request(name="x", dimension=2, problems=[0.0, 0.0], threshold=math.nan),
            check=False,
        )
        assert empty.status.code == Status.NOT_FOUND
        table = c.call(GetMappingTable, "/proc/mapper/get_table", GetMappingTable.Request(), check=False)
        assert table.status.code == Status.FAILED_PRECONDITION
        learned = c.call(
            LearnMapping,
            "/proc/mapper/learn",
            mc_learn_request(iterations=500_000, parallel=5000, seed=0),
            timeout_s=120,
        ).mapping
        assert np.asarray(learned.target_to_source).tolist() == [1, 0, 2, 0, 2]
        assert c.call(ExperimentControl, "/proc/agent/control", ExperimentControl.Request(command=2)).state == "idle"
    finally:
        client.destroy()
        graph.stop()
    assert [p.returncode for p in graph.processes] == [0] * 5  # clean SIGINT shutdown
    owned = {p.pid for p in graph.processes}
    locks = [line for line in Path("/proc/locks").read_text().splitlines() if any(f" {pid} " in line for pid in owned)]
    assert locks == [] and SHM.is_dir()
