"""Recording: a bag of a sim node's topics (its state, actions and markers) opens with rosbags
and mcap; counts match what was stepped."""

from __future__ import annotations

from pathlib import Path

import pytest

pytestmark = pytest.mark.ros
rclpy = pytest.importorskip("rclpy")

from ros_harness import wait_until  # noqa: E402

from l3_msgs.srv import ResetDomain, StepDomain  # noqa: E402


def test_bag_round_trip(graph, caller, ros_context, tmp_path):
    from l3_bringup.recording.recorder import BagWriter, start_recorder
    from l3_sim.node import SimNode

    graph.add(SimNode, "/rec/source", {"domain": "mountain_car_3d", "num_trials": 3, "observer_rate_hz": 0.0})
    graph.spin()
    bag = BagWriter(tmp_path / "bag", {"run": "test"})
    node, stop = start_recorder("rec", bag, context=ros_context)
    try:
        subs = wait_until(
            lambda: node.subscriptions_by_topic if len(node.subscriptions_by_topic) >= 3 else None,
            10,
            message="recorder subscriptions",
        )
        wait_until(lambda: all(s.get_publisher_count() > 0 for s in subs.values()), 10, message="matched publishers")
        caller.call(ResetDomain, "/rec/source/reset", ResetDomain.Request(seed=-1))
        for k in range(50):
            caller.call(StepDomain, "/rec/source/step", StepDomain.Request(actions=[k % 5, 1, -1]))
        wait_until(
            lambda: bag.counts.get("/rec/source/state", 0) == 51 and bag.counts.get("/rec/source/action") == 50,
            10,
            message="all messages recorded",
        )
    finally:
        stop()
    with pytest.raises(FileExistsError, match="refusing to overwrite"):
        BagWriter(tmp_path / "bag")

    from rosbags.highlevel import AnyReader

    with AnyReader([tmp_path / "bag"], default_typestore=bag.typestore) as reader:
        counts = {}
        for conn, _, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
            if conn.topic.endswith("state"):
                assert msg.num_trials == 3 and len(msg.states) == 12
    # state and action are reliable; the markers (one scene per state while someone listens)
    # are best-effort, so a busy machine may drop some of them
    markers = counts.pop("/rec/source/markers")
    assert counts == {"/rec/source/state": 51, "/rec/source/action": 50} and 0 < markers <= 51

    from mcap.reader import make_reader

    (mcap_file,) = (tmp_path / "bag").glob("*.mcap")
    with mcap_file.open("rb") as fh:
        reader = make_reader(fh)
        schemas = {s.name: s.encoding for s in reader.get_summary().schemas.values()}
        channels = {c.topic: c.message_encoding for c in reader.get_summary().channels.values()}
    assert schemas == {"l3_msgs/msg/BatchState": "ros2msg", "l3_msgs/msg/BatchAction": "ros2msg",
                       "visualization_msgs/msg/MarkerArray": "ros2msg"}  # fmt: skip
    assert set(channels.values()) == {"cdr"}
    assert "run: test" in (tmp_path / "bag" / "metadata.yaml").read_text()


def test_a_topic_selection_keeps_what_its_patterns_say():
    from l3_bringup.recording.recorder import DEFAULT_SELECTION, TopicSelection

    s = TopicSelection(include=(r"^source/",), exclude=(r"markers$",), rates=((r"state$", 4.0), (r".", 0.0)))
    assert s.keeps("source/state") and s.keeps("source/action")
    assert not s.keeps("source/markers") and not s.keeps("target/state")
    assert s.period_ns("source/state") == 250_000_000 and s.period_ns("source/action") == 0
    assert DEFAULT_SELECTION.keeps("agent/episode_stats") and DEFAULT_SELECTION.period_ns("target/markers") == 2e8
    with pytest.raises(ValueError, match="topic pattern"):
        TopicSelection(include=("(",))
    with pytest.raises(ValueError, match="must be >= 0"):
        TopicSelection(rates=(("state", -1.0),))


