"""Peers that die mid-run, as real processes (issue 16): the agent goes on as plain RL while
its case base (or mapper) is gone, says so once, and uses it again when it is back; a job
whose simulator dies stops and says why; the other nodes keep serving."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

pytestmark = pytest.mark.ros
rclpy = pytest.importorskip("rclpy")

from ros_harness import wait_until  # noqa: E402

from l3_msgs.msg import Status  # noqa: E402

RELEARN = """
import rclpy
from ros_harness import mc_learn_goal
from l3_common.caller import ServiceCaller
from l3_msgs.action import LearnMapping
rclpy.init()
caller = ServiceCaller("relearn", timeout_s=60)
caller.send_goal(LearnMapping, "/dp1/mapper/learn", mc_learn_goal(0, iterations=100_000, parallel=5000)).result()
caller.destroy()
rclpy.shutdown()
"""
FAST = {"retrieval_timeout_s": 0.5, "peer_retry_s": 0.5, "call_timeout_s": 3.0}


def _l3_job(episodes: int, **heuristic):
    from l3_bringup.experiments.settings import Experiment, load_experiment

    exp = Experiment(load_experiment("demo", {"trials": 2, "target": {"episodes": episodes,
                                              "domain_options": {"max_steps": 400}}}))  # fmt: skip
    job = exp.target_job("L3-SARSA(λ)")
    return exp.name, replace(job, heuristic=replace(job.heuristic, case_base="grid", **heuristic))


def _grid_case_base():
    """Cases all over the 2D car's states, 'right' when moving right, else 'left'."""
    from l3_casebase.core import CaseBase

    x, v = np.meshgrid(np.linspace(-1.2, 0.6, 19), np.linspace(-0.07, 0.07, 15))
    problems = np.column_stack([x.ravel(), v.ravel()])
    actions = np.where(problems[:, 1] > 0, 2, 0)
    return CaseBase("grid", "mountain_car_2d", ("x", "x_dot"), ("left", "neutral", "right"), problems, actions,
                    np.zeros(len(problems)))  # fmt: skip


def _restart(graph, sub: str, args: list[str], log):
    """Start node ``sub`` of ``graph`` again (same executable and arguments)."""
    index = [n[2] for n in __import__("l3_bringup.experiments.graph", fromlist=["NODES"]).NODES].index(sub)
    graph.processes[index] = subprocess.Popen(args, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)


def test_casebase_killed_mid_job_then_back_and_mapper_gone_at_the_start(ros_context, tmp_path):
    from l3_bringup.experiments.graph import GraphClient, curves_of, launch_graph

    db = tmp_path / "cb.sqlite"
    graph = launch_graph("dp1", tmp_path / "logs", parameters={"agent": FAST, "casebase": {"database": str(db)}})
    client = GraphClient("dp1", context=ros_context, timeout_s=30)
    casebase = graph.processes[2]
    try:
        client.wait_for_graph(timeout_s=60)
        client.insert_case_base(_grid_case_base())
        experiment, job = _l3_job(60, mapping=[1, 0, 2, 0, 2])
        seen = []
        pending = client.start_job(experiment, "target", job, progress=seen.append)
        wait_until(lambda: client.caller.executor.spin_once(timeout_sec=0.05) or sum(seen) >= 10, 60, message="10 eps")
        args = [casebase.args[0], *casebase.args[1:]]
        casebase.send_signal(signal.SIGKILL)
        casebase.wait()
        wait_until(lambda: client.caller.executor.spin_once(timeout_sec=0.05) or sum(seen) >= 40, 120,
                   message="episodes with the case base gone")  # fmt: skip
        with open(tmp_path / "logs" / "casebase-again.log", "w") as log:
            _restart(graph, "casebase", args, log)
            result = pending.result()
        outputs = __import__("json").loads(result.result_json)
        assert len(outputs["peer_outages"]) == 1, outputs["peer_outages"]
        (outage,) = outputs["peer_outages"]
        assert outage["peer"] == "casebase" and 10 <= outage["down_at_episodes_done"] < 40
        assert outage["back_at_episodes_done"] >= 40  # it came back and was used again
        fraction = curves_of(outputs).heuristic_fraction
        assert fraction[:, :4].mean() > 0 and fraction[:, -3:].mean() > 0  # cases before the kill and after
        assert result.state == "done" and result.episodes_done == 120
        log_text = (tmp_path / "logs" / "agent.log").read_text()
        assert log_text.count("casebase gone at") == 1  # warned once

        # the mapper gone at the start: plain RL, said once; the mapper back with a mapping: cases again
        mapper = graph.processes[3]
        mapper_args = list(mapper.args)
        mapper.send_signal(signal.SIGKILL)
        mapper.wait()
        experiment, job = _l3_job(40)  # (its mapping from the mapper)
        seen.clear()
        pending = client.start_job(experiment, "target", job, progress=seen.append)
        wait_until(lambda: client.caller.executor.spin_once(timeout_sec=0.05) or sum(seen) >= 10, 60, message="eps")
        spare_args = [a.replace("/dp1/target", "/dp1/spare") for a in graph.processes[1].args]
        with open(tmp_path / "logs" / "mapper-again.log", "w") as log, open(tmp_path / "logs" / "spare.log", "w") as sl:
            # the job holds the target simulator's lease: the mapper comes back learning on a spare one
            spare = subprocess.Popen(spare_args, stdout=sl, stderr=subprocess.STDOUT, start_new_session=True)
            graph.processes.append(spare)
            _restart(graph, "mapper", [*mapper_args, "-p", "target_sim:=spare"], log)
            # (from another process: an action client of this process matched to the killed mapper
            # kept goals to its replacement from being answered, rmw_fastrtps on Jazzy)
            subprocess.run([sys.executable, "-c", RELEARN], check=True, timeout=120, cwd=Path(__file__).parent)
            result = pending.result()
        outputs = __import__("json").loads(result.result_json)
        (outage,) = outputs["peer_outages"]
        assert outage["peer"] == "mapper" and outage["down_at_episodes_done"] == 0 and "back_at_episodes_done" in outage
        fraction = curves_of(outputs).heuristic_fraction
        assert fraction[:, :2].max() == 0 and fraction[:, -3:].mean() > 0
    finally:
        client.destroy()
        graph.stop()


