"""``l3 demo`` and ``l3 run --backend graph``: an experiment through the ROS 2 node graph, recorded.

Starts the five node processes under a fresh namespace (or attaches to a running graph,
``--attach NS``), prints what it discovered and one answer from each node, records the topics
below the namespace to ``<run>/bag/`` (and the service events to ``<run>/bag_services/`` when
introspection is on) with ``l3 record`` as a process of its own (``recording.record``, its
default selection: every topic, the markers at 5 per second), runs the stages
(``experiments.stages.run_graph``), writes the run folder (with ``foxglove_layout.json``, a
Foxglove layout for the bag: ``reports.layout``) and prints the metrics, the mapping and, as
its last line, the run folder. Learners that run in-process beside the graph publish their
episodes on ``inprocess/episode_stats`` as they finish (latched), so the same bag holds them.
"""

from __future__ import annotations

import contextlib
import os

import yaml
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from l3_bringup.experiments.settings import Experiment
from l3_bringup.reports.metrics import PAPER_TABLE2, format_table2
from l3_msgs.msg import EpisodeStats

RECORDED_TOPICS = (  # what the recorder must have matched before the stages start
    "source/state",
    "source/action",
    "target/state",
    "target/action",
    "agent/episode_stats",
    "agent/status",
    "inprocess/episode_stats",
)
SERVICE_EVENT_TOPICS = (  # Jazzy service introspection, one per service the stages call
    "source/step/_service_event",
    "target/step/_service_event",
    "casebase/query/_service_event",
    "casebase/build/_service_event",
)


def demo(exp: Experiment, *, runs_dir, attach: str | None = None, workers: int | None = None) -> int:
    import rclpy

    from l3_bringup.experiments.graph import GraphClient, launch_graph, node_parameters
    from l3_bringup.experiments.stages import run_graph
    from l3_bringup.provenance import run_metadata
    from l3_bringup.recording.bags import episode_stats_records
    from l3_bringup.recording.recorder import l3_typestore
    from l3_bringup.reports.layout import graph_layout
    from l3_bringup.reports.run_folder import algorithm_metrics, new_run_dir, write_run

    run_dir = new_run_dir(f"{exp.name}-demo", runs_dir)
    namespace = attach.strip("/") if attach else f"l3demo{os.getpid()}"
    print(
        f"ROS_DOMAIN_ID={os.environ.get('ROS_DOMAIN_ID', '0')} "
        f"ROS_AUTOMATIC_DISCOVERY_RANGE={os.environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE', '')}",
        flush=True,
    )
    rclpy.init()
    try:
        parameters = node_parameters(exp.settings)
        introspection = parameters["agent"]["service_introspection"]
        # --attach: the nodes run already (`ros2 launch l3_bringup l3.launch.py namespace:=NS`)
        launched = contextlib.nullcontext() if attach else launch_graph(namespace, run_dir / "logs",
                                                                         parameters=parameters)  # fmt: skip
        with launched as graph:
            if graph is None:
                print(f"attached to the node graph under /{namespace}", flush=True)
            else:
                pids = [p.pid for p in graph.processes]
                print(f"started {len(pids)} node processes under /{namespace} (pids {pids})", flush=True)
            client = GraphClient(namespace)
            inprocess = client.caller.node.create_publisher(EpisodeStats, f"/{namespace}/inprocess/episode_stats",
                                                            LATCHED)  # fmt: skip
            store = l3_typestore()

            def record_inprocess(label: str, curves) -> None:  # a learner beside the graph, as it ends
                now = client.caller.node.get_clock().now().nanoseconds
                for _, data in episode_stats_records(store, exp.name, label, curves, now):
                    inprocess.publish(data)  # (serialised: the bag's bytes, as write_curves writes them)

            meta = run_dir / "logs" / "bag_metadata.yaml"
            settings = yaml.safe_dump(exp.settings, sort_keys=False, allow_unicode=True)
            meta.write_text(yaml.safe_dump(run_metadata(settings), allow_unicode=True))
            # the recorder's process starts now, so that a stop at any point after this closes its bags
            recorder = _recorder(namespace, run_dir, meta, with_service_events=introspection != "off")
            try:
                for name in client.wait_for_graph():
                    print(f"  discovered {name}", flush=True)
                _one_call_each(client, exp.settings)
                recorder.start(RECORDER_WAIT_S + 30)
                outputs = run_graph(exp, client, workers=workers, on_inprocess=record_inprocess)
            finally:
                for line in recorder.stop():
                    print(line, flush=True)
                client.destroy()
        doc = write_run(exp, outputs, run_dir, backend="graph")
        (run_dir / "foxglove_layout.json").write_text(
            graph_layout(namespace, exp.graph_labels, joints=exp.settings["target"]["domain"] == "humanoid")
        )
    finally:
        rclpy.try_shutdown()
    print(format_table2(algorithm_metrics(doc), PAPER_TABLE2))
    print(f"mapping: {doc['mapping']}")
    print(f"plots: {run_dir / 'plots'}")
    print(run_dir)
    return 0


# inprocess/episode_stats: every episode kept for a subscriber that joins late (a learner's 1000s)
LATCHED = QoSProfile(depth=100_000, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)  # fmt: skip


RECORDER_WAIT_S = 120.0  # how long the recorder waits to match every recorded topic's publisher


def _recorder(namespace: str, run_dir, metadata, *, with_service_events: bool):
    """``l3 record`` for ``/<namespace>`` into ``<run>/bag`` (and ``bag_services``) as a process
    (``record.RecorderProcess``, started here), its output in ``<run>/logs/recorder.log``; its
    ``start`` returns once it has matched every topic of ``RECORDED_TOPICS`` (and the service
    events'), or raises ``PeerUnavailable`` naming what it did not match (its log's last line)."""
    from l3_bringup.recording.record import RecorderProcess

    names = RECORDED_TOPICS + (SERVICE_EVENT_TOPICS if with_service_events else ())
    args = ["--out", str(run_dir / "bag"), "--metadata", str(metadata), "--wait-s", str(RECORDER_WAIT_S),
            *(a for t in names for a in ("--wait-for", t))]  # fmt: skip
    if with_service_events:
        args += ["--services-out", str(run_dir / "bag_services")]
    return RecorderProcess(namespace, args, run_dir / "logs" / "recorder.log")


def _one_call_each(client, settings: dict) -> None:
    from l3_msgs.action import RunJob
    from l3_msgs.srv import DescribeCaseBase, GetMappingTable, ReleaseDomain, ResetDomain

    for side in ("source", "target"):
        request = ResetDomain.Request(domain=settings[side]["domain"])
        reset = client.caller.call(ResetDomain, client.service(side, "reset"), request)
        client.caller.call(ReleaseDomain, client.service(side, "release"), ReleaseDomain.Request())
        print(f"  {side} sim answers reset: {reset.domain} state {list(reset.state_names)}")
    described = client.caller.read(DescribeCaseBase, client.service("casebase", "describe"), DescribeCaseBase.Request())
    print(f"  casebase answers describe: {len(described.case_bases)} case bases stored")
    table = client.caller.read(
        GetMappingTable, client.service("mapper", "get_table"), GetMappingTable.Request(), check=False
    )
    print(f"  mapper answers get_table: status {table.status.code} ({table.status.message or 'ok'})")
    client.caller.wait_for_action(RunJob, client.service("agent", "run_job"))
    print("  agent serves the run_job action", flush=True)
