"""``l3 record``: the recorder as a process of its own, as ``ros2 bag record`` is.

    l3 record NAMESPACE --out BAG [--include RE]... [--exclude RE]... [--rate RE=HZ]...
              [--services-out BAG] [--metadata FILE]

records the topics below ``/NAMESPACE`` that the selection keeps (``recorder.TopicSelection``;
by default ``recorder.DEFAULT_SELECTION``: every topic, the markers at 5 per second; a
``--rate`` goes before the default rates, ``--rate 'markers$=0'`` keeps every marker) into a
rosbag2 MCAP bag, until SIGINT or SIGTERM (or the death of a parent that named itself in
``L3_PARENT_PID``, as ``l3 demo`` does); then it goes on until no message has arrived for
``--quiet-s`` (the tail of a run is in the bag), closes the bag and prints what it recorded.
The whole process runs at niceness ``RECORDER_NICENESS``: it yields the CPU to the graph it
records, and it shares no interpreter (no GIL) with the process that drives the graph.
``--metadata`` names a YAML mapping of strings stored as the bag's custom metadata (``l3
demo`` writes the run's settings, seeds, versions and commit there).
"""

from __future__ import annotations

import contextlib
import os
import time
from pathlib import Path

import yaml

from l3_bringup.recording.recorder import (
    DEFAULT_SELECTION,
    RECORDER_NICENESS,
    BagWriter,
    TopicSelection,
    start_recorder,
    wait_until_quiet,
)

READY = "recording"  # the line ``record`` prints once its recorder node runs


def selection_of(include: list[str], exclude: list[str], rates: list[str]) -> TopicSelection:
    """The ``TopicSelection`` of the command line's ``--include``, ``--exclude`` and ``--rate
    PATTERN=HZ`` (those before the default rates)."""
    parsed = []
    for item in rates:
        pattern, sep, hz = item.rpartition("=")
        try:
            parsed.append((pattern, float(hz)))
        except ValueError:
            sep = ""
        if not sep or not pattern:
            raise ValueError(f"--rate takes PATTERN=HZ (a topic pattern and messages a second), got {item!r}")
    return TopicSelection(tuple(include), tuple(exclude), (*parsed, *DEFAULT_SELECTION.rates))


def record(namespace: str, out: Path, selection: TopicSelection, *, services_out: Path | None = None,
           metadata: Path | None = None, quiet_s: float = 0.5, wait_for: list[str] | None = None,
           wait_s: float = 120.0) -> int:  # fmt: skip
    """Record until SIGINT/SIGTERM (a ``KeyboardInterrupt`` here), then drain and close (module
    docstring); the exit code 0. ``wait_for``: topics below the namespace whose publishers the
    recorder must have matched before it says it is recording (``READY``); ``PeerUnavailable``
    after ``wait_s`` names those still unmatched."""
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from l3_common.lifecycle import die_with_parent

    die_with_parent()  # (a parent that names itself in L3_PARENT_PID: its death is a SIGTERM, a clean stop)
    meta = yaml.safe_load(Path(metadata).read_text()) if metadata else {}
    if not isinstance(meta, dict):
        raise ValueError(f"--metadata {metadata}: a YAML mapping of strings, got {type(meta).__name__}")
    with contextlib.suppress(OSError):
        os.nice(RECORDER_NICENESS - os.nice(0))
    # (no rclpy signal handler: a stop must not shut the context down before the tail is in)
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    meta = {str(k): str(v) for k, v in meta.items()}
    bag = BagWriter(out, meta)
    services = BagWriter(services_out, meta) if services_out else None
    node, stop = start_recorder(namespace, bag, services_bag=services, selection=selection)
    try:
        _matched(node, [f"/{namespace.strip('/')}/{t.strip('/')}" for t in wait_for or []], wait_s)
        print(f"{READY} /{namespace.strip('/')} to {out}", flush=True)
        while True:
            time.sleep(0.2)
    except KeyboardInterrupt:
        pass
    except BaseException:
        stop()
        rclpy.try_shutdown()
        raise
    try:
        wait_until_quiet(bag, quiet_s)
    finally:
        stop()
        rclpy.try_shutdown()
    for b in (bag, services):
        if b is not None:
            print(f"recorded {sum(b.counts.values())} messages on {len(b.counts)} topics to {b.path}", flush=True)
    return 0


def _matched(node, topics: list[str], timeout_s: float) -> None:
    """Block until the recorder ``node`` is subscribed to each of ``topics`` and matched to a
    publisher of each (a stop meanwhile raises ``KeyboardInterrupt`` as ever)."""
    from l3_common.service import PeerUnavailable

    deadline = time.monotonic() + timeout_s
    while True:
        subs = node.subscriptions_by_topic
        missing = sorted(t for t in topics if t not in subs or subs[t].get_publisher_count() == 0)
        if not missing:
            return
        if time.monotonic() >= deadline:
            raise PeerUnavailable(f"the recorder did not match {missing} within {timeout_s:.0f} s (the machine "
                                  "is busy, or those nodes publish nothing)")  # fmt: skip
        time.sleep(0.05)
