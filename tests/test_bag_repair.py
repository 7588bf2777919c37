"""``l3 bag repair``: a bag cut short by a crash becomes a complete bag again (issue 16)."""

from __future__ import annotations

import numpy as np
import pytest
from rosbags.highlevel import AnyReader

from l3_agent.core.runner import LearningCurves
from l3_bringup.cli import main
from l3_bringup.recording.bags import episode_curves, repair
from l3_bringup.recording.recorder import BagWriter


def crashed_bag(tmp_path, keep: float):
    """A bag of 30 trials x 2000 episodes of episode_stats, then cut as a kill -9 leaves it:
    no metadata.yaml, the MCAP file ending ``keep`` of the way through."""
    rng = np.random.default_rng(3)
    n, e = 30, 2000
    curves = LearningCurves(rng.normal(-300, 50, (n, e)), rng.integers(100, 900, (n, e)), np.ones((n, e)),
                            rng.uniform(size=(n, e)))  # fmt: skip
    bag = BagWriter(tmp_path / "bag", {"note": "before the crash"})
    from l3_bringup.recording.bags import write_curves

    write_curves(bag, "/l3/agent/episode_stats", "demo", "SARSA(λ)", curves, 10**18)
    bag.close()
    (tmp_path / "bag" / "metadata.yaml").unlink()
    mcap = next((tmp_path / "bag").glob("*.mcap"))
    data = mcap.read_bytes()
    mcap.write_bytes(data[: int(len(data) * keep)])
    return curves


def test_a_truncated_bag_is_repaired_into_a_complete_one(tmp_path):
    curves = crashed_bag(tmp_path, keep=0.6)
    with pytest.raises(Exception):  # noqa: B017 - rosbags' own error types: the bag has no metadata.yaml
        AnyReader([tmp_path / "bag"]).open()
    result = repair(tmp_path / "bag", tmp_path / "fixed")
    kept = result.counts["/l3/agent/episode_stats"]
    assert 0 < kept < 2000 and len(result.damage) == 1 and "truncated" in result.damage[0]
    with AnyReader([tmp_path / "fixed"]) as reader:  # the standard reader: metadata.yaml and the index
        assert reader.message_count == kept
        stamps = [t for _, t, _ in reader.messages()]
    assert stamps == [10**18 + k for k in range(kept)]
    from mcap.reader import make_reader  # the mcap tools' reader: the summary and its statistics

    with next((tmp_path / "fixed").glob("*.mcap")).open("rb") as fh:
        summary = make_reader(fh).get_summary()
    assert summary is not None and sum(summary.statistics.channel_message_counts.values()) == kept
    again = episode_curves([tmp_path / "fixed"])
    assert again.damage == []
    np.testing.assert_array_equal(again.curves["SARSA(λ)"].returns, curves.returns[:, :kept])


def test_the_cli_repairs_next_to_the_bag_and_says_what_it_kept(tmp_path, capsys):
    crashed_bag(tmp_path, keep=0.8)
    assert main(["bag", "repair", str(tmp_path / "bag")]) == 0
    out = capsys.readouterr().out
    assert "damaged:" in out and "/l3/agent/episode_stats" in out and out.strip().endswith("bag-repaired")
    assert (tmp_path / "bag-repaired" / "metadata.yaml").is_file()
    # a repair never overwrites: run again it says so in one line and exits 2, no traceback
    assert main(["bag", "repair", str(tmp_path / "bag")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "bag-repaired already exists" in err and "remove it" in err


WRITER = """
import sys, time
from l3_bringup.recording.recorder import BagWriter
from l3_msgs.msg import Status
from rclpy.serialization import serialize_message

bag = BagWriter(sys.argv[1], {}, chunk_period_s=float(sys.argv[2]))
start = time.time()
k = 0
while True:  # 200 small messages a second, stamped with the wall clock, until killed
    now = time.time()
    bag.write("/l3/status", "l3_msgs/msg/Status", int(now * 1e9), serialize_message(Status(code=k % 6)))
    k += 1
    if k == 50:
        print("writing", flush=True)
    time.sleep(0.005)
"""


def test_kill_9_of_a_writing_process_loses_at_most_the_last_chunk_period(tmp_path):
    """Issue 16: a bag whose writer is killed is readable up to its last closed chunk, and
    chunks close every chunk_period_s (1 s), not only at 1 MiB (hours of small messages)."""
    import signal
    import subprocess
    import sys
    import time

    from l3_bringup.recording.bags import iter_messages

    proc = subprocess.Popen([sys.executable, "-c", WRITER, str(tmp_path / "bag"), "1.0"], stdout=subprocess.PIPE,
                            text=True)  # fmt: skip
    assert proc.stdout.readline().strip() == "writing"
    time.sleep(3.5)
    killed_ns = time.time_ns()
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert not (tmp_path / "bag" / "metadata.yaml").exists()  # as a crash leaves it
    result = repair(tmp_path / "bag", tmp_path / "fixed")
    stamps = [t for _, _, t, _ in iter_messages(tmp_path / "fixed")]
    assert len(stamps) >= 400  # 3.5 s at 200 messages a second, less the open chunk
    assert (killed_ns - stamps[-1]) / 1e9 <= 1.2  # at most chunk_period_s lost (plus scheduling slack)
    assert result.counts["/l3/status"] == len(stamps)
