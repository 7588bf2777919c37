"""A recorded graph run (``l3 demo`` on a tiny config): the bag decodes with rosbags and mcap,
its counts match what the nodes published, its analysis equals the run's metrics.json, and a
truncated copy reports the file and offset while the part before the damage still analyses."""

from __future__ import annotations

import json
import re
import threading
import time

import numpy as np
import pytest
import yaml
from layout_panels import layout_panels

pytestmark = pytest.mark.ros
rclpy = pytest.importorskip("rclpy")

TINY = {
    "base": "demo.yaml",
    "trials": 2,
    "source": {"episodes": 12, "domain_options": {"max_steps": 400}},
    "target": {"episodes": 8, "domain_options": {"max_steps": 300}},
    "casebase": {"num_cases": 60},
    "mapping": {"iterations": 20000},
}


@pytest.fixture(scope="module")
def demo_run(tmp_path_factory, domain_id):
    from l3_bringup import cli
    from l3_bringup.experiments.settings import CONFIG_DIR

    root = tmp_path_factory.mktemp("demo")
    config = root / "tiny.yaml"
    config.write_text(yaml.safe_dump({**TINY, "base": str(CONFIG_DIR / "demo.yaml")}))
    assert cli.main(["demo", "--config", str(config), "--runs-dir", str(root / "runs")]) == 0
    (run_dir,) = (root / "runs").iterdir()
    return run_dir


def test_bag_decodes_with_both_readers_and_counts_match_what_was_published(demo_run):
    from mcap.reader import make_reader
    from rosbags.highlevel import AnyReader

    from l3_bringup.recording.recorder import l3_typestore

    bag = demo_run / "bag"
    stats: dict[str, set] = {}
    counts: dict[str, int] = {}
    with AnyReader([bag], default_typestore=l3_typestore()) as reader:
        for conn, _, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
            if conn.msgtype == "l3_msgs/msg/EpisodeStats":
                stats.setdefault(msg.algorithm, set()).update(
                    zip(msg.trial.tolist(), msg.episode.tolist(), strict=True)
                )
        declared = {c.topic: c.msgcount for c in reader.connections}
    assert counts == declared  # every message the metadata lists decodes
    with next(bag.glob("*.mcap")).open("rb") as fh:
        summary = make_reader(fh).get_summary()
        assert {ch.message_encoding for ch in summary.channels.values()} == {"cdr"}
        assert {s.encoding for s in summary.schemas.values()} == {"ros2msg"}
        assert {c.compression for c in summary.chunk_indexes} == {"zstd"}
        assert sum(summary.statistics.channel_message_counts.values()) == sum(counts.values())
    ns = next(t for t in counts if t.endswith("/target/state")).rsplit("/", 2)[0]
    # service introspection: every step request and response of the target sim is in bag_services
    from l3_bringup.recording.bags import iter_messages

    events: dict[str, int] = {}
    for topic, msgtype, _, msg in iter_messages(demo_run / "bag_services"):
        events[topic] = events.get(topic, 0) + 1
        assert msgtype.endswith("_Event") and msg.info.event_type in (1, 2)  # REQUEST_RECEIVED, RESPONSE_SENT
        if topic.endswith("/target/step/_service_event") and msg.request:
            assert len(msg.request[0].actions) in (
                2,
                1000,
            )  # contents: the request (agent's 2 trials, mapper's 1000 cars)
    # (the action topic is best-effort and at most 50 a second, issue 15; every step is in the events)
    steps = events[f"{ns}/target/step/_service_event"] // 2
    assert 0 < counts[f"{ns}/target/action"] <= steps
    assert events[f"{ns}/casebase/query/_service_event"] > 0  # L3-SARSA(λ)'s retrievals through the graph
    with next((demo_run / "bag_services").glob("*.mcap")).open("rb") as fh:
        schemas = {s.name for s in make_reader(fh).get_summary().schemas.values()}
    assert "l3_msgs/srv/StepDomain_Event" in schemas
    # the agent published one entry per finished episode, the in-process learners were added
    expected = {"source": 12, "SARSA(λ)": 8, "HA-SARSA(λ)": 8, "L3-SARSA(λ)": 8}
    assert {k: len(v) for k, v in stats.items()} == {k: 2 * e for k, e in expected.items()}
    # the simulator publishes a state per reset and per step, an action per step
    for side in ("source", "target"):
        assert counts[f"{ns}/{side}/state"] > counts[f"{ns}/{side}/action"] > 0


