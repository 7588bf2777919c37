"""``l3 demo`` and ``l3 run --backend graph``: an experiment through the ROS 2 node graph, recorded.

Starts the five node processes under a fresh namespace (or attaches to a running graph,
``--attach NS``), prints what it discovered and one answer from each node, records every
topic below the namespace to ``<run>/bag/`` (and the service events to ``<run>/bag_services/``
when introspection is on), runs the stages (``experiments.stages.run_graph``), writes the run
folder (with ``foxglove_layout.json``, a Foxglove layout for the bag: ``reports.layout``) and
prints the metrics, the mapping and, as its last line, the run folder. Learners that run
in-process beside the graph are written into the same bag as they finish.
"""

from __future__ import annotations

import contextlib
import os
import time

import yaml

from l3_bringup.experiments.settings import Experiment
from l3_bringup.reports.metrics import PAPER_TABLE2, format_table2

RECORDED_TOPICS = (
    "source/state",
    "source/action",
    "target/state",
    "target/action",
    "agent/episode_stats",
    "agent/status",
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
    from l3_bringup.recording.bags import write_curves
    from l3_bringup.recording.recorder import BagWriter, start_recorder, wait_until_quiet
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
            meta = run_metadata(yaml.safe_dump(exp.settings, sort_keys=False, allow_unicode=True))
            bag = BagWriter(run_dir / "bag", meta)
            services = BagWriter(run_dir / "bag_services", meta) if introspection != "off" else None
            recorder, stop_recorder = start_recorder(namespace, bag, services_bag=services)

            def record_inprocess(label: str, curves) -> None:  # a learner beside the graph, as it ends
                write_curves(bag, f"/{namespace}/inprocess/episode_stats", exp.name, label, curves,
                             recorder.get_clock().now().nanoseconds)  # fmt: skip

            try:
                for name in client.wait_for_graph():
                    print(f"  discovered {name}", flush=True)
                _one_call_each(client, exp.settings)
                _wait_for_recorder(recorder, namespace, with_service_events=introspection != "off")
                outputs = run_graph(exp, client, workers=workers, on_inprocess=record_inprocess)
                wait_until_quiet(bag)
            finally:
                stop_recorder()
                client.destroy()
            for b in (bag, services):
                if b is not None:
                    print(f"recorded {sum(b.counts.values())} messages on {len(b.counts)} topics to {b.path}")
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


def _wait_for_recorder(recorder, namespace: str, timeout_s: float = 120.0, *, with_service_events: bool) -> None:
    """Block until the recorder is subscribed and matched to every topic of the graph. The
    recorder's thread runs at a low priority (it yields to the lockstep it records), so on a
    busy machine discovery takes a while; ``PeerUnavailable`` names what is still unmatched."""
    from l3_common.service import PeerUnavailable

    names = RECORDED_TOPICS + (SERVICE_EVENT_TOPICS if with_service_events else ())
    wanted = {f"/{namespace}/{t}" for t in names}
    deadline = time.monotonic() + timeout_s
    while True:
        subs = recorder.subscriptions_by_topic
        missing = sorted(t for t in wanted if t not in subs or subs[t].get_publisher_count() == 0)
        if not missing:
            return
        if time.monotonic() >= deadline:
            raise PeerUnavailable(f"the recorder did not match {missing} within {timeout_s:.0f} s (the machine "
                                  "is busy, or those nodes publish nothing)")  # fmt: skip
        time.sleep(0.05)


def _one_call_each(client, settings: dict) -> None:
    from l3_msgs.action import RunJob
    from l3_msgs.srv import DescribeCaseBase, GetMappingTable, ReleaseDomain, ResetDomain

    for side in ("source", "target"):
        request = ResetDomain.Request(domain=settings[side]["domain"])
        reset = client.caller.call(ResetDomain, client.service(side, "reset"), request)
        client.caller.call(ReleaseDomain, client.service(side, "release"), ReleaseDomain.Request())
        print(f"  {side} sim answers reset: {reset.domain} state {list(reset.state_names)}")
    described = client.caller.call(DescribeCaseBase, client.service("casebase", "describe"), DescribeCaseBase.Request())
    print(f"  casebase answers describe: {len(described.case_bases)} case bases stored")
    table = client.caller.call(
        GetMappingTable, client.service("mapper", "get_table"), GetMappingTable.Request(), check=False
    )
    print(f"  mapper answers get_table: status {table.status.code} ({table.status.message or 'ok'})")
    client.caller.wait_for_action(RunJob, client.service("agent", "run_job"))
    print("  agent serves the run_job action", flush=True)
