"""``l3 analyze`` and ``l3 replay``: a run's metrics, tables and plots from its bags alone.

``analyze`` reads the ``episode_stats`` of one or more bags (``bags.episode_curves``), takes
the experiment settings stored in the first bag's metadata (``l3.settings_yaml``, written by
the recorder) for the baseline and metric windows, and writes ``metrics.json``, ``report.md``
and the Fig. 2 / Fig. 4 style plots. Metrics are those of ``pipeline.write_run`` computed by
the same function, so a bag's analysis equals the run's own ``metrics.json``.

``replay`` re-publishes every recorded topic in log-time order (raw CDR, original types),
optionally faster or slower than recorded, for live viewing in rviz/Foxglove/``ros2 topic echo``.
"""

from __future__ import annotations

import heapq
import json
import sys
import time
from pathlib import Path

import yaml

from l3_bringup import plots
from l3_bringup.bags import bag_files, episode_curves
from l3_bringup.experiment import Experiment, load_experiment
from l3_bringup.metrics import PAPER_TABLE2, format_table2


def bag_settings(path: str | Path) -> dict | None:
    """The experiment settings a bag's ``metadata.yaml`` carries (None if it has none)."""
    path = Path(path)
    meta = (path if path.is_dir() else path.parent) / "metadata.yaml"
    if not meta.is_file():
        return None
    info = yaml.safe_load(meta.read_text()).get("rosbag2_bagfile_information", {})
    text = (info.get("custom_data") or {}).get("l3.settings_yaml")
    return yaml.safe_load(text) if text else None


def analyze(paths: list[Path], out_dir: Path, *, baseline: str | None = None, config: str | None = None) -> dict:
    from l3_bringup.pipeline import experiment_metrics, performance

    read = episode_curves(paths)
    for line in read.damage:
        print(f"l3 analyze: warning: {line}; using the messages before it", file=sys.stderr)
    settings = load_experiment(config) if config else bag_settings(paths[0]) or load_experiment("mountain_car")
    if baseline:
        settings["baseline"] = baseline
    exp = Experiment(settings)
    targets = {k: v.returns for k, v in read.curves.items() if k in exp.labels}
    if exp.baseline not in targets:
        raise ValueError(f"the bags hold no episodes of the baseline {exp.baseline!r}; learners: {sorted(read.curves)}")
    ordered = performance(exp, {k: targets[k] for k in exp.labels if k in targets},
                          {k: read.curves[k].steps for k in exp.labels if k in targets})  # fmt: skip
    metrics = experiment_metrics(exp, ordered)
    doc = {
        **metrics,
        "run": {
            "experiment": read.experiment or exp.name,
            "bags": [str(p) for p in paths],
            "algorithms": list(metrics),
            "episodes": {k: list(v.shape) for k, v in ordered.items()},
            "messages": read.counts,
            "damage": read.damage,
        },
    }
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "metrics.json").write_text(json.dumps(doc, indent=1, ensure_ascii=False))
    table = format_table2(metrics, PAPER_TABLE2)
    damage = "".join(f"\n> damaged: {d}\n" for d in read.damage)
    (out_dir / "report.md").write_text(f"# Analysis of {', '.join(map(str, paths))}\n{damage}\n```\n{table}\n```\n")
    window = int(settings.get("metrics", {}).get("smoothing_window", 25))
    plots.learning_curves(ordered, out_dir / "plots" / "learning_curves.png", window=window,
                          title=f"{exp.name}: target learning (from the bag)")  # fmt: skip
    if len(ordered) > 1:
        reference = next((k for k in ordered if k.startswith("L3")), exp.baseline)
        plots.t_curves(ordered, reference, out_dir / "plots" / "t_test.png")
    doc["run"]["table"] = table
    return doc


def replay(paths: list[Path], *, rate: float = 1.0, namespace: str = "", wait_s: float = 1.0, context=None) -> int:
    """Publish every message of the bags in log-time order; returns the number published.

    Publishers for every recorded topic are created first and given ``wait_s`` to be
    discovered, so subscribers that are already running see the first messages too.
    """
    import rclpy
    from mcap.reader import make_reader
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

    from l3_bringup.recorder import message_class

    if rate <= 0:
        raise ValueError("rate must be > 0")
    qos = QoSProfile(depth=1000, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE)
    own = context is None
    if own:
        rclpy.init()
    node = rclpy.create_node("l3_replay", context=context, start_parameter_services=False)
    files = [f for p in paths for f in bag_files(p)]
    publishers: dict[str, object] = {}

    def rename(topic: str) -> str:
        return namespace.rstrip("/") + topic if namespace else topic

    try:
        for file in files:  # every topic first (a file without summary gets its publishers on the way)
            with file.open("rb") as fh:
                summary = make_reader(fh).get_summary()
            if summary is not None:
                for channel in summary.channels.values():
                    schema = summary.schemas[channel.schema_id]
                    topic = rename(channel.topic)
                    if topic not in publishers:
                        publishers[topic] = node.create_publisher(message_class(schema.name), topic, qos)
        time.sleep(wait_s)
        handles = [f.open("rb") for f in files]
        try:
            streams = [make_reader(h).iter_messages(log_time_order=True) for h in handles]
            merged = heapq.merge(*streams, key=lambda item: item[2].log_time)
            start_wall, start_log, count = time.monotonic(), None, 0
            for schema, channel, message in merged:
                start_log = message.log_time if start_log is None else start_log
                topic = rename(channel.topic)
                pub = publishers.get(topic)
                if pub is None:
                    pub = publishers[topic] = node.create_publisher(message_class(schema.name), topic, qos)
                wait = (message.log_time - start_log) / 1e9 / rate - (time.monotonic() - start_wall)
                if wait > 0:
                    time.sleep(wait)
                pub.publish(message.data)  # serialized CDR, as recorded
                count += 1
            return count
        finally:
            for h in handles:
                h.close()
    finally:
        node.destroy_node()
        if own:
            rclpy.try_shutdown()
