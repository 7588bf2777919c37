"""Each node in-process: services answer, bad input gets a clear status, never a crash."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

pytestmark = pytest.mark.ros

rclpy = pytest.importorskip("rclpy")

from ros_harness import mc_learn_goal  # noqa: E402

from l3_common.service import RemoteError  # noqa: E402
from l3_msgs.action import LearnMapping, RunJob  # noqa: E402
from l3_msgs.msg import Case, Status  # noqa: E402
from l3_msgs.srv import (  # noqa: E402
    BuildCaseBase,
    CaseBaseFile,
    DescribeCaseBase,
    GetCaseUsage,
    GetMappingTable,
    InsertCases,
    ListCases,
    MapAction,
    QueryCases,
    RecordCaseUsage,
    ResetDomain,
    StepDomain,
)


def test_sim_reset_and_step_match_the_core(graph, caller):
    from l3_sim.core import make_domain
    from l3_sim.node import SimNode

    graph.add(SimNode, "t1", {"domain": "mountain_car_3d", "num_trials": 3, "seed": 5})
    graph.spin()
    reset = caller.call(ResetDomain, "/t1/reset", ResetDomain.Request())
    assert list(reset.state_names) == ["x", "x_dot", "y", "y_dot"]
    assert list(reset.action_names) == ["neutral", "west", "east", "south", "north"]
    core = make_domain("mountain_car_3d", 3, 5)
    np.testing.assert_array_equal(np.reshape(reset.states, (3, 4)), core.reset().states)
    for actions in ([1, 2, -1], [4, 0, 3]):
        r = caller.call(StepDomain, "/t1/step", StepDomain.Request(actions=actions))
        expected = core.step(np.array(actions))
        np.testing.assert_array_equal(np.reshape(r.states, (3, 4)), expected.states)
        np.testing.assert_array_equal(r.rewards, expected.rewards)


def test_sim_serves_the_humanoid_and_publishes_its_joints_and_torso_poses(graph, caller, ros_context):
    pytest.importorskip("pybullet")
    from geometry_msgs.msg import PoseArray
    from rclpy.qos import qos_profile_sensor_data
    from ros_harness import wait_until
    from sensor_msgs.msg import JointState

    from l3_sim.core import make_domain
    from l3_sim.node import SimNode

    graph.add(SimNode, "hum", {"domain": "humanoid", "num_trials": 2, "seed": 4, "observer_rate_hz": 0.0})
    listener = rclpy.create_node("viewer", context=ros_context)
    joints, poses = [], []
    # (a viewer of observer topics subscribes best-effort, the QoS they are offered with)
    listener.create_subscription(JointState, "/hum/joint_states", joints.append, qos_profile_sensor_data)
    listener.create_subscription(PoseArray, "/hum/torso_poses", poses.append, qos_profile_sensor_data)
    graph.nodes.append(listener)
    graph.spin()
    wait_until(lambda: graph.nodes[0].joint_pub.get_subscription_count() > 0, message="viewer discovered")
    reset = caller.call(ResetDomain, "/hum/reset", ResetDomain.Request())
    assert list(reset.action_names) == ["hip+", "hip-", "knee+", "knee-", "ankle+", "ankle-", "none"]
    core = make_domain("humanoid", 2, 4)
    np.testing.assert_array_equal(np.reshape(reset.states, (2, 5)), core.reset().states)
    step = caller.call(StepDomain, "/hum/step", StepDomain.Request(actions=[0, 6]))
    np.testing.assert_array_equal(np.reshape(step.states, (2, 5)), core.step(np.array([0, 6])).states)
    wait_until(lambda: len(joints) >= 2 and len(poses) >= 2, message="joint states and torso poses")
    last = joints[-1]
    assert last.name[:3] == ["trial0/left_hip_pitch", "trial0/left_knee_pitch", "trial0/left_ankle_pitch"]
    assert len(last.name) == len(last.position) == 12
    np.testing.assert_allclose(np.reshape(last.position, (2, 6)), core.joint_positions(), atol=1e-12)
    assert len(poses[-1].poses) == 2 and poses[-1].header.frame_id == "world"
    assert poses[-1].poses[0].position.z == pytest.approx(core.torso_poses()[0, 2])
    core.close()


def test_sim_publishes_observer_topics_at_most_at_the_documented_20_hz(graph, caller, ros_context):
    """The docstring's default observer_rate_hz (20): a subscriber of every topic gets at most
    20 state messages a second however fast the lockstep steps (the recorder's cost)."""
    from rclpy.qos import qos_profile_sensor_data
    from ros_harness import wait_until

    from l3_msgs.msg import BatchState
    from l3_sim.node import SimNode

    graph.add(SimNode, "obs", {"domain": "mountain_car_3d", "num_trials": 4})
    listener = rclpy.create_node("observer", context=ros_context)
    states = []
    listener.create_subscription(BatchState, "/obs/state", states.append, qos_profile_sensor_data)
    graph.nodes.append(listener)
    graph.spin()
    wait_until(lambda: graph.nodes[0].state_pub.get_subscription_count() > 0, message="observer discovered")
    caller.call(ResetDomain, "/obs/reset", ResetDomain.Request())
    time.sleep(0.1)  # (the reset's message is in; the count starts after it)
    states.clear()
    started = time.monotonic()
    while time.monotonic() - started < 1.0:
        caller.call(StepDomain, "/obs/step", StepDomain.Request(actions=[1, 2, 3, 4]))
    elapsed = time.monotonic() - started
    time.sleep(0.2)
    assert graph.nodes[0].get_parameter("observer_rate_hz").value == 20.0
    assert 1 <= len(states) <= math.ceil(20 * elapsed) + 1


@pytest.mark.parametrize(("actions", "needle"), [([0, 1], "expected 3 actions"), ([7, 0, 0], "out of range")])
def test_sim_rejects_bad_actions_and_keeps_serving(graph, caller, actions, needle):
    from l3_sim.node import SimNode

    graph.add(SimNode, "t2", {"num_trials": 3})
    graph.spin()
    r = caller.call(StepDomain, "/t2/step", StepDomain.Request(actions=actions), check=False)
    assert r.status.code == Status.INVALID_ARGUMENT and needle in r.status.message
    bad = caller.call(ResetDomain, "/t2/reset", ResetDomain.Request(domain="no_such"), check=False)
    assert bad.status.code == Status.INVALID_ARGUMENT and "unknown domain" in bad.status.message
    ok = caller.call(StepDomain, "/t2/step", StepDomain.Request(actions=[0, 1, 2]))
    assert len(ok.states) == 6  # still the old domain, still serving


@pytest.mark.parametrize(("domain", "limit"), [("mountain_car_2d", 100_000), ("humanoid", 1000)])
def test_sim_refuses_trial_counts_over_the_limit_before_allocating(graph, caller, domain, limit):
    """Issue 16: uint32 max trials once tried to allocate 64 GiB; now the limit is named."""
    from l3_sim.node import SimNode

    graph.add(SimNode, "t2b", {"num_trials": 3})
    graph.spin()
    for trials in (limit + 1, 2**32 - 1):
        r = caller.call(ResetDomain, "/t2b/reset", ResetDomain.Request(domain=domain, num_trials=trials),
                        check=False)  # fmt: skip
        assert r.status.code == Status.INVALID_ARGUMENT and f"1..{limit}" in r.status.message, r.status.message
    ok = caller.call(StepDomain, "/t2b/step", StepDomain.Request(actions=[0, 1, 2]))
    assert len(ok.states) == 6


def _build_request(name="cb", n=50, seed=0):
    rng = np.random.default_rng(seed)
    states = rng.uniform([-1.2, -0.07], [0.6, 0.07], (n, 2))
    values = rng.normal(size=(n, 3))
    return (
        BuildCaseBase.Request(
            name=name,
            construction="argmax",
            num_cases=n,
            seed=1,
            source_domain="mountain_car_2d",
            state_names=["x", "x_dot"],
            action_names=["left", "neutral", "right"],
            dimension=2,
            sample_states=states.ravel().tolist(),
            sample_values=values.ravel().tolist(),
        ),
        states,
        values,
    )


def test_casebase_build_query_list_export_import(graph, caller, tmp_path):
    from l3_casebase.core import build_case_base, retrieve
    from l3_casebase.node import CaseBaseNode

    graph.add(CaseBaseNode, "t3", {"database": str(tmp_path / "cb.sqlite"), "data_directory": str(tmp_path)})
    graph.spin()
    request, states, values = _build_request()
    info = caller.call(BuildCaseBase, "/t3/build", request).info
    assert (info.name, info.num_cases, info.construction) == ("cb", 50, "argmax")
    # the third problem is far from every case: no case, no projection (-1), and still an OK answer
    problems = np.array([[-0.5, 0.0, 0.1, 0.01], [0.3, -0.02, -1.0, 0.05], [9.0, 9.0, 9.0, 9.0]])
    q = caller.call(
        QueryCases,
        "/t3/query",
        QueryCases.Request(
            name="cb",
            dimension=4,
            problems=problems.ravel().tolist(),
            projection=[0, 1, 2, 3],
            projection_width=2,
            similarity="manhattan",
            use_threshold=True,
            threshold=0.2,
        ),
    )
    core = build_case_base(
        name="cb",
        construction="argmax",
        num_cases=50,
        states=states,
        values=values,
        source_domain="mountain_car_2d",
        state_names=("x", "x_dot"),
        action_names=("left", "neutral", "right"),
        seed=1,
    )
    expected = retrieve(core, problems, threshold=0.2, projections=np.array([[0, 1], [2, 3]]))
    assert list(q.case_index) == expected.case_index.tolist()
    assert list(q.projection_index) == expected.projection_index.tolist()
    assert q.case_index[2] == -1 and q.projection_index[2] == -1 and q.action[2] == -1
    listed = caller.call(ListCases, "/t3/list", ListCases.Request(name="cb", offset=10, limit=5))
    assert listed.total == 50 and len(listed.cases) == 5
    assert listed.cases[0].problem.tolist() == core.problems[10].tolist()
    caller.call(CaseBaseFile, "/t3/export", CaseBaseFile.Request(name="cb", path="exports/cb.json"))
    assert (tmp_path / "exports" / "cb.json").is_file()
    again = caller.call(CaseBaseFile, "/t3/import", CaseBaseFile.Request(name="cb2", path="exports/cb.json"))
    assert again.num_cases == 50
    names = [c.name for c in caller.call(DescribeCaseBase, "/t3/describe", DescribeCaseBase.Request()).case_bases]
    assert names == ["cb", "cb2"]


def test_casebase_bad_input_gets_clear_errors(graph, caller, tmp_path):
    from l3_casebase.node import CaseBaseNode

    graph.add(CaseBaseNode, "t4", {"data_directory": str(tmp_path)})
    graph.spin()
    missing = caller.call(
        QueryCases,
        "/t4/query",
        QueryCases.Request(name="nope", dimension=2, problems=[0.0, 0.0]),
        check=False,
    )
    assert missing.status.code == Status.NOT_FOUND and "nope" in missing.status.message
    request, _, _ = _build_request(n=10)
    request.sample_values = request.sample_values[:-1]
    r = caller.call(BuildCaseBase, "/t4/build", request, check=False)
    assert r.status.code == Status.INVALID_ARGUMENT and "sample_values" in r.status.message
    request, _, _ = _build_request(n=10)
    caller.call(BuildCaseBase, "/t4/build", request)
    nan = caller.call(
        QueryCases,
        "/t4/query",
        QueryCases.Request(name="cb", dimension=2, problems=[math.nan, 0.0], use_threshold=True, threshold=0.1),
        check=False,
    )
    assert nan.status.code == Status.INVALID_ARGUMENT and "NaN" in nan.status.message
    wrong = caller.call(
        QueryCases,
        "/t4/query",
        QueryCases.Request(name="cb", dimension=3, problems=[0.0] * 3, use_threshold=True, threshold=0.1),
        check=False,
    )
    assert wrong.status.code == Status.INVALID_ARGUMENT
    gone = caller.call(CaseBaseFile, "/t4/import", CaseBaseFile.Request(path="none.csv"), check=False)
    assert gone.status.code == Status.NOT_FOUND and "none.csv" in gone.status.message
    bad_case = InsertCases.Request(name="cb", cases=[Case(problem=[0.0], action=0)])
    r = caller.call(InsertCases, "/t4/insert", bad_case, check=False)
    assert r.status.code == Status.INVALID_ARGUMENT and "problem has 1 values" in r.status.message
    with pytest.raises(RemoteError, match="already exists"):
        caller.call(BuildCaseBase, "/t4/build", _build_request(n=10)[0])
    new = InsertCases.Request(name="new", state_names=["x", "x_dot"], action_names=["l", "n", "r"], cases=[])
    assert caller.call(InsertCases, "/t4/insert", new).num_cases == 0  # was an INTERNAL broadcast error


def test_casebase_records_and_serves_case_usage(graph, caller, tmp_path):
    from l3_casebase.node import CaseBaseNode
    from l3_msgs.msg import CaseUsage

    graph.add(CaseBaseNode, "t9", {"data_directory": str(tmp_path)})
    graph.spin()
    caller.call(BuildCaseBase, "/t9/build", _build_request(n=10)[0])  # case base "cb", 10 cases
    usage = CaseUsage(experiment="e", label="L3", case_base="cb", uses=[4, 0, 1], episodes_used=[2, 0, 1],
                      mean_return_after_use=[-310.0, math.nan, -290.0], credit=[0.5, math.nan, -2.0],
                      weight=[1.0, math.nan, 0.0])  # fmt: skip
    caller.call(RecordCaseUsage, "/t9/record_usage", RecordCaseUsage.Request(usage=usage))
    got = caller.call(GetCaseUsage, "/t9/usage", GetCaseUsage.Request(name="cb")).usage
    assert [(u.label, u.experiment, u.case_base) for u in got] == [("L3", "e", "cb")]
    assert list(got[0].uses) == [4, 0, 1] + [0] * 7 and len(got[0].weight) == 10
    assert got[0].mean_return_after_use[0] == -310.0 and math.isnan(got[0].mean_return_after_use[1])
    usage.uses = [4, 0, 1] * 4  # 12 entries for 10 cases
    r = caller.call(RecordCaseUsage, "/t9/record_usage", RecordCaseUsage.Request(usage=usage), check=False)
    assert r.status.code == Status.INVALID_ARGUMENT and "12 entries for 10 cases" in r.status.message
    usage.case_base = "nope"
    r = caller.call(RecordCaseUsage, "/t9/record_usage", RecordCaseUsage.Request(usage=usage), check=False)
    assert r.status.code == Status.NOT_FOUND and "nope" in r.status.message
    assert list(caller.call(GetCaseUsage, "/t9/usage", GetCaseUsage.Request(name="cb")).usage[0].uses)[:3] == [4, 0, 1]


def test_casebase_files_stay_inside_the_data_directory(graph, caller, tmp_path):
    """Issue 16: export writes and import reads only inside ``data_directory``; every escape
    is refused with INVALID_ARGUMENT naming its rule, and nothing outside is written or read."""
    from l3_casebase.node import CaseBaseNode

    data, outside = tmp_path / "data", tmp_path / "outside"
    data.mkdir()
    outside.mkdir()
    (data / "out").symlink_to(outside)  # a link inside the data directory leading out of it
    graph.add(CaseBaseNode, "t5", {"data_directory": str(data)})
    graph.spin()
    request, _, _ = _build_request(n=10)
    caller.call(BuildCaseBase, "/t5/build", request)
    caller.call(CaseBaseFile, "/t5/export", CaseBaseFile.Request(name="cb", path="cb.csv"))
    (outside / "secret.csv").write_bytes((data / "cb.csv").read_bytes())  # importable, were it reachable
    before = sorted(p.name for p in outside.iterdir())
    escapes = {
        str(outside / "x.csv"): "absolute path",
        "../outside/x.csv": "'..'",
        "sub/../../outside/x.csv": "'..'",
        "out/x.csv": "outside the data directory",
        "": "empty path",
        "a" * 300 + ".csv": "longer than 255 bytes",
        "/".join(["d"] * 2100) + ".csv": "longer than 4096 bytes",
    }
    reads = {
        str(outside / "secret.csv"): "absolute path",
        "../outside/secret.csv": "'..'",
        "out/secret.csv": "outside the data directory",
        "/proc/self/environ": "absolute path",
        "/etc/passwd": "absolute path",
        ".": "the data directory itself",
    }
    for service, name, refusals in (("export", "cb", escapes), ("import", "stolen", reads)):
        for path, rule in refusals.items():
            r = caller.call(CaseBaseFile, f"/t5/{service}", CaseBaseFile.Request(name=name, path=path), check=False)
            assert r.status.code == Status.INVALID_ARGUMENT and rule in r.status.message, (service, path, r.status)
    assert sorted(p.name for p in outside.iterdir()) == before  # 0 written outside
    names = [c.name for c in caller.call(DescribeCaseBase, "/t5/describe", DescribeCaseBase.Request()).case_bases]
    assert names == ["cb"]  # 0 read from outside
    assert caller.call(CaseBaseFile, "/t5/import", CaseBaseFile.Request(name="cb2", path="cb.csv")).num_cases == 10


def test_mapper_learns_table1_through_two_sim_nodes(graph, caller):
    from l3_mapper.node import MapperNode
    from l3_sim.node import SimNode

    graph.add(SimNode, "/t5/source")
    graph.add(SimNode, "/t5/target")
    graph.add(MapperNode, "/t5/mapper", {"source_sim": "/t5/source", "target_sim": "/t5/target"})
    graph.spin()
    early = caller.call(MapAction, "/t5/mapper/map", MapAction.Request(target_action="west"), check=False)
    assert early.status.code == Status.FAILED_PRECONDITION and "learn" in early.status.message
    goal = mc_learn_goal(3, iterations=500_000, parallel=5000)
    r = caller.send_goal(LearnMapping, "/t5/mapper/learn", goal).result()
    table = dict(
        zip(r.mapping.target_actions, (r.mapping.source_actions[i] for i in r.mapping.target_to_source), strict=True)
    )
    assert table == {"neutral": "neutral", "west": "left", "east": "right", "south": "left", "north": "right"}
    m = caller.call(MapAction, "/t5/mapper/map", MapAction.Request(target_action="north"))
    assert m.source_action == "right"
    bad = caller.call(MapAction, "/t5/mapper/map", MapAction.Request(target_action="up"), check=False)
    assert bad.status.code == Status.INVALID_ARGUMENT and "unknown target action" in bad.status.message
    assert caller.call(GetMappingTable, "/t5/mapper/get_table", GetMappingTable.Request()).mapping.iterations == 500_000


def test_mapper_reports_missing_sim_as_unavailable(graph, caller):
    from l3_mapper.node import MapperNode

    graph.add(MapperNode, "/t6/mapper", {"source_sim": "/t6/none", "target_sim": "/t6/none", "peer_wait_s": 0.5})
    graph.spin()
    t0 = time.monotonic()
    r = caller.send_goal(LearnMapping, "/t6/mapper/learn", mc_learn_goal(iterations=10)).result(check=False)
    assert r.status.code == Status.UNAVAILABLE and "/t6/none/reset is not available" in r.status.message
    assert time.monotonic() - t0 < 5.0  # peer_wait_s, not the 30 s call timeout


def test_mapper_refuses_sizes_over_the_limits_before_calling_the_simulators(graph, caller):
    """Issue 16: parallel 2**32 - 2 went through to the simulators; now it is refused at once
    (no simulator exists here, so a call that got as far as them would answer UNAVAILABLE)."""
    from l3_mapper.node import MapperNode

    graph.add(MapperNode, "/t6b/mapper", {"source_sim": "/t6b/none", "target_sim": "/t6b/none"})
    graph.spin()
    for field, value, rule in (("parallel", 2**32 - 2, "1..100000"), ("iterations", 2**32 - 1, "1..100000000")):
        goal = mc_learn_goal(**{"iterations": 10, field: value})
        r = caller.send_goal(LearnMapping, "/t6b/mapper/learn", goal).result(check=False)
        assert r.status.code == Status.INVALID_ARGUMENT and rule in r.status.message, r.status.message


def test_agent_rejects_bad_settings(graph, caller):
    from l3_agent.node import AgentNode

    graph.add(AgentNode, "t7")
    graph.spin()
    r = caller.send_goal(RunJob, "/t7/run_job", RunJob.Goal(settings_yaml="[1, 2")).result(check=False)
    assert r.status.code == Status.INVALID_ARGUMENT and "YAML" in r.status.message and r.state == "failed"
    goal = RunJob.Goal(settings_yaml="{stage: target, job: {domain: x}}")
    r = caller.send_goal(RunJob, "/t7/run_job", goal).result(check=False)
    assert r.status.code == Status.INVALID_ARGUMENT and "missing" in r.status.message


def test_spin_treats_the_shutdown_race_as_shutdown_and_real_errors_as_errors():
    """A signal that shuts the context down while rclpy builds a wait set surfaces as RCLError;
    spin_until_shutdown returns quietly then, and re-raises the same error on a live context."""
    from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

    from l3_common import lifecycle

    class RacingExecutor:
        def spin(self):
            raise _rclpy.RCLError("failed to initialize wait set: the given context is not valid")

    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node("spin_race", context=context)
    try:
        with pytest.raises(_rclpy.RCLError):
            lifecycle.spin_until_shutdown(node, RacingExecutor())  # the context is up: a real error
        context.try_shutdown()
        lifecycle.spin_until_shutdown(node, RacingExecutor())  # the context is down: a shutdown
    finally:
        node.destroy_node()
        context.try_shutdown()


def test_a_casebase_node_offers_its_services_with_its_retrieval_compiled():
    """Its first query must be answered as fast as the next: a learner's query times out in
    seconds (retrieval_timeout_s), numba's compile of the index takes longer (seen: a restarted
    case base answered no query for the rest of its job)."""
    import subprocess
    import sys

    probe = (
        "import rclpy\n"
        "rclpy.init()\n"
        "from l3_casebase.core import index, retrieval\n"
        "from l3_casebase.node import CaseBaseNode\n"
        "node = CaseBaseNode()\n"
        "kernels = (index._build, index._grid_lists, index.query_many, retrieval._read_cases)\n"
        "print(sum(len(k.signatures) > 0 for k in kernels))\n"
    )
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=300, check=True)
    assert out.stdout.split()[-1] == "4", out.stdout + out.stderr  # every kernel compiled
