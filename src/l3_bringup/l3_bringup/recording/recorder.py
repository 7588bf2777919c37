"""Record every topic of a graph namespace to MCAP in the rosbag2 layout.

``BagWriter`` (no rclpy) wraps the maintained ``rosbags`` writer: rosbag2 version 9
(``metadata.yaml`` + ``.mcap``), chunked MCAP storage (zstd-compressed chunks), ``cdr``
serialisation, ``ros2msg`` schemas with nested definitions and fully qualified type names
(the L3 interfaces are registered from the installed ``.msg`` files). It refuses to overwrite
an existing bag and stores the run configuration (settings, seeds, versions, git commit) in
the bag's custom metadata.

``start_recorder`` is the ROS side: a node that subscribes (raw CDR) to the topics below the
namespace that its ``TopicSelection`` keeps, as they appear, with the QoS their publishers
offer (best-effort for the simulators' observer topics, transient-local for the latched
``status``, as rosbag2 adapts), and hands each message to the writer with its receive time
(at most ``rate`` messages a second on a topic given one). It leaves out an action's own
topics (``<action>/_action/feedback`` and ``_action/status``: progress, not results; what a job
did is on ``episode_stats``) and keeps the service event topics (``<service>/_service_event``).
Its spin thread runs at niceness ``RECORDER_NICENESS`` (19, the lowest), so that on a busy
machine it yields the CPU to the lockstep it records. ``l3 record`` runs it as a process of its
own, as ``ros2 bag record`` is (``recording.record``).
"""

from __future__ import annotations

import contextlib
import importlib
import os
import re
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore


def l3_typestore():
    """The ROS 2 Jazzy type store plus the l3_msgs messages (from the installed .msg files)."""
    from ament_index_python.packages import get_package_share_directory

    store = get_typestore(Stores.ROS2_JAZZY)
    share = Path(get_package_share_directory("l3_msgs"))
    types = {}
    for path in sorted((share / "msg").glob("*.msg")):
        types.update(get_types_from_msg(path.read_text(), f"l3_msgs/msg/{path.stem}"))
    for path in sorted((share / "srv").glob("*.srv")):  # introspection events: <Srv>_Event
        request, response = re.split(r"^---\s*$", path.read_text(), maxsplit=1, flags=re.M)
        stem = path.stem
        event = f"service_msgs/ServiceEventInfo info\n{stem}_Request[<=1] request\n{stem}_Response[<=1] response\n"
        for suffix, text in (("_Request", request), ("_Response", response), ("_Event", event)):
            # parsed as l3_msgs/msg/ (so bare names resolve there) and kept there as the alias the
            # ros2msg schema text is generated from; filed under l3_msgs/srv/ for decoding
            parsed = get_types_from_msg(text, f"l3_msgs/msg/{stem}{suffix}")
            types.update(parsed)
            types.update(_renamed(parsed, f"l3_msgs/msg/{stem}_", f"l3_msgs/srv/{stem}_"))
    store.register(types)
    return store


