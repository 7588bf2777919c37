"""Reading runs back from their MCAP bags: learning curves, damage reports, re-publishing.

``iter_messages`` streams a bag's records in file order with the ``mcap`` reader (no index
needed, so a bag cut short by a crash still reads) and decodes them with the ``rosbags`` type
store built from the schemas the bag itself carries. A damaged or truncated file raises
``BagDamaged`` naming the file and the byte offset *after* every message before the damage
was yielded, so the analysis of that part still works.

``repair`` copies what a crashed recording still holds into a new, complete bag.
``episode_curves`` rebuilds, per learner label, the (trials x episodes) curves the agent
published on ``episode_stats`` and the case statistics it published on ``case_usage``;
``l3_bringup.reports.metrics`` turns them into the paper's metrics. ``write_curves`` and
``write_case_usage`` put results computed in-process into a bag as the same messages, so one
bag holds every learner of a run.
"""

from __future__ import annotations

import struct
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from mcap.exceptions import McapError
from mcap.reader import make_reader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from l3_agent.core.runner import LearningCurves
from l3_agent.core.schedule import CaseStatistics
from l3_common.case_usage import USAGE_FIELDS

EPISODE_STATS = "l3_msgs/msg/EpisodeStats"
CASE_USAGE = "l3_msgs/msg/CaseUsage"


class BagDamaged(Exception):
    def __init__(self, path: Path, offset: int, reason: str):
        super().__init__(f"{path}: damaged or truncated at byte offset {offset}: {reason}")
        self.path, self.offset, self.reason = path, offset, reason