def test_a_job_whose_simulator_dies_stops_and_says_why(ros_context, tmp_path):
    from l3_bringup.experiments.graph import GraphClient, launch_graph
    from l3_msgs.srv import DescribeCaseBase

    graph = launch_graph("dp2", tmp_path / "logs", parameters={"agent": FAST})
    client = GraphClient("dp2", context=ros_context, timeout_s=30)
    try:
        client.wait_for_graph(timeout_s=60)
        experiment, job = _l3_job(100_000, mapping=[1, 0, 2, 0, 2])
        job = replace(job, heuristic=replace(job.heuristic, type="none"))
        seen = []
        pending = client.start_job(experiment, "target", job, progress=seen.append)
        wait_until(lambda: client.caller.executor.spin_once(timeout_sec=0.05) or sum(seen) >= 4, 60, message="eps")
        graph.processes[1].send_signal(signal.SIGKILL)  # the target simulator
        t0 = time.monotonic()
        result = pending.result(check=False)
        assert time.monotonic() - t0 < 10  # call_timeout_s (3 s), not forever
        assert result.state == "failed" and result.status.code == Status.UNAVAILABLE
        assert "target/step did not answer" in result.status.message
        ok = client.caller.call(DescribeCaseBase, "/dp2/casebase/describe", DescribeCaseBase.Request())
        assert ok.status.code == Status.OK
        assert all(p.poll() is None for k, p in enumerate(graph.processes) if k != 1)
    finally:
        client.destroy()
        graph.stop()