def _renamed(value, old: str, new: str):
    """``value`` (a rosbags type dict) with every type name starting ``old`` starting ``new``."""
    if isinstance(value, str):
        return new + value[len(old) :] if value.startswith(old) else value
    if isinstance(value, dict):
        return {_renamed(k, old, new): _renamed(v, old, new) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return type(value)(_renamed(v, old, new) for v in value)
    return value


class BagWriter:
    """A rosbag2 MCAP bag being written; thread-safe.

    Crash safety: rosbags' MCAP writer closes a chunk at 1 MiB; this one also closes it once
    ``chunk_period_s`` has passed since the last (at a write, or at ``flush_due`` from a timer)
    and flushes the file, so after a ``kill -9`` everything but the last ``chunk_period_s`` is
    on disk in complete chunks (``l3 bag repair`` rebuilds the summary and metadata.yaml).
    (It reaches rosbags 0.11's ``McapWriter.close_chunk``: the version is pinned.)
    """

    def __init__(
        self,
        path: str | Path,
        metadata: dict[str, str] | None = None,
        typestore=None,
        *,
        compress: bool = True,
        chunk_period_s: float = 1.0,
    ):
        self.path = Path(path)
        if self.path.exists():
            raise FileExistsError(f"bag {self.path} already exists; refusing to overwrite it (remove it or write "
                                  "elsewhere)")  # fmt: skip
        self.typestore = typestore or l3_typestore()
        self._writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
        if compress:  # zstd per MCAP chunk: the rosbag2 "storage" compression mode
            self._writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        for key, value in (metadata or {}).items():
            self._writer.set_custom_data(key, value)
        self._writer.open()
        self._connections: dict[str, object] = {}
        self.counts: dict[str, int] = {}
        self._lock = threading.Lock()
        self.chunk_period_s = chunk_period_s
        self._chunk_started = time.monotonic()

    def write(self, topic: str, msgtype: str, timestamp_ns: int, data: bytes) -> None:
        with self._lock:
            conn = self._connections.get(topic)
            if conn is None:
                conn = self._writer.add_connection(topic, msgtype, **self._definition(msgtype))
                self._connections[topic] = conn
                self.counts[topic] = 0
            self._writer.write(conn, timestamp_ns, data)
            self.counts[topic] += 1
            self._close_chunk_if_due()

    def flush_due(self) -> None:
        """Close and flush the open chunk if ``chunk_period_s`` has passed (the recorder's timer)."""
        with self._lock:
            self._close_chunk_if_due()

    def _close_chunk_if_due(self) -> None:
        now = time.monotonic()
        if now - self._chunk_started < self.chunk_period_s:
            return
        self._chunk_started = now
        storage = self._writer.storage
        if storage is not None and storage.chunk.bio.tell():
            storage.close_chunk()
            storage.bio.flush()

    def _definition(self, msgtype: str) -> dict:
        """How rosbags learns a type: the type store, or for a service event type (which rosbags
        cannot name) the ros2msg text and RIHS01 hash of its ``pkg/msg/`` alias."""
        if "/srv/" not in msgtype:
            return {"typestore": self.typestore}
        alias = msgtype.replace("/srv/", "/msg/", 1)
        msgdef, _ = self.typestore.generate_msgdef(alias, ros_version=2)
        return {"msgdef": msgdef, "rihs01": self.typestore.hash_rihs01(alias)}

    def close(self) -> None:
        with self._lock:
            self._writer.close()


def wait_until_quiet(bag: BagWriter, quiet_s: float = 0.5, timeout_s: float = 30.0) -> None:
    """Return once no message arrived for ``quiet_s`` (the tail of the run is in the bag)."""

    deadline = time.monotonic() + timeout_s
    last = dict(bag.counts)
    while time.monotonic() < deadline:
        time.sleep(quiet_s)
        now = dict(bag.counts)
        if now == last:
            return
        last = now


RECORDER_NICENESS = 19  # the recorder's spin thread; the nodes it records run at 0
RECORDER_GROUP_NICENESS = 10  # ``l3 record``'s autogroup, against the nodes' sessions at 0 (lifecycle.lower_priority)


@dataclass(frozen=True)
class TopicSelection:
    """Which topics below the namespace a recorder keeps, and how often (``ros2 bag record``'s
    ``--regex``/``--exclude``, with the per-topic rate rosbag2 leaves to a throttle node).

    Every pattern is a regular expression searched in the topic's name below the namespace
    (``target/markers``). ``include``: a topic is kept if it matches one (empty: every topic);
    ``exclude``: then dropped if it matches one; ``rates``: ``(pattern, hz)``, the first that
    matches keeps at most ``hz`` messages a second of that topic (the first one after each
    ``1 / hz`` s of receive time; 0: every message)."""

    include: tuple[str, ...] = ()
    exclude: tuple[str, ...] = ()
    rates: tuple[tuple[str, float], ...] = ()

    def __post_init__(self) -> None:
        for pattern in (*self.include, *self.exclude, *(p for p, _ in self.rates)):
            try:
                re.compile(pattern)
            except re.error as exc:
                raise ValueError(f"topic pattern {pattern!r}: {exc}") from None
        for pattern, hz in self.rates:
            if not (np.isfinite(hz) and hz >= 0):
                raise ValueError(f"rate of {pattern!r} must be >= 0 messages a second, got {hz!r}")

    def keeps(self, topic: str) -> bool:
        return (not self.include or any(re.search(p, topic) for p in self.include)) and not any(
            re.search(p, topic) for p in self.exclude
        )

    def period_ns(self, topic: str) -> int:
        """The least receive time between two kept messages of ``topic`` (0: keep every one)."""
        hz = next((hz for pattern, hz in self.rates if re.search(pattern, topic)), 0.0)
        return int(1e9 / hz) if hz > 0 else 0


# what ``l3 demo`` and ``l3 record`` keep unless told otherwise: every topic (``l3 analyze`` reads
# the episode statistics and the case usage, ``l3 replay`` and the views the states, actions and
# poses), the 3D markers at a view rate (they are the largest messages, drawn at 20 per second)
DEFAULT_SELECTION = TopicSelection(rates=((r"(^|/)markers$", 5.0),))


def start_recorder(
    namespace: str,
    bag: BagWriter,
    *,
    services_bag: BagWriter | None = None,
    context=None,
    period_s: float = 0.2,
    selection: TopicSelection = DEFAULT_SELECTION,
):
    """A recorder node for the topics of ``/<namespace>`` that ``selection`` keeps, spinning in
    a thread; returns (node, stop).

    Service introspection events (``<pkg>/srv/<Srv>_Event``) go to ``services_bag`` (skipped
    without one): rosbags (0.11) cannot read a bag with ``srv`` types in it (its AnyReader
    parses every connection as ``pkg/msg/``), so they get a bag of their own and ``bag`` stays
    readable by every tool; ``ros2 bag``, the mcap tools and ``l3 analyze`` read both.
    """
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node

    from l3_common.lifecycle import spin_until_shutdown

    prefix = "/" + namespace.strip("/") + "/"
    # (no parameter services, no rosout: a small wait set, so the recorder costs little CPU beside a run)
    node = Node("l3_recorder", context=context, use_global_arguments=False, start_parameter_services=False,
                enable_rosout=False)  # fmt: skip
    subscribed: dict[str, object] = {}

    def discover() -> None:
        for topic, types in node.get_topic_names_and_types():
            if topic.startswith(prefix) and topic not in subscribed and types and "/_action/" not in topic:
                if not selection.keeps(topic[len(prefix) :]):
                    continue
                msgtype = types[0]
                target = services_bag if "/srv/" in msgtype else bag
                if target is None:
                    continue
                period, kept = selection.period_ns(topic[len(prefix) :]), [-(2**62)]

                def on_message(data, topic=topic, msgtype=msgtype, target=target, period=period, kept=kept):
                    now = node.get_clock().now().nanoseconds
                    if now - kept[0] < period:
                        return
                    kept[0] = now
                    target.write(topic, msgtype, now, data)

                qos = offered_qos(node.get_publishers_info_by_topic(topic))
                subscribed[topic] = node.create_subscription(message_class(msgtype), topic, on_message, qos, raw=True)

    ticks = [0]

    def tick() -> None:  # flush every period; look for new topics every 5 periods (a graph query)
        if ticks[0] % 5 == 0:
            discover()
        ticks[0] += 1
        for target in (bag, services_bag):
            if target is not None:
                target.flush_due()

    node.create_timer(period_s, tick)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)

    def spin() -> None:
        # an observer yields the CPU to the lockstep it records (Linux: per-thread niceness)
        with contextlib.suppress(AttributeError, OSError):
            os.setpriority(os.PRIO_PROCESS, threading.get_native_id(), RECORDER_NICENESS)
        # (a SIGINT/SIGTERM shuts the context down under the spin: the recorder stops, quietly)
        spin_until_shutdown(node, executor)

    thread = threading.Thread(target=spin, daemon=True)
    thread.start()

    def stop() -> None:
        executor.shutdown(timeout_sec=5.0)
        thread.join(timeout=5.0)
        node.destroy_node()
        bag.close()
        if services_bag is not None:
            services_bag.close()

    node.subscriptions_by_topic = subscribed
    return node, stop


def offered_qos(publishers):
    """A subscription QoS that matches every publisher in ``publishers`` (TopicEndpointInfo):
    best-effort if any offers only that, transient-local if all offer it; keep-last 1000."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    best_effort = any(p.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT for p in publishers)
    latched = bool(publishers) and all(p.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in publishers)
    return QoSProfile(
        depth=1000,
        history=HistoryPolicy.KEEP_LAST,
        reliability=ReliabilityPolicy.BEST_EFFORT if best_effort else ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )


def message_class(msgtype: str):
    """``pkg/msg/Name`` (or ``pkg/srv/Name_Event``) -> the generated Python class."""
    package, kind, name = msgtype.split("/")
    module = importlib.import_module(f"{package}.{kind}")
    if kind == "srv" and "_" in name and not hasattr(module, name):
        base, _, part = name.rpartition("_")
        return getattr(getattr(module, base), part)
    return getattr(module, name)