def bag_files(path: str | Path) -> list[Path]:
    """The .mcap files of a bag folder (rosbag2 layout) or a single .mcap file."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"no bag at {path}")
    files = sorted(path.glob("*.mcap")) if path.is_dir() else [path]
    if not files:
        raise FileNotFoundError(f"{path} holds no .mcap file")
    return files


class _Counting:
    """A forward-only file view that knows how far the reader got (for damage reports)."""

    def __init__(self, fh):
        self._fh, self.offset = fh, 0

    def read(self, size: int = -1) -> bytes:
        data = self._fh.read(size)
        self.offset += len(data)
        return data

    def seekable(self) -> bool:
        return False


def _register(store, schema) -> None:
    """Add a ros2msg schema (main definition, then ``===`` separated dependencies)."""
    if schema.name in store.fielddefs:
        return
    text = schema.data.decode()
    parts = text.split("\n" + "=" * 80 + "\n")
    package, kind, base = schema.name.split("/")
    # rosbags files every parsed type under pkg/msg/; a service event keeps its pkg/srv/ name
    types = get_types_from_msg(parts[0], f"{package}/msg/{base}")
    if kind != "msg":
        types = {schema.name if k == f"{package}/msg/{base}" else k: v for k, v in types.items()}
    for part in parts[1:]:
        header, _, body = part.partition("\n")
        name = header.removeprefix("MSG: ").strip()
        if "/msg/" not in name:
            name = name.replace("/", "/msg/", 1)
        types.update(get_types_from_msg(body, name))
    store.register({k: v for k, v in types.items() if k not in store.fielddefs})


def _records(file: Path, topics: set[str] | None = None):
    """(schema, channel, message) of one .mcap file in file order; BagDamaged at the damage."""
    with file.open("rb") as fh:
        counting = _Counting(fh)
        try:
            reader = make_reader(counting)
            yield from reader.iter_messages(topics=None if topics is None else sorted(topics), log_time_order=False)
        except (McapError, EOFError, ValueError, KeyError, OSError, struct.error) as exc:  # (struct: a torn record)
            reason = str(exc) or "the file ends inside a record (cut short)"  # (EOFError carries no text)
            raise BagDamaged(file, counting.offset, f"{type(exc).__name__}: {reason}") from exc


def iter_messages(path: str | Path, topics: set[str] | None = None) -> Iterator[tuple[str, str, int, object]]:
    """(topic, type, log time ns, decoded message) of every message, in file order."""
    store = get_typestore(Stores.ROS2_JAZZY)
    for file in bag_files(path):
        for schema, channel, message in _records(file, topics):
            _register(store, schema)
            yield channel.topic, schema.name, message.log_time, store.deserialize_cdr(message.data, schema.name)


@dataclass
class Repair:
    counts: dict[str, int]  # messages kept per topic
    damage: list[str]  # one line per damaged file: where the readable part ends


def repair(path: str | Path, out: str | Path) -> Repair:
    """Copy every readable message of the bag at ``path`` (cut short by a crash: no
    ``metadata.yaml``, no MCAP summary, a torn last chunk) into a new, complete bag at ``out``
    (``metadata.yaml``, indexed MCAP) that rosbags, ``ros2 bag`` and the mcap tools open.
    The messages are copied as they are (CDR bytes); what lay after the damage is lost."""
    from l3_bringup.recording.recorder import BagWriter, l3_typestore

    store = l3_typestore()
    bag = BagWriter(out, {"repaired_from": str(Path(path).resolve())}, store)
    damage = []
    try:
        for file in bag_files(path):
            try:
                for schema, channel, message in _records(file):
                    _register(store, schema)  # (types this build does not know come from the bag)
                    bag.write(channel.topic, schema.name, message.log_time, message.data)
            except BagDamaged as exc:
                damage.append(str(exc))
    finally:
        bag.close()
    return Repair(dict(bag.counts), damage)


@dataclass
class BagRead:
    curves: dict[str, LearningCurves]
    experiment: str
    counts: dict[str, int] = field(default_factory=dict)
    damage: list[str] = field(default_factory=list)


def episode_curves(paths: list[str | Path]) -> BagRead:
    """Per-learner curves from the ``episode_stats`` messages of one or more bags.

    A learner's curves keep the episodes every one of its trials completed. Damage is
    reported in ``damage`` (one line per damaged file) and the messages before it are used.
    """
    rows: dict[str, list[tuple[np.ndarray, ...]]] = {}
    usage: dict[str, CaseStatistics] = {}
    counts: dict[str, int] = {}
    experiment, damage = "", []
    for path in paths:
        try:
            for topic, msgtype, _, msg in iter_messages(path):
                counts[topic] = counts.get(topic, 0) + 1
                if msgtype == CASE_USAGE:  # (the last one of a label wins)
                    usage[msg.label] = CaseStatistics(*(np.asarray(getattr(msg, k)) for k in USAGE_FIELDS))
                if msgtype != EPISODE_STATS:
                    continue
                experiment = experiment or msg.experiment
                rows.setdefault(msg.algorithm, []).append(
                    (msg.trial, msg.episode, msg.total_reward, msg.steps, msg.xi, msg.heuristic_fraction)
                )
        except BagDamaged as exc:
            damage.append(str(exc))
    curves = {}
    for label, parts in rows.items():
        trial, episode, ret, steps, xi, frac = (np.concatenate([p[k] for p in parts]) for k in range(6))
        n = int(trial.max()) + 1
        done = np.zeros((n, int(episode.max()) + 1), dtype=bool)
        done[trial, episode] = True
        e = int(np.argmin(done.all(axis=0))) if not done.all() else done.shape[1]
        keep = episode < e
        out = LearningCurves(np.zeros((n, e)), np.zeros((n, e), dtype=np.int64), np.zeros((n, e)), np.zeros((n, e)))
        for arr, values in ((out.returns, ret), (out.steps, steps), (out.xi, xi), (out.heuristic_fraction, frac)):
            arr[trial[keep], episode[keep]] = values[keep]
        out.cases = usage.get(label)
        curves[label] = out
    return BagRead(curves, experiment, counts, damage)


def write_curves(bag, topic: str, experiment: str, label: str, curves: LearningCurves, stamp_ns: int) -> int:
    """Write ``curves`` into ``bag`` (a ``recorder.BagWriter``) as ``EpisodeStats``, one per episode index."""
    records = episode_stats_records(bag.typestore, experiment, label, curves, stamp_ns)
    for t, data in records:
        bag.write(topic, EPISODE_STATS, t, data)
    return len(records)


def episode_stats_records(store, experiment: str, label: str, curves: LearningCurves,
                          stamp_ns: int) -> list[tuple[int, bytes]]:  # fmt: skip
    """``curves`` as ``EpisodeStats`` messages, one per episode index: (stamp, CDR bytes) each,
    for a bag or for a publisher of serialised messages (``l3 demo``'s in-process learners)."""
    msg_cls = store.types[EPISODE_STATS]
    header_cls, time_cls = store.types["std_msgs/msg/Header"], store.types["builtin_interfaces/msg/Time"]
    n, e = curves.returns.shape
    trials = np.arange(n, dtype=np.uint32)
    out = []
    for k in range(e):
        t = stamp_ns + k
        msg = msg_cls(
            header=header_cls(stamp=time_cls(sec=t // 10**9, nanosec=t % 10**9), frame_id=""),
            experiment=experiment,
            algorithm=label,
            trial=trials,
            episode=np.full(n, k, dtype=np.uint32),
            total_reward=curves.returns[:, k].astype(np.float64),
            steps=curves.steps[:, k].astype(np.uint32),
            xi=curves.xi[:, k].astype(np.float64),
            heuristic_fraction=curves.heuristic_fraction[:, k].astype(np.float64),
        )
        out.append((t, bytes(store.serialize_cdr(msg, EPISODE_STATS))))
    return out


def write_case_usage(bag, topic: str, experiment: str, label: str, case_base: str, stats: CaseStatistics,
                     stamp_ns: int) -> None:  # fmt: skip
    """Write a learner's case statistics into ``bag`` as the agent publishes them (``CaseUsage``)."""
    store = bag.typestore
    dtypes = (np.uint64, np.uint64, np.float64, np.float64, np.float64)
    fields = {k: np.asarray(getattr(stats, k)).astype(t) for k, t in zip(USAGE_FIELDS, dtypes, strict=True)}
    msg = store.types[CASE_USAGE](experiment=experiment, label=label, case_base=case_base, **fields)
    bag.write(topic, CASE_USAGE, stamp_ns, bytes(store.serialize_cdr(msg, CASE_USAGE)))