def test_analysis_of_the_bag_equals_the_runs_metrics(demo_run, tmp_path):
    from l3_bringup import cli

    assert cli.main(["analyze", str(demo_run / "bag"), "--out", str(tmp_path / "a")]) == 0
    from_bag = json.loads((tmp_path / "a" / "metrics.json").read_text())
    from_run = json.loads((demo_run / "metrics.json").read_text())
    assert from_bag["run"]["algorithms"] == from_run["run"]["algorithms"]
    for label in from_run["run"]["algorithms"]:
        assert from_bag[label] == from_run[label], label
    assert (tmp_path / "a" / "plots" / "learning_curves.png").stat().st_size > 10_000
    assert (tmp_path / "a" / "plots" / "t_test.png").exists()


def test_truncated_bag_names_file_and_offset_and_the_rest_still_analyses(demo_run, tmp_path, capsys):
    from l3_bringup.recording.bags import BagDamaged, episode_curves, iter_messages

    data = next((demo_run / "bag").glob("*.mcap")).read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: int(len(data) * 0.6)])
    seen = 0
    with pytest.raises(BagDamaged) as info:
        for _ in iter_messages(cut):
            seen += 1
    assert seen > 0 and str(cut) in str(info.value) and "byte offset" in str(info.value)
    assert 0 < info.value.offset <= len(data) * 0.6
    read = episode_curves([cut])
    assert read.damage and read.curves  # the messages before the damage were used
    full = episode_curves([demo_run / "bag"])
    for label, curves in read.curves.items():
        e = curves.returns.shape[1]
        np.testing.assert_array_equal(curves.returns, full.curves[label].returns[:, :e])
    garbage = tmp_path / "garbage.mcap"
    garbage.write_bytes(b"not an mcap file at all")
    with pytest.raises(BagDamaged, match=r"garbage\.mcap"):
        list(iter_messages(garbage))
    with pytest.raises(FileNotFoundError, match="no bag at"):
        list(iter_messages(tmp_path / "missing"))


def _cut_after_first_episode(mcap_file, algorithm: str, trials: int) -> int:
    """The byte offset just past the chunk that completes ``algorithm``'s first episode (every
    trial's episode 0), read with mcap's own stream reader: a chunk's messages are yielded once
    the whole chunk is read, so the file position then is the chunk's end."""
    from mcap.records import Channel, Message, Schema
    from mcap.stream_reader import StreamReader

    from l3_bringup.recording.recorder import l3_typestore

    store, schemas, channels, seen = l3_typestore(), {}, {}, set()
    with mcap_file.open("rb") as fh:
        for record in StreamReader(fh).records:
            if isinstance(record, Schema):
                schemas[record.id] = record.name
            elif isinstance(record, Channel):
                channels[record.id] = record.schema_id
            elif isinstance(record, Message) and schemas[channels[record.channel_id]] == "l3_msgs/msg/EpisodeStats":
                msg = store.deserialize_cdr(record.data, "l3_msgs/msg/EpisodeStats")
                if msg.algorithm == algorithm:
                    seen.update(int(t) for t, e in zip(msg.trial, msg.episode, strict=True) if e == 0)
                    if len(seen) == trials:
                        return fh.tell() + 1
    raise AssertionError(f"no complete first episode of {algorithm} in {mcap_file}")