def test_a_read_sent_while_its_killed_server_is_still_in_the_graph_is_answered_by_the_new_one(ros_context, tmp_path):
    """For its DDS lease a SIGKILLed server stays in the graph: a request sent before its
    replacement has matched reaches no live server and is lost. A read (``resend_s``) is sent
    again and answered by the new node; without it the call waits out its whole timeout."""
    from l3_bringup.experiments.graph import _executable
    from l3_common.caller import ServiceCaller
    from l3_msgs.srv import DescribeCaseBase

    args = [_executable("l3_casebase", "casebase_node"), "--ros-args", "-r", "__ns:=/rs/casebase",
            "-p", f"database:={tmp_path / 'cb.sqlite'}"]  # fmt: skip
    caller = ServiceCaller("resend", context=ros_context, timeout_s=60)
    with open(tmp_path / "casebase.log", "w") as log:
        node = subprocess.Popen(args, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        caller.call(DescribeCaseBase, "/rs/casebase/describe", DescribeCaseBase.Request())
        node.kill()
        node.wait()
        with open(tmp_path / "casebase-again.log", "w") as log:
            node = subprocess.Popen(args, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
        started = time.monotonic()
        answer = caller.call(DescribeCaseBase, "/rs/casebase/describe", DescribeCaseBase.Request(), timeout_s=45,
                             resend_s=0.5)  # fmt: skip
        assert answer.status.code == Status.OK and time.monotonic() - started < 45
    finally:
        caller.destroy()
        node.kill()
        node.wait()


class _LossyActionHandle:
    """An action server's rcl handle whose first ``lose`` responses of one kind never leave.

    Fast DDS sends a response only once the server has matched the client's response reader,
    waiting at most its writer's ``max_blocking_time`` (100 ms); later, rmw reports a timeout
    and rclpy goes on with a warning (the goal runs, the response is gone). The first answers
    to a new client, under load, can be lost that way: this handle loses them on purpose.
    """

    def __init__(self, handle, kind: str, lose: int):
        self._handle, self._kind, self.lost = handle, kind, 0
        self._lose = lose

    def __enter__(self):
        return self._handle.__enter__()

    def __exit__(self, *exc):
        return self._handle.__exit__(*exc)

    def __getattr__(self, name):
        attr = getattr(self._handle, name)
        if name != f"send_{self._kind}_response":
            return attr

        def send(header, response):
            if self.lost < self._lose:
                self.lost += 1
                return None
            return attr(header, response)

        return send


@pytest.mark.parametrize("kind", ["goal", "result"])
def test_a_goal_whose_answer_was_lost_is_still_followed_to_its_result(ros_context, kind):
    """A lost goal response: the server holds the goal (its status topic lists it) and runs it;
    the client takes the goal from the status and waits for its result, never sending a second
    goal. A lost result response: the client asks for the result again. Without either, the
    call waits out its whole timeout (30 s here) with the job done."""
    from rclpy.action import ActionServer
    from ros_harness import NodeSpinner

    from l3_common.caller import ServiceCaller
    from l3_msgs.action import LearnMapping

    runs = []

    def execute(goal_handle):
        runs.append(goal_handle.request.seed)
        goal_handle.publish_feedback(LearnMapping.Feedback(iterations_done=1, iterations_total=1))
        goal_handle.succeed()
        return LearnMapping.Result(status=Status(code=Status.OK))

    node = rclpy.create_node("lossy", namespace="/lossy", context=ros_context)
    server = ActionServer(node, LearnMapping, "learn", execute)
    server._handle = lossy = _LossyActionHandle(server._handle, kind, lose=2)
    spinner = NodeSpinner(ros_context, [node])
    caller = ServiceCaller("asker", context=ros_context, timeout_s=30)
    try:
        started = time.monotonic()
        result = caller.send_goal(LearnMapping, "/lossy/learn", LearnMapping.Goal(seed=7)).result(timeout_s=20)
        took = time.monotonic() - started
    finally:
        caller.destroy()
        spinner.stop()
    assert lossy.lost >= 1 and result.status.code == Status.OK
    assert runs == [7] and took < 10, (runs, took)  # one goal ran, and the answer came long before 30 s


def test_a_goal_the_server_turns_down_is_rejected_at_once(ros_context):
    """The first copy's rejection is the server's answer: no waiting for a status, no copy."""
    from rclpy.action import ActionServer, GoalResponse
    from ros_harness import NodeSpinner

    from l3_common.caller import ServiceCaller
    from l3_common.service import RemoteError
    from l3_msgs.action import LearnMapping

    asked = []

    def turn_down(goal):
        asked.append(goal.seed)
        return GoalResponse.REJECT

    node = rclpy.create_node("picky", namespace="/picky", context=ros_context)
    ActionServer(node, LearnMapping, "learn", lambda handle: None, goal_callback=turn_down)
    spinner = NodeSpinner(ros_context, [node])
    caller = ServiceCaller("asker", context=ros_context, timeout_s=30)
    try:
        started = time.monotonic()
        with pytest.raises(RemoteError, match="goal rejected"):
            caller.send_goal(LearnMapping, "/picky/learn", LearnMapping.Goal(seed=3), resend_s=5.0)
        took = time.monotonic() - started
    finally:
        caller.destroy()
        spinner.stop()
    assert asked == [3] and took < 5.0, (asked, took)
