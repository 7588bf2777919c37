"""What each service and action does with the request a `ros2 service call` (or
`ros2 action send_goal`) user sends when they leave every field out (issue 16): the CLI fills
0, "" and empty, and that must never silently mean something else than documented. Each
answer is either OK with the documented meaning or a clear refusal, never INTERNAL."""

from __future__ import annotations

import numpy as np
import pytest

pytestmark = pytest.mark.ros
rclpy = pytest.importorskip("rclpy")

from ros_harness import mc_learn_goal  # noqa: E402

from l3_msgs.action import LearnMapping, RunJob  # noqa: E402
from l3_msgs.msg import Case, Status  # noqa: E402
from l3_msgs.srv import (  # noqa: E402
    BuildCaseBase,
    CaseBaseFile,
    DescribeCaseBase,
    GetMappingTable,
    InsertCases,
    ListCases,
    MapAction,
    QueryCases,
    ReleaseDomain,
    ResetDomain,
    StepDomain,
)


def test_every_empty_request_has_its_documented_meaning(graph, caller, tmp_path):
    from l3_agent.node import AgentNode
    from l3_casebase.node import CaseBaseNode
    from l3_mapper.node import MapperNode
    from l3_sim.core import make_domain
    from l3_sim.node import SimNode

    graph.add(SimNode, "/d/source", {"num_trials": 3, "seed": 9})
    graph.add(SimNode, "/d/target", {"domain": "mountain_car_3d"})
    graph.add(CaseBaseNode, "/d/casebase", {"threshold": 0.05, "data_directory": str(tmp_path)})
    graph.add(MapperNode, "/d/mapper", {"iterations": 200_000, "parallel": 5000})
    graph.add(AgentNode, "/d/agent")
    graph.spin()

    def call(srv, name):
        return caller.call(srv, f"/d/{name}", srv.Request(), check=False)

    # reset: the node's current domain, trials and seed (reseed false): the same start states
    # as the core seeded with the node's seed parameter, not with 0
    reset = call(ResetDomain, "source/reset")
    assert reset.status.code == Status.OK and reset.num_trials == 3
    np.testing.assert_array_equal(
        np.reshape(reset.states, (3, 2)), make_domain("mountain_car_2d", 3, 9).reset(9).states
    )
    assert call(ReleaseDomain, "source/release").status.code == Status.OK
    step = call(StepDomain, "source/step")  # no actions: refused, one per trial needed
    assert step.status.code == Status.INVALID_ARGUMENT and "expected 3 actions" in step.status.message

    for srv, name, words in (
        (BuildCaseBase, "build", "dimension"),
        (InsertCases, "insert", "no case base named"),
        (QueryCases, "query", "no case base named"),
        (ListCases, "list", "no case base named"),
        (CaseBaseFile, "export", "path"),
        (CaseBaseFile, "import", "path"),
    ):
        r = call(srv, f"casebase/{name}")
        assert r.status.code == Status.INVALID_ARGUMENT and words in r.status.message, (name, r.status.message)
    assert call(DescribeCaseBase, "casebase/describe").status.code == Status.OK  # "" = every case base

    # a query that leaves use_threshold out runs at the node's threshold parameter (0.05 here),
    # not at the request's threshold field (0.0: exact matches only)
    insert = InsertCases.Request(name="cb", source_domain="d", state_names=["x", "v"], action_names=["a", "b"],
                                 cases=[Case(problem=[0.0, 0.0], action=1)])  # fmt: skip
    caller.call(InsertCases, "/d/casebase/insert", insert)
    near = QueryCases.Request(name="cb", dimension=2, problems=[0.0, 0.01])
    assert list(caller.call(QueryCases, "/d/casebase/query", near).case_index) == [0]
    near.use_threshold = True
    assert list(caller.call(QueryCases, "/d/casebase/query", near).case_index) == [-1]

    assert call(GetMappingTable, "mapper/get_table").status.code == Status.FAILED_PRECONDITION
    assert call(MapAction, "mapper/map").status.code == Status.FAILED_PRECONDITION
    empty_goal = caller.send_goal(LearnMapping, "/d/mapper/learn", LearnMapping.Goal()).result(check=False)
    assert empty_goal.status.code == Status.INVALID_ARGUMENT and "required" in empty_goal.status.message
    # a goal without overrides learns with the node's parameters (200 000 iterations here)
    learned = caller.send_goal(LearnMapping, "/d/mapper/learn", mc_learn_goal(0)).result().mapping
    assert learned.iterations == 200_000 and learned.bias == -0.01
    mapped = call(MapAction, "mapper/map")  # neither a name nor use_index: nothing is looked up
    assert mapped.status.code == Status.INVALID_ARGUMENT and "use_index" in mapped.status.message

    job = caller.send_goal(RunJob, "/d/agent/run_job", RunJob.Goal()).result(check=False)
    assert job.status.code == Status.INVALID_ARGUMENT and job.state == "failed"
