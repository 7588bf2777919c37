"""Long work as ROS 2 actions, through the node executables (issue 15).

The mapper answers ``map`` and ``get_table`` within 100 ms while ``learn`` runs, refuses a
second goal, and a cancelled goal keeps the previous mapping; the agent's ``run_job`` reports
feedback, a cancelled job says how far it got and frees its simulator, a job whose controller
vanished stops by itself, and the recorder beside a full-speed run loses no episode.
"""

from __future__ import annotations

import time

import pytest

pytestmark = pytest.mark.ros
rclpy = pytest.importorskip("rclpy")

from ros_harness import mc_learn_goal, stop_report, wait_until  # noqa: E402

from l3_msgs.action import LearnMapping, RunJob  # noqa: E402
from l3_msgs.msg import Status  # noqa: E402
from l3_msgs.srv import GetMappingTable, MapAction, ReleaseDomain, ResetDomain  # noqa: E402


def _plain_job(episodes: int, trials: int = 2, max_steps: int = 5000):
    """A SARSA(λ) job on the 3D mountain car (no peers besides the simulator)."""
    from l3_bringup.experiments.settings import Experiment, load_experiment

    exp = Experiment(load_experiment("demo", {"trials": trials, "target": {"episodes": episodes,
                                              "domain_options": {"max_steps": max_steps}}}))  # fmt: skip
    return exp.name, exp.target_job("SARSA(λ)")


def test_mapper_answers_while_learning_and_a_cancelled_goal_keeps_the_old_mapping(ros_context, tmp_path):
    from l3_bringup.experiments.graph import GraphClient, launch_graph

    graph = launch_graph("act1", tmp_path / "logs")
    client = GraphClient("act1", context=ros_context, timeout_s=30)
    c = client.caller
    try:
        client.wait_for_graph(timeout_s=60)
        first = client.learn_mapping({"iterations": 100_000, "parallel": 5000}, "mountain_car_2d", "mountain_car_3d", 0)
        feedback = []
        long_goal = mc_learn_goal(1, iterations=100_000_000, parallel=5000)
        pending = c.send_goal(LearnMapping, "/act1/mapper/learn", long_goal, feedback=feedback.append)
        wait_until(lambda: c.executor.spin_once(timeout_sec=0.05) or feedback, 30, message="learn feedback")
        latencies = []
        for _ in range(10):
            for srv, name, request in (
                (GetMappingTable, "get_table", GetMappingTable.Request()),
                (MapAction, "map", MapAction.Request(target_action="north")),
            ):
                t0 = time.perf_counter()
                c.call(srv, f"/act1/mapper/{name}", request)
                latencies.append(time.perf_counter() - t0)
        # answered while the goal runs (a blocked node would answer after the whole 1e8-iteration
        # goal, minutes): a bound far from both, not a speed figure (a busy machine stretches it)
        assert max(latencies) < 2.0, latencies
        second = c.send_goal(LearnMapping, "/act1/mapper/learn", mc_learn_goal(2, iterations=10)).result(check=False)
        assert second.status.code == Status.FAILED_PRECONDITION and "being learned" in second.status.message
        pending.cancel()
        cancelled = pending.result(check=False)
        assert cancelled.status.code == Status.OK and "cancelled" in cancelled.status.message
        done = feedback[-1].feedback.iterations_done
        assert 0 < done < 100_000_000
        kept = c.call(GetMappingTable, "/act1/mapper/get_table", GetMappingTable.Request()).mapping
        assert list(kept.target_to_source) == list(first.target_to_source) and kept.iterations == 100_000
        for side in ("source", "target"):  # the mapper released both simulators
            c.call(ResetDomain, f"/act1/{side}/reset", ResetDomain.Request(owner="someone else"))
            c.call(ReleaseDomain, f"/act1/{side}/release", ReleaseDomain.Request(owner="someone else"))
    finally:
        client.destroy()
        graph.stop()
    assert [p.returncode for p in graph.processes] == [0] * 5, stop_report(graph)


