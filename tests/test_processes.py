"""The node executables as real processes, talking over DDS (what `make demo` starts)."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest

pytestmark = pytest.mark.ros
rclpy = pytest.importorskip("rclpy")

from ros_harness import mc_learn_goal, stop_report, wait_until  # noqa: E402

from l3_msgs.action import LearnMapping, RunJob  # noqa: E402
from l3_msgs.msg import Status  # noqa: E402
from l3_msgs.srv import (  # noqa: E402
    DescribeCaseBase,
    GetMappingTable,
    QueryCases,
    ReleaseDomain,
    ResetDomain,
    StepDomain,
)


def test_executables_discover_each_other_and_answer(ros_context, tmp_path):
    from l3_bringup.experiments.graph import GraphClient, launch_graph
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
            ResetDomain,
            "/proc/target/reset",
            ResetDomain.Request(domain="mountain_car_3d", num_trials=2, reseed=True, seed=1),
        )
        assert reset.num_trials == 2 and len(reset.states) == 8
        step = c.call(StepDomain, "/proc/target/step", StepDomain.Request(actions=[1, 4]))
        assert step.rewards.tolist() == [-1.0, -1.0]
        assert c.call(DescribeCaseBase, "/proc/casebase/describe", DescribeCaseBase.Request()).case_bases == []
        empty = c.call(
            QueryCases,
            "/proc/casebase/query",
            QueryCases.Request(name="x", dimension=2, problems=[0.0, 0.0]),
            check=False,
        )
        assert empty.status.code == Status.NOT_FOUND
        table = c.call(GetMappingTable, "/proc/mapper/get_table", GetMappingTable.Request(), check=False)
        assert table.status.code == Status.FAILED_PRECONDITION
        c.call(ReleaseDomain, "/proc/target/release", ReleaseDomain.Request())
        goal = mc_learn_goal(0, iterations=500_000, parallel=5000)
        learned = c.send_goal(LearnMapping, "/proc/mapper/learn", goal).result().mapping
        assert np.asarray(learned.target_to_source).tolist() == [1, 0, 2, 0, 2]
        c.wait_for_action(RunJob, "/proc/agent/run_job")
    finally:
        client.destroy()
        graph.stop()
    assert [p.returncode for p in graph.processes] == [0] * 5, stop_report(graph)  # clean SIGINT shutdown
    owned = {p.pid for p in graph.processes}
    locks = [line for line in Path("/proc/locks").read_text().splitlines() if any(f" {pid} " in line for pid in owned)]
    assert locks == [] and SHM.is_dir()


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except FileNotFoundError:
        return False
    return state != "Z"  # a zombie has ended; it waits for its (dead) parent to be reaped


def test_no_node_outlives_a_killed_l3(tmp_path):
    """Issue 16: after kill -9 of the process that started the graph, every node ends."""
    import os
    import signal
    import subprocess
    import sys

    script = (
        "import sys, time\n"
        "from pathlib import Path\n"
        "from l3_bringup.experiments.graph import launch_graph\n"
        f"g = launch_graph('orphans', Path({str(tmp_path / 'logs')!r}))\n"
        "print(' '.join(str(p.pid) for p in g.processes), flush=True)\n"
        "time.sleep(600)\n"
    )
    parent = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    pids = [int(p) for p in parent.stdout.readline().split()]
    try:
        assert len(pids) == 5
        wait_until(lambda: all(_alive(p) for p in pids), 10, message="five node processes")
        time.sleep(3.0)  # the nodes are up and spinning
        os.kill(parent.pid, signal.SIGKILL)
        parent.wait()
        wait_until(lambda: not any(_alive(p) for p in pids), 20, interval_s=0.1, message="every node gone")
    finally:  # (a failed run must not leave its orphans behind)
        for pid in filter(_alive, pids):
            os.kill(pid, signal.SIGKILL)
    logs = "".join(p.read_text() for p in (tmp_path / "logs").glob("*.log"))
    assert "Traceback" not in logs


def test_a_burst_of_sigint_during_shutdown_ends_a_node_cleanly(tmp_path):
    """Issue 16: signals to the whole process group (ros2 launch + Ctrl-C, timeout -s INT)
    arrive more than once; the node must still exit 0 without a traceback."""
    import os
    import signal
    import subprocess

    from l3_bringup.experiments.graph import _executable

    for attempt in range(3):
        log = tmp_path / f"casebase{attempt}.log"
        with log.open("w") as out:
            node = subprocess.Popen(
                [_executable("l3_casebase", "casebase_node"), "--ros-args", "-r", f"__ns:=/burst{attempt}"],
                stdout=out,
                stderr=subprocess.STDOUT,
            )
            wait_until(lambda: "case bases in" in log.read_text(), 30, message="the node started")  # noqa: B023
            for _ in range(40):  # 40 SIGINTs 5 ms apart: some land in destroy_node / try_shutdown
                if node.poll() is not None:
                    break
                os.kill(node.pid, signal.SIGINT)
                time.sleep(0.005)
            assert node.wait(timeout=20) == 0, log.read_text()
        assert "Traceback" not in log.read_text() and "KeyboardInterrupt" not in log.read_text()


def test_a_node_that_does_not_stop_is_asked_for_its_stacks_then_killed(tmp_path):
    """SIGUSR1 makes a running node print every thread's stack to its log and go on serving;
    ``Graph.stop`` asks a node still running after its timeout for that, names it and kills it."""
    import signal
    import subprocess
    import sys

    from l3_bringup.experiments.graph import Graph, _executable

    log = tmp_path / "casebase.log"
    with log.open("w") as out:
        node = subprocess.Popen([_executable("l3_casebase", "casebase_node"), "--ros-args", "-r", "__ns:=/stacks"],
                                stdout=out, stderr=subprocess.STDOUT)  # fmt: skip
    try:
        wait_until(lambda: "case bases in" in log.read_text(), 30, message="the node started")
        node.send_signal(signal.SIGUSR1)
        wait_until(lambda: "most recent call first" in log.read_text(), 10, message="the stacks")
        assert node.poll() is None and "spin" in log.read_text()  # the main thread's stack: the executor's spin
    finally:
        node.send_signal(signal.SIGINT)
        assert node.wait(timeout=20) == 0, log.read_text()

    stubborn = tmp_path / "stubborn.log"  # a process that ignores SIGINT, dumping its stack on SIGUSR1
    code = ("import faulthandler, signal, time; signal.signal(signal.SIGINT, signal.SIG_IGN); "
            "faulthandler.register(signal.SIGUSR1, all_threads=True); print('up', flush=True); "
            "time.sleep(120)")  # fmt: skip
    out = stubborn.open("w")
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=out, stderr=subprocess.STDOUT, start_new_session=True)
    wait_until(lambda: "up" in stubborn.read_text(), 10, message="the stubborn process")
    graph = Graph("stacks", [proc], [out])
    started = time.monotonic()
    graph.stop(timeout_s=1.0)
    assert graph.stuck == ["source"] and proc.returncode == -signal.SIGKILL
    assert "most recent call first" in stubborn.read_text() and time.monotonic() - started < 10


def test_sigterm_to_a_demo_closes_its_bags_and_says_so(tmp_path):
    """Issue 16: a stop signal to ``l3 demo`` mid-run (a job scheduler's SIGTERM) ends it with
    128 + 15, a one-line message and no traceback; both bags are complete, no node is left."""
    import signal
    import subprocess
    import sys

    from rosbags.highlevel import AnyReader

    runs = tmp_path / "runs"
    demo = subprocess.Popen(
        [sys.executable, "-c", "import sys; from l3_bringup.cli import main; sys.exit(main(sys.argv[1:]))",
         "demo", "--runs-dir", str(runs)],
        stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True,
    )  # fmt: skip
    try:
        wait_until(lambda: any(runs.glob("*/logs/agent.log")), 60, interval_s=0.2, message="the graph launched")
        time.sleep(10.0)  # mid-run: the source stage is learning through the graph
        demo.send_signal(signal.SIGTERM)
        _, err = demo.communicate(timeout=60)
    finally:
        if demo.poll() is None:
            demo.kill()
    assert demo.returncode == 128 + signal.SIGTERM, err
    assert "stopped by SIGTERM" in err and "Traceback" not in err, err
    run = next(runs.iterdir())
    for bag in ("bag", "bag_services"):
        assert (run / bag / "metadata.yaml").is_file()
    with AnyReader([run / "bag"]) as reader:
        assert reader.message_count > 0
    logs = "".join(p.read_text() for p in (run / "logs").glob("*.log"))
    assert "Traceback" not in logs
