"""``l3 record``: the recorder as a process of its own, as ``ros2 bag record`` is.

    l3 record NAMESPACE --out BAG [--include RE]... [--exclude RE]... [--rate RE=HZ]...
              [--services-out BAG] [--metadata FILE]

records the topics below ``/NAMESPACE`` that the selection keeps (``recorder.TopicSelection``;
by default ``recorder.DEFAULT_SELECTION``: every topic, the markers at 5 per second; a
``--rate`` goes before the default rates, ``--rate 'markers$=0'`` keeps every marker) into a
rosbag2 MCAP bag, until SIGINT or SIGTERM (or the death of a parent that named itself in
``L3_PARENT_PID``, as ``l3 demo`` does); then it goes on until no message has arrived for
``--quiet-s`` (the tail of a run is in the bag), closes the bag and prints what it recorded.
The whole process runs at niceness ``RECORDER_NICENESS``, and its session's autogroup, where
the kernel schedules by autogroup, at ``RECORDER_GROUP_NICENESS``
(``l3_common.lifecycle.lower_priority``): it yields the CPU to the graph it records without
starving on a busy machine, and it shares no interpreter (no GIL) with the process that drives
the graph.
``--metadata`` names a YAML mapping of strings stored as the bag's custom metadata (``l3
demo`` writes the run's settings, seeds, versions and commit there).
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import yaml

from l3_bringup.recording.recorder import (
    DEFAULT_SELECTION,
    RECORDER_GROUP_NICENESS,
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

    from l3_common.lifecycle import die_with_parent, lower_priority

    die_with_parent()  # (a parent that names itself in L3_PARENT_PID: its death is a SIGTERM, a clean stop)
    meta = yaml.safe_load(Path(metadata).read_text()) if metadata else {}
    if not isinstance(meta, dict):
        raise ValueError(f"--metadata {metadata}: a YAML mapping of strings, got {type(meta).__name__}")
    lower_priority(RECORDER_NICENESS, RECORDER_GROUP_NICENESS)
    # (no rclpy signal handler: a stop must not shut the context down before the tail is in)
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    meta = {str(k): str(v) for k, v in meta.items()}
    bag = BagWriter(out, meta)
    services = BagWriter(services_out, meta) if services_out else None
    node, stop = start_recorder(namespace, bag, services_bag=services, selection=selection)
    try:
        try:
            _matched(node, [f"/{namespace.strip('/')}/{t.strip('/')}" for t in wait_for or []], wait_s)
            print(f"{READY} /{namespace.strip('/')} to {out}", flush=True)
            while True:
                time.sleep(0.2)
        except KeyboardInterrupt:  # the stop: record the tail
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


class RecorderProcess:
    """``l3 record`` started as a child process (``l3 demo``, ``make bench``): ``args`` are its
    options after the namespace, its output goes to ``log_path``; it names this process in
    ``L3_PARENT_PID`` (it stops, closing its bags, if this process dies). ``start`` returns
    once it says ``READY``; ``stop`` sends SIGINT (it records the tail until quiet and closes
    the bags) and returns its ``recorded ...`` lines."""

    def __init__(self, namespace: str, args: list[str], log_path: Path):
        import subprocess
        import sys

        from l3_common.lifecycle import PARENT_PID_ENV

        self.log_path = Path(log_path)
        self._log = open(self.log_path, "w")  # noqa: SIM115 - closed by stop
        env = {**os.environ, PARENT_PID_ENV: str(os.getpid())}
        self.proc = subprocess.Popen([sys.executable, "-m", "l3_bringup.cli", "record", namespace, *args],
                                     stdout=self._log, stderr=subprocess.STDOUT, start_new_session=True,
                                     env=env)  # fmt: skip

    def start(self, timeout_s: float) -> RecorderProcess:
        """Wait for ``READY``; ``PeerUnavailable`` with its last line when it ends or times out first."""
        from l3_common.service import PeerUnavailable

        deadline = time.monotonic() + timeout_s
        while READY not in self.log_path.read_text():
            if self.proc.poll() is not None or time.monotonic() > deadline:
                self.stop()
                last = (self.log_path.read_text().strip().splitlines() or ["(no output)"])[-1]
                raise PeerUnavailable(f"the recorder did not start: {last} (log: {self.log_path})")
            time.sleep(0.05)
        return self

    def stop(self, timeout_s: float = 60.0) -> list[str]:
        import signal
        import subprocess

        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout=timeout_s)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self._log.close()
        return [line for line in self.log_path.read_text().splitlines() if line.startswith("recorded ")]