@pytest.mark.parametrize("cut_at", ["source", "L3", "end"])
def test_a_truncated_demo_bag_analyses_every_learner_recorded_before_the_cut(demo_run, tmp_path, cut_at, capsys):
    """Cut the demo's bag anywhere: `l3 analyze` analyses every learner whose episodes the rest
    holds (the first episodes of the run's own curves.npz), and names a baseline it lacks.
    The in-process baselines are in the bag before the graph's L3 job starts. The cuts: just
    after the source stage's first episode, just after the L3 job's first episode, at 97 %."""
    from l3_bringup import cli

    mcap_file = next((demo_run / "bag").glob("*.mcap"))
    data = mcap_file.read_bytes()
    with np.load(demo_run / "curves.npz") as full:
        trials = full["source"].shape[0]
    offset = {"source": lambda: _cut_after_first_episode(mcap_file, "source", trials),
              "L3": lambda: _cut_after_first_episode(mcap_file, "L3-SARSA(λ)", trials),
              "end": lambda: int(len(data) * 0.97)}[cut_at]()  # fmt: skip
    cut = tmp_path / "cut" / "cut.mcap"
    cut.parent.mkdir()
    cut.write_bytes(data[:offset])
    (cut.parent / "metadata.yaml").write_bytes((demo_run / "bag" / "metadata.yaml").read_bytes())
    assert cli.main(["analyze", str(cut.parent), "--out", str(tmp_path / "a")]) == 0
    err = capsys.readouterr().err
    assert "damaged or truncated at byte offset" in err
    assert re.search(r"(Error|EndOfFile): ;", err) is None  # the damage has a reason
    doc = json.loads((tmp_path / "a" / "metrics.json").read_text())
    recorded = doc["run"]["recorded_episodes"]
    common = min(recorded.values())
    with np.load(demo_run / "curves.npz") as full:
        for label, (trials, episodes) in doc["run"]["episodes"].items():
            whole = full["source" if label == "source" else f"target/{label}"]
            assert trials == whole.shape[0] and 0 < recorded[label] <= whole.shape[1], label
            assert episodes == common, label  # like with like: the episodes every learner has
            run = {"source": 12, "SARSA(λ)": 8, "HA-SARSA(λ)": 8, "L3-SARSA(λ)": 8}
            if label != "L3-SARSA(λ)" and cut_at != "source":
                assert recorded[label] == run[label], label  # the baselines were recorded whole before the L3 job
    if len(set(recorded.values())) > 1:
        assert f"compared over the {common} episodes all of them have" in err and "left out:" in err
    labels = set(doc["run"]["algorithms"])
    if cut_at != "source":
        assert {"SARSA(λ)", "HA-SARSA(λ)"} <= labels and doc["run"]["baseline"] == "SARSA(λ)"
        assert doc["L3-SARSA(λ)"]["jumpstart"] is not None
    else:  # before the target stage: the source stage is what there is
        assert labels == {"source"} and doc["run"]["baseline"] is None
        assert "no episodes of the baseline 'SARSA(λ)'" in err
    for label in labels:  # the metrics are those of the run's first episodes
        with np.load(demo_run / "curves.npz") as full:
            whole = full["source" if label == "source" else f"target/{label}"]
        e = doc[label]["episodes"]
        assert doc[label]["total_reward"] == pytest.approx(whole[:, :e].mean(axis=0).sum())
    assert cli.main(["analyze", str(cut.parent), "--baseline", "nobody", "--out", str(tmp_path / "b")]) == 2
    assert "--baseline 'nobody': the bags hold no episodes of it" in capsys.readouterr().err


def test_replay_republishes_every_topic_in_time_order(demo_run, ros_context):
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

    from l3_bringup.recording.bags import episode_curves
    from l3_bringup.recording.replay import replay
    from l3_msgs.msg import EpisodeStats

    read = episode_curves([demo_run / "bag"])
    stats_topic = next(t for t in read.counts if t.endswith("/agent/episode_stats"))
    node = rclpy.create_node("replay_listener", context=ros_context)
    got = []
    qos = QoSProfile(depth=1000, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE)
    node.create_subscription(EpisodeStats, "/replayed" + stats_topic, got.append, qos)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    spinning = threading.Thread(target=executor.spin, daemon=True)
    spinning.start()
    try:
        count = replay([demo_run / "bag"], rate=1e6, namespace="/replayed", wait_s=2.0, context=ros_context)
        assert count == sum(read.counts.values())
        deadline = time.monotonic() + 10
        while len(got) < read.counts[stats_topic] and time.monotonic() < deadline:
            time.sleep(0.05)
    finally:
        executor.shutdown()
        node.destroy_node()
    assert len(got) == read.counts[stats_topic]
    stamps = [(m.header.stamp.sec, m.header.stamp.nanosec) for m in got]
    assert stamps == sorted(stamps)  # in time order
    assert {m.algorithm for m in got} == {"source", "L3-SARSA(λ)"}


