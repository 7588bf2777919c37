"""``l3``: the project's command line.

    l3 demo [--attach NS]           the three L3 stages through the node graph (small default)
    l3 run CONFIG [--backend B]     an experiment, in-process (default) or through the graph
    l3 reproduce table1|table2|table3|table4|fig2|fig4-fig7|trust [--config C] [--trials N] [--episodes E]
    l3 reproduce table5|fig8|fig9|fig10|fig11 [--quick]   Experiment 2 (Acrobot -> humanoid)
    l3 sweep SWEEP.yaml [--ray ADDR]  a grid of experiments (local processes, or Ray)
    l3 analyze BAG [BAG ...]        metrics, report and plots of a run from its bag(s)
    l3 replay BAG [--rate R]        re-publish a bag's topics in time order
    l3 casebase describe|list|query ...   calls to a running case-base node
    l3 mapper table|map ACTION      calls to a running mapper node
    l3 params CONFIG [--out DIR]    the nodes' ROS parameter file of an experiment (ros2 launch)
    l3 nodes                        how to start each node here and on a full ROS install

Every command that computes something prints progress, then its table, and as its last
line the run folder.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import signal
import sys
from pathlib import Path

import yaml

from l3_bringup.experiment import Experiment, load_experiment, set_dotted
from l3_bringup.metrics import PAPER_TABLE2, format_table2

NODE_TABLE = [
    ("l3_sim", "sim_node", "simulator: reset/step/release services, state/action topics"),
    ("l3_agent", "agent_node", "learner: run_job action, episode_stats/status topics"),
    ("l3_casebase", "casebase_node", "case base: build/insert/query/list/describe/export/import"),
    ("l3_mapper", "mapper_node", "Hebbian mapper: learn action, map/get_table services"),
]


def _overrides(args) -> dict:
    over: dict = {}
    if getattr(args, "trials", None):
        over["trials"] = args.trials
    if getattr(args, "episodes", None):
        over["target"] = {"episodes": args.episodes}
    if getattr(args, "seed", None) is not None:
        over["seed"] = args.seed
    for item in getattr(args, "set", None) or []:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise SystemExit(f"--set takes KEY=VALUE (a dotted setting and a YAML value), got {item!r}")
        set_dotted(over, key, yaml.safe_load(value))
    return over


def cmd_demo(args) -> int:
    import rclpy
    import yaml

    from l3_bringup.bags import write_curves
    from l3_bringup.graph import GraphClient, launch_graph, node_parameters
    from l3_bringup.pipeline import algorithm_metrics, new_run_dir, run_graph, write_run
    from l3_bringup.recorder import BagWriter, run_metadata, start_recorder, wait_until_quiet

    exp = Experiment(load_experiment(args.config, _overrides(args)))
    run_dir = new_run_dir(f"{exp.name}-demo", args.runs_dir)
    namespace = args.attach.strip("/") if args.attach else f"l3demo{os.getpid()}"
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
        launched = (
            contextlib.nullcontext()
            if args.attach
            else launch_graph(namespace, run_dir / "logs", parameters=parameters)
        )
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
            try:
                for name in client.wait_for_graph():
                    print(f"  discovered {name}", flush=True)
                _one_call_each(client, exp.settings)
                _wait_for_recorder(recorder, namespace, with_service_events=introspection != "off")
                outputs = run_graph(exp, client, workers=args.workers)
                wait_until_quiet(bag)
                for label, curves in outputs.inprocess_curves.items():  # one bag holds every learner
                    write_curves(bag, f"/{namespace}/inprocess/episode_stats", exp.name, label, curves,
                                 recorder.get_clock().now().nanoseconds)  # fmt: skip
            finally:
                stop_recorder()
                client.destroy()
            for b in (bag, services):
                if b is not None:
                    print(f"recorded {sum(b.counts.values())} messages on {len(b.counts)} topics to {b.path}")
        doc = write_run(exp, outputs, run_dir, backend="graph")
    finally:
        rclpy.try_shutdown()
    print(format_table2(algorithm_metrics(doc), PAPER_TABLE2))
    print(f"mapping: {doc['mapping']}")
    print(f"plots: {run_dir / 'plots'}")
    print(run_dir)
    return 0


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


def _wait_for_recorder(recorder, namespace: str, timeout_s: float = 30.0, *, with_service_events: bool) -> None:
    """Block until the recorder is subscribed and matched to every topic of the graph."""
    import time

    names = RECORDED_TOPICS + (SERVICE_EVENT_TOPICS if with_service_events else ())
    wanted = {f"/{namespace}/{t}" for t in names}
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        subs = recorder.subscriptions_by_topic
        if wanted <= set(subs) and all(subs[t].get_publisher_count() > 0 for t in wanted):
            return
        time.sleep(0.05)
    raise TimeoutError(f"recorder did not match all of {sorted(wanted)} within {timeout_s:.0f} s")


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


def cmd_run(args) -> int:
    from l3_bringup.pipeline import algorithm_metrics, new_run_dir, run_inprocess, write_run

    exp = Experiment(load_experiment(args.config, _overrides(args)))
    if args.backend == "graph":
        return cmd_demo(args)
    run_dir = new_run_dir(exp.name, args.runs_dir)
    outputs = run_inprocess(exp, workers=args.workers)
    doc = write_run(exp, outputs, run_dir, backend="inprocess")
    print(format_table2(algorithm_metrics(doc), PAPER_TABLE2))
    print(run_dir)
    return 0


def cmd_bag(args) -> int:
    from l3_bringup.bags import repair

    out = args.out or args.bag.with_name(args.bag.name + "-repaired")
    result = repair(args.bag, out)
    for line in result.damage:
        print(f"damaged: {line}")
    print(f"kept {sum(result.counts.values())} messages on {len(result.counts)} topics: "
          + ", ".join(f"{t} {n}" for t, n in sorted(result.counts.items())))  # fmt: skip
    print(out)
    return 0


def cmd_analyze(args) -> int:
    from l3_bringup.analysis import analyze

    out = args.out or (args.bags[0].parent / "analysis")
    doc = analyze(args.bags, out, baseline=args.baseline, config=args.config)
    print(doc["run"]["table"])
    for line in doc["run"]["damage"]:
        print(f"damaged: {line}")
    print(out)
    return 0


def cmd_replay(args) -> int:
    from l3_bringup.analysis import replay

    count = replay(args.bags, rate=args.rate, namespace=args.namespace, wait_s=args.wait)
    print(f"published {count} messages")
    return 0


def cmd_sweep(args) -> int:
    from l3_bringup.sweep import run_sweep

    out = run_sweep(args.sweep_file, args.runs_dir, ray_address=args.ray, workers=args.workers,
                    threads_per_point=args.threads)  # fmt: skip
    print((out / "sweep.md").read_text())
    print(out)
    return 0


def cmd_reproduce(args) -> int:
    from l3_bringup import reproduce

    over = _overrides(args)
    humanoid = args.what == "table5" or args.what in reproduce.HUMANOID_COMMANDS
    config = args.config or ("humanoid" if humanoid else "mountain_car")
    if args.what in ("table1", "table5"):
        print(getattr(reproduce, args.what)(config, seeds=args.seeds, overrides=over))
    elif args.what in reproduce.HUMANOID_COMMANDS:
        print(reproduce.COMMANDS[args.what](config, overrides=over, workers=args.workers, quick=args.quick))
    else:
        print(reproduce.COMMANDS[args.what](config, overrides=over, workers=args.workers))
    return 0


def _caller():
    import rclpy

    from l3_common.caller import ServiceCaller

    rclpy.init()
    return ServiceCaller("l3_cli", timeout_s=10.0)


def cmd_casebase(args) -> int:
    import numpy as np

    from l3_msgs.srv import DescribeCaseBase, ListCases, QueryCases

    caller = _caller()
    base = f"/{args.ns.strip('/')}/casebase" if args.ns.strip("/") else "/casebase"
    try:
        if args.action == "describe":
            r = caller.call(DescribeCaseBase, f"{base}/describe", DescribeCaseBase.Request(name=args.name))
            for cb in r.case_bases:
                print(
                    f"{cb.name}: {cb.num_cases} cases, {cb.construction}, from {cb.source_domain}, "
                    f"state {list(cb.state_names)}, actions {list(cb.action_names)}"
                )
        elif args.action == "list":
            r = caller.call(ListCases, f"{base}/list", ListCases.Request(name=args.name, limit=args.limit))
            print(f"{r.total} cases")
            for c in r.cases:
                print(f"P={list(np.round(c.problem, 6))} A={c.action_name} R={c.expected_return:.3f}")
        else:
            problems = np.array([[float(v) for v in row.split(",")] for row in args.state])
            request = QueryCases.Request(
                name=args.name,
                dimension=problems.shape[1],
                problems=problems.ravel().tolist(),
                similarity=args.similarity,
                use_threshold=args.threshold is not None,  # (left out: the node's threshold parameter)
                threshold=0.0 if args.threshold is None else args.threshold,
            )
            if args.projection:
                rows = [[int(v) for v in p.split(",")] for p in args.projection]
                request.projection = [v for row in rows for v in row]
                request.projection_width = len(rows[0])
            r = caller.call(QueryCases, f"{base}/query", request)
            for k, index in enumerate(r.case_index):
                print(
                    json.dumps(
                        {
                            "problem": problems[k].tolist(),
                            "case": int(index),
                            "action": int(r.action[k]),
                            "expected_return": r.expected_return[k],
                            "score": r.score[k],
                            "projection": int(r.projection_index[k]),
                        }
                    )
                )
    finally:
        caller.destroy()
    return 0


def cmd_mapper(args) -> int:
    from l3_msgs.srv import GetMappingTable, MapAction

    caller = _caller()
    base = f"/{args.ns.strip('/')}/mapper" if args.ns.strip("/") else "/mapper"
    try:
        if args.action == "table":
            m = caller.call(GetMappingTable, f"{base}/get_table", GetMappingTable.Request()).mapping
            for t, s in zip(m.target_actions, m.target_to_source, strict=True):
                print(f"{t} -> {m.source_actions[s]}")
        else:
            r = caller.call(MapAction, f"{base}/map", MapAction.Request(target_action=args.target_action))
            print(r.source_action)
    finally:
        caller.destroy()
    return 0


def cmd_params(args) -> int:
    from l3_bringup.graph import node_parameters, params_file_text

    name = Path(args.config).stem  # (a packaged name, or a file's)
    text = params_file_text(name, node_parameters(Experiment(load_experiment(args.config)).settings))
    if args.out is None:
        print(text, end="")
        return 0
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / f"{name}.yaml"
    path.write_text(text)
    print(path)
    return 0


def cmd_nodes(_args) -> int:
    print("Start a node here (wheels venv; after `source tools/env.sh`):")
    for pkg, exe, what in NODE_TABLE:
        print(f"  install/{pkg}/lib/{pkg}/{exe} --ros-args -r __ns:=/l3/<name>   # {what}")
    print("On a full ROS 2 Jazzy install:")
    for pkg, exe, _ in NODE_TABLE:
        print(f"  ros2 run {pkg} {exe} --ros-args -r __ns:=/l3/<name>")
    print("  ros2 launch l3_bringup l3.launch.py experiment:=mountain_car   # the whole graph under /l3")
    print("  l3 demo --attach l3                                            # the demo through it")
    return 0


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="l3", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command", required=True)

    def sized(q, config):
        q.add_argument("--config", default=config, help="experiment YAML (path or packaged name)")
        q.add_argument("--trials", type=int, help="override the number of trials")
        q.add_argument("--episodes", type=int, help="override the number of target episodes")
        q.add_argument("--seed", type=int, help="override the experiment seed")
        q.add_argument("--set", action="append", metavar="KEY=VALUE",
                       help="override any setting: a dotted key and a YAML value, e.g. mapping.parallel=1")  # fmt: skip
        q.add_argument("--workers", type=int, default=None, help="parallel processes (default: cores)")
        q.add_argument("--runs-dir", default="runs", type=__import__("pathlib").Path)

    q = sub.add_parser("demo", help="the L3 pipeline through the node graph (small)")
    sized(q, "demo")
    q.add_argument("--attach", metavar="NS", help="use the node graph running under /NS (ros2 launch) instead")
    q.set_defaults(func=cmd_demo)
    q = sub.add_parser("run", help="run an experiment")
    sized(q, "mountain_car")
    q.add_argument("config_file", nargs="?", help="experiment YAML (overrides --config)")
    q.add_argument("--backend", choices=("inprocess", "graph"), default="inprocess")
    q.add_argument("--attach", metavar="NS", help="graph backend: the node graph running under /NS (ros2 launch)")
    q.set_defaults(func=lambda a: cmd_run(_with_config(a)))
    q = sub.add_parser("reproduce", help="reproduce a table/figure of the paper (full size)")
    q.add_argument("what", choices=("table1", "table2", "table3", "table4", "fig2", "fig4", "fig5", "fig6", "fig7",
                                    "trust", "table5", "fig8", "fig9", "fig10", "fig11"))  # fmt: skip
    sized(q, None)
    q.add_argument("--seeds", type=int, default=10, help="table1/table5: number of mapping seeds")
    q.add_argument("--quick", action="store_true", help="Experiment 2 at the smaller size of reproduce.HUMANOID_QUICK")
    q.set_defaults(func=cmd_reproduce)
    q = sub.add_parser("sweep", help="a grid of experiments, on local processes or a Ray cluster")
    q.add_argument("sweep_file", type=__import__("pathlib").Path)
    q.add_argument("--ray", metavar="ADDRESS", help="run on Ray: 'local', 'auto' or ray://host:port")
    q.add_argument("--workers", type=int, help="local processes (default: cores)")
    q.add_argument("--threads", type=int, default=1, help="threads (trials in parallel) per point")
    q.add_argument("--runs-dir", default="runs", type=__import__("pathlib").Path)
    q.set_defaults(func=cmd_sweep)
    q = sub.add_parser("analyze", help="metrics, tables and plots of a run from its bag(s)")
    q.add_argument("bags", nargs="+", type=__import__("pathlib").Path, help="bag folders or .mcap files")
    q.add_argument("--out", type=__import__("pathlib").Path, help="output folder (default: <bag>/../analysis)")
    q.add_argument("--baseline", help="no-transfer learner (default: the bag's settings)")
    q.add_argument("--config", help="experiment settings (default: those stored in the bag)")
    q.set_defaults(func=cmd_analyze)
    q = sub.add_parser("bag", help="bag tools: repair a bag cut short by a crash")
    q.add_argument("action", choices=["repair"])
    q.add_argument("bag", type=__import__("pathlib").Path, help="the damaged bag folder or .mcap file")
    q.add_argument("--out", type=__import__("pathlib").Path, help="the repaired bag (default: <bag>-repaired)")
    q.set_defaults(func=cmd_bag)
    q = sub.add_parser("replay", help="re-publish a bag's topics in time order")
    q.add_argument("bags", nargs="+", type=__import__("pathlib").Path)
    q.add_argument("--rate", type=float, default=1.0, help="speed factor (2 = twice as fast)")
    q.add_argument("--namespace", default="", help="prefix for the republished topics")
    q.add_argument("--wait", type=float, default=1.0, help="seconds for subscribers to discover the topics")
    q.set_defaults(func=cmd_replay)
    q = sub.add_parser("casebase", help="call a running case-base node")
    q.add_argument("action", choices=("describe", "list", "query"))
    q.add_argument("--ns", default="l3", help="graph namespace (the node is <ns>/casebase)")
    q.add_argument("--name", default="", help="case base")
    q.add_argument("--limit", type=int, default=20)
    q.add_argument("--state", action="append", default=[], help="query: comma-separated problem; repeatable")
    q.add_argument("--projection", action="append", default=[], help="query: comma-separated indices; repeatable")
    q.add_argument("--similarity", default="")
    q.add_argument("--threshold", type=float, default=None)
    q.set_defaults(func=cmd_casebase)
    q = sub.add_parser("mapper", help="call a running mapper node")
    q.add_argument("action", choices=("table", "map"))
    q.add_argument("target_action", nargs="?", default="")
    q.add_argument("--ns", default="l3")
    q.set_defaults(func=cmd_mapper)
    q = sub.add_parser("params", help="the nodes' ROS parameter file of an experiment (for ros2 launch)")
    q.add_argument("config", help="experiment YAML (path or packaged name)")
    q.add_argument("--out", type=__import__("pathlib").Path, help="write <out>/<experiment>.yaml instead of printing")
    q.set_defaults(func=cmd_params)
    q = sub.add_parser("nodes", help="how to start each node")
    q.set_defaults(func=cmd_nodes)
    return p


def _with_config(args):
    if args.config_file:
        args.config = args.config_file
    return args


STOPPED = "l3: stopped by {}; the run folder keeps what was recorded (its bags are closed)"


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    signals: list[int] = []

    def on_stop(signum, frame) -> None:  # rclpy's handler, installed later, calls this one after its own
        signals.append(signum)
        raise KeyboardInterrupt

    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, on_stop)
    try:
        return int(args.func(args) or 0)
    except (FileNotFoundError, ValueError, KeyError) as exc:
        if not signals:
            print(f"l3: error: {exc}", file=sys.stderr)
            return 2
    except KeyboardInterrupt:
        pass
    except Exception:
        if not signals:  # a signal shuts rclpy's context down under a running call: that error is the stop
            raise
    name = signal.Signals(signals[0]).name if signals else "SIGINT"
    print(STOPPED.format(name), file=sys.stderr)
    return 128 + (signals[0] if signals else signal.SIGINT)


if __name__ == "__main__":
    sys.exit(main())