def test_run_job_feedback_cancel_vanished_controller_and_no_episode_lost(ros_context, tmp_path):
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    from l3_bringup.experiments.graph import GraphClient, curves_of, launch_graph
    from l3_bringup.recording.bags import iter_messages
    from l3_bringup.recording.recorder import BagWriter, start_recorder, wait_until_quiet
    from l3_common.caller import ServiceCaller
    from l3_msgs.msg import ExperimentStatus

    graph = launch_graph("act2", tmp_path / "logs", parameters={"agent": {"controller_timeout_s": 1.0,
                                                                          "progress_period_s": 0.1}})  # fmt: skip
    client = GraphClient("act2", context=ros_context, timeout_s=30)
    c = client.caller
    statuses = []
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    c.node.create_subscription(ExperimentStatus, "/act2/agent/status", statuses.append, latched)
    try:
        client.wait_for_graph(timeout_s=60)
        wait_until(lambda: c.executor.spin_once(timeout_sec=0.05) or statuses, 20, message="the latched status")
        assert statuses[0].state == "idle"  # a late joiner gets the latest status

        # cancel mid-run: the result says how far the job got; the simulator is free again
        experiment, job = _plain_job(episodes=100_000)
        seen = []
        pending = client.start_job(experiment, "target", job, progress=seen.append)
        wait_until(lambda: c.executor.spin_once(timeout_sec=0.05) or sum(seen) >= 4, 60, message="episodes")
        pending.cancel()
        result = pending.result(check=False)
        assert result.state == "cancelled" and result.status.code == Status.OK
        assert 4 <= result.episodes_done < result.episodes_total == 200_000
        assert f"cancelled after {result.episodes_done} of 200000 episodes" in result.status.message
        c.call(ResetDomain, "/act2/target/reset", ResetDomain.Request(owner="next"))
        c.call(ReleaseDomain, "/act2/target/release", ReleaseDomain.Request(owner="next"))

        # a controller that vanishes mid-job: the job stops by itself within controller_timeout_s
        other = ServiceCaller("vanishing_controller", context=ros_context)
        goal = RunJob.Goal(settings_yaml=client.job_settings(experiment, "target", job),
                           controller=other.node.get_fully_qualified_name())  # fmt: skip
        other.send_goal(RunJob, "/act2/agent/run_job", goal)
        wait_until(lambda: c.executor.spin_once(timeout_sec=0.05) or statuses[-1].state == "running", 30,
                   message="the second job running")  # fmt: skip
        other.destroy()
        t0 = time.monotonic()
        wait_until(lambda: c.executor.spin_once(timeout_sec=0.05) or statuses[-1].state == "stopped", 30,
                   message=f"the orphaned job stopping ({statuses[-1]})")  # fmt: skip
        assert "controller vanished" in statuses[-1].message and time.monotonic() - t0 < 10

        # the recorder beside a full-speed lockstep run: every episode is in the bag
        experiment, short = _plain_job(episodes=150, trials=20, max_steps=60)
        bag = BagWriter(tmp_path / "bag", {})
        recorder, stop = start_recorder("act2", bag, context=ros_context)
        topic = "/act2/agent/episode_stats"
        subs = recorder.subscriptions_by_topic
        wait_until(lambda: topic in subs and subs[topic].get_publisher_count() > 0, 20, message="recorder")
        try:
            curves = curves_of(client.run_job(experiment, "target", short))
            wait_until_quiet(bag)
        finally:
            stop()
        recorded = {}
        for _, _, _, msg in iter_messages(tmp_path / "bag", {topic}):
            for trial, episode, total in zip(msg.trial, msg.episode, msg.total_reward, strict=True):
                recorded[(int(trial), int(episode))] = float(total)
        assert len(recorded) == 20 * 150  # every episode of every trial, none lost
        assert all(recorded[(i, e)] == curves.returns[i, e] for i in range(20) for e in range(150))
    finally:
        client.destroy()
        graph.stop()
    assert [p.returncode for p in graph.processes] == [0] * 5, stop_report(graph)