def test_the_bag_draws_the_car_and_its_layout_names_its_topics(demo_run, tmp_path):
    """tools/render_markers.py draws the target's markers from the demo's bag (the README's
    pictures are made so), and the demo's foxglove_layout.json plots and shows topics the bag
    holds."""
    import importlib.util
    from pathlib import Path

    from l3_bringup.recording.bags import episode_curves

    path = Path(__file__).resolve().parents[1] / "tools" / "render_markers.py"
    spec = importlib.util.spec_from_file_location("render_markers", path)
    render = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(render)
    markers, topic, count = render.scene_at(demo_run / "bag", "target", 1.0)
    assert topic.endswith("/target/markers") and count > 0
    kinds = {m.type for m in markers.values()}
    assert {render.SPHERE, render.LINE_LIST, render.CUBE} <= kinds  # the car, the surface, the goal
    assert render.main([str(demo_run / "bag"), "--at", "0.9", "--out", str(tmp_path / "car.png")]) == 0
    assert (tmp_path / "car.png").stat().st_size > 20_000
    # --frame: the view of one trial's markers (the surface and goal, trial -1, are "world")
    assert render._frame(markers, None) is None
    centre, half = render._frame(markers, {"trial0"})
    car = [m for (ns, _), m in markers.items() if ns == "trial0"]
    for m in car:
        assert abs(m.pose.position.x - centre[0]) <= half and abs(m.pose.position.z - centre[2]) <= half
    assert render.main([str(demo_run / "bag"), "--frame", "trial0", "--out", str(tmp_path / "car0.png")]) == 0
    with pytest.raises(SystemExit, match=r"no markers in the namespaces \['nobody'\]"):
        render.main([str(demo_run / "bag"), "--frame", "nobody", "--out", str(tmp_path / "none.png")])
    topics = set(episode_curves([demo_run / "bag"]).counts)

    def paths(value):  # every string of the layout and the keys of its mappings
        if isinstance(value, dict):
            for k, v in value.items():
                yield k
                yield from paths(v)
        elif isinstance(value, list):
            for v in value:
                yield from paths(v)
        elif isinstance(value, str):
            yield value

    layout = json.loads((demo_run / "foxglove_layout.json").read_text())
    named = {m.group(1) for p in paths(layout) if (m := re.match(r"(/[A-Za-z0-9_/]+)", p))}
    assert named and {t for t in named if "joint_states" not in t} <= topics, named - topics  # (a car has no joints)


SERIES_PATH = re.compile(r'^(?P<topic>/[^{.]+)(?:\{(?P<field>\w+)=="(?P<want>[^"]*)"\})?\.(?P<path>.+)$')


def _values(messages: dict, path: str) -> list[float]:
    """The numbers a Foxglove message path (``/topic{field=="x"}.a.b[k]``) reads from ``messages``
    (topic -> decoded messages): the path evaluated here, independently of the layout code."""
    m = SERIES_PATH.match(path)
    assert m, path
    out = []
    for msg in messages.get(m["topic"], []):
        if m["field"] and getattr(msg, m["field"]) != m["want"]:
            continue
        value = msg
        for part in m["path"].split("."):
            name, _, index = part.partition("[")
            value = getattr(value, name)
            if index:
                value = value[int(index.rstrip("]"))]
        out.append(float(value))
    return out


def test_every_plot_series_of_the_demo_layout_reads_x_and_y_from_its_bag(demo_run):
    """Every plot series of the demo's foxglove_layout.json, decoded from the demo's bag along its
    own value and x paths, has points (no series without x, none of a learner that does not
    publish), and each 3D panel shows one simulator."""
    from rosbags.highlevel import AnyReader

    from l3_bringup.recording.recorder import l3_typestore

    panels = layout_panels(json.loads((demo_run / "foxglove_layout.json").read_text()))
    series = [s for p in panels if p["panelType"] == "Plot" for s in p["config"]["paths"]]
    topics = {SERIES_PATH.match(s[k])["topic"] for s in series for k in ("value", "xValuePath")}
    messages: dict[str, list] = {}
    with AnyReader([demo_run / "bag"], default_typestore=l3_typestore()) as reader:
        wanted = [c for c in reader.connections if c.topic in topics]
        for conn, _, raw in reader.messages(connections=wanted):
            messages.setdefault(conn.topic, []).append(reader.deserialize(raw, conn.msgtype))
    assert series
    for s in series:
        ys, xs = _values(messages, s["value"]), _values(messages, s["xValuePath"])
        assert ys and len(xs) == len(ys), (s["label"], s["value"])
        assert xs == sorted(xs) and xs[0] == 0  # the episodes of that learner, from the first
    labels = {s["label"] for s in series}
    assert labels == {"L3-SARSA(λ)", "L3-SARSA(λ) xi", "L3-SARSA(λ) heuristic_fraction"}  # (the graph's learner)
    scenes = [p["config"]["topics"] for p in panels if p["panelType"] == "ThreeDee"]
    assert [len(t) for t in scenes] == [1, 1]  # one simulator a panel: the source's, the target's
    assert [next(iter(t)).rsplit("/", 2)[1:] for t in scenes] == [["source", "markers"], ["target", "markers"]]