def test_l3_record_is_a_process_that_keeps_what_its_selection_says(graph, caller, ros_context, tmp_path):
    """``l3 record`` in its own process: only the topics its --include/--exclude keep, a --rate
    topic at most that often, every other message; SIGINT drains, closes the bag, exits 0."""
    import os
    import signal
    import subprocess
    import sys
    import time

    from l3_bringup.recording.recorder import l3_typestore
    from l3_sim.node import SimNode

    sim = graph.add(SimNode, "/recp/source", {"domain": "mountain_car_3d", "num_trials": 3, "observer_rate_hz": 0.0})
    graph.add(SimNode, "/recp/target", {"domain": "mountain_car_2d", "num_trials": 2, "observer_rate_hz": 0.0})
    graph.spin()
    bag = tmp_path / "bag"
    env = {**os.environ, "ROS_DOMAIN_ID": str(ros_context.get_domain_id())}
    proc = subprocess.Popen([sys.executable, "-m", "l3_bringup.cli", "record", "recp", "--out", str(bag),
                             "--include", "^source/", "--exclude", "markers$", "--rate", "state$=4"],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env,
                            start_new_session=True)  # fmt: skip
    try:
        assert proc.stdout.readline().startswith("recording /recp to")
        # it yields the CPU: niceness 19, its own session's autogroup at 10 where the kernel has them
        assert os.getpriority(os.PRIO_PROCESS, proc.pid) == 19
        group = Path(f"/proc/{proc.pid}/autogroup")
        if group.exists():
            assert group.read_text().split()[-1] == "10", group.read_text()
        wait_until(lambda: sim.state_pub.get_subscription_count() and sim.action_pub.get_subscription_count(), 20,
                   message="the recorder matched")  # fmt: skip
        caller.call(ResetDomain, "/recp/source/reset", ResetDomain.Request(seed=-1))
        caller.call(ResetDomain, "/recp/target/reset", ResetDomain.Request(seed=-1))
        steps, started = 0, time.monotonic()
        while time.monotonic() - started < 2.0:
            caller.call(StepDomain, "/recp/source/step", StepDomain.Request(actions=[1, 2, -1]))
            caller.call(StepDomain, "/recp/target/step", StepDomain.Request(actions=[0, 2]))
            steps += 1
            time.sleep(0.01)
        elapsed = time.monotonic() - started
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, out
    assert "recorded" in out and "messages on 2 topics" in out

    from rosbags.highlevel import AnyReader

    with AnyReader([bag], default_typestore=l3_typestore()) as reader:
        counts = {}
        for conn, _, _ in reader.messages():
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
    assert set(counts) == {"/recp/source/state", "/recp/source/action"}  # no target, no markers
    assert counts["/recp/source/action"] == steps  # every action message
    assert 2 <= counts["/recp/source/state"] <= 4 * elapsed + 2  # the state at most 4 a second


def test_l3_record_closes_its_bag_when_its_parent_dies(domain_id, tmp_path):
    """A parent that names itself in L3_PARENT_PID (as l3 demo does) killed with SIGKILL: the
    recorder stops as on SIGTERM, and its bag is complete (metadata.yaml written, readable)."""
    import os
    import signal
    import subprocess
    import sys
    import time

    bag = tmp_path / "bag"
    parent = f"""
import os, subprocess, sys, time
env = {{**os.environ, "L3_PARENT_PID": str(os.getpid())}}
subprocess.Popen([sys.executable, "-m", "l3_bringup.cli", "record", "orphan", "--out", {str(bag)!r}], env=env)
time.sleep(600)
"""
    proc = subprocess.Popen([sys.executable, "-c", parent], start_new_session=True)
    try:
        wait_until(lambda: (bag / "metadata.yaml").exists() or list(bag.glob("*.mcap")), 60, message="the bag opened")
        time.sleep(1.0)
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        wait_until(lambda: (bag / "metadata.yaml").is_file(), 30, message="the bag closed")
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    from rosbags.rosbag2 import Reader

    with Reader(bag) as reader:
        assert reader.message_count == 0  # (nothing published under /orphan: an empty, complete bag)
