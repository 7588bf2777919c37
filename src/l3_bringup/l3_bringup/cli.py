"""``l3``: the project's command line.

    l3 demo [--attach NS]           the three L3 stages through the node graph (small default)
    l3 run CONFIG [--backend B]     an experiment, in-process (default) or through the graph
                    [--ray ADDR]    ... its trials as shards over a Ray cluster (--resume RUN_DIR)
    l3 reproduce table1|table2|table3|table4|fig2|fig4-fig7|trust [--config C] [--trials N] [--episodes E]
    l3 reproduce table5|fig8|fig9|fig10|fig11|pairing [--quick]   Experiment 2 (Acrobot -> humanoid)
    l3 sweep SWEEP.yaml [--ray ADDR]  a grid of experiments (local processes, or Ray: each point's
                                    trials as shards)
    l3 analyze BAG [BAG ...]        metrics, report and plots of a run from its bag(s)
    l3 bag repair BAG               a bag cut short by a crash, copied into a complete one
    l3 replay BAG [--rate R]        re-publish a bag's topics in time order
    l3 record NS --out BAG          record a graph's topics, as a process of its own (ros2 bag record)
    l3 results export RUN NAME | sync | check   committed results (docs/results/) and the docs quoting them
    l3 stage source|mapping|target  one stage of an experiment through a running node graph
    l3 casebase describe|list|query ...   calls to a running case-base node
    l3 mapper table|map ACTION      calls to a running mapper node
    l3 params CONFIG [--out DIR]    the nodes' ROS parameter file of an experiment (ros2 launch)
    l3 layout [--namespace NS]      a Foxglove layout for a node graph (markers, curves, joint angles)
    l3 nodes                        how to start each node here and on a full ROS install

Every command that computes something prints progress, then its table, and as its last
line the run folder. Exit codes: 0 done; 1 a node refused or did not answer (one line on
standard error: the service, the status code, the message; or a run on Ray stopped); 2 a bad
argument or setting (one line each: ``UsageError``, ``SettingsError``); 70 a bug of the program
(its traceback, then one line saying so); 128 + N stopped by signal N.
"""

from __future__ import annotations

import argparse
import signal
import sys
import traceback
from pathlib import Path

from l3_bringup.experiments.errors import ClusterRunError, SettingsError, UsageError
from l3_bringup.experiments.schema import BACKENDS
from l3_bringup.experiments.settings import Experiment, checked_experiment, command_line_overrides, load_experiment

DEFAULT_CONFIG = {"demo": "demo", "run": "mountain_car", "stage": "demo"}


def _cluster(args):
    """The ``RayCluster`` of ``--ray``/``--shards`` (None without ``--ray``)."""
    if getattr(args, "resume", None) is not None and not args.ray:
        raise UsageError("--resume continues a run on Ray: give --ray ADDRESS too")
    if not args.ray:
        if args.shards is not None:
            raise UsageError("--shards splits trials over a Ray cluster: give --ray ADDRESS too")
        return None
    from l3_bringup.experiments.cluster import RayCluster

    return RayCluster(args.ray, shards=args.shards)


def _experiment(args) -> Experiment:
    over = command_line_overrides(trials=getattr(args, "trials", None), episodes=getattr(args, "episodes", None),
                                  seed=getattr(args, "seed", None), sets=getattr(args, "set", None))  # fmt: skip
    return checked_experiment(load_experiment(args.config, over))


def cmd_demo(args) -> int:
    from l3_bringup.commands.demo import demo

    return demo(_experiment(args), runs_dir=args.runs_dir, attach=args.attach, workers=args.workers)


def cmd_run(args) -> int:
    args.config = args.config_file or args.config or (
        str(args.resume / "config.yaml") if args.resume is not None else DEFAULT_CONFIG["run"])  # fmt: skip
    if args.backend == "graph":
        if args.ray or args.resume is not None:
            raise UsageError("--ray and --resume run an experiment's trials as shards in process, not the graph")
        return cmd_demo(args)
    from l3_bringup.experiments.stages import run_experiment
    from l3_bringup.reports.metrics import PAPER_TABLE2, format_table2
    from l3_bringup.reports.run_folder import algorithm_metrics, start_run_dir, write_run

    exp = _experiment(args)
    cluster = _cluster(args)
    if args.live and cluster is not None:
        raise UsageError("--live serves a run in this process; a run on Ray (--ray) shows its progress bars")
    run_dir = start_run_dir(exp, exp.name, args.runs_dir, resume=args.resume)
    view = None
    if args.live:  # (only then: a run without --live builds none of it)
        from l3_bringup.reports.live import LiveView

        s = exp.settings
        trials = {"source": int(s["trials"]), **{label: min(int(s["trials"]), int((a or {}).get("max_trials",
                  s["trials"]))) for label, a in s["algorithms"].items()}}  # fmt: skip
        view = LiveView(exp.name, trials, port=args.live_port)
        print(f"live view: {view.url} (Foxglove: Open connection -> Foxglove WebSocket)", flush=True)
    try:
        outputs, backend = run_experiment(exp, run_dir, workers=args.workers, watch=None if view is None else
                                          view.watch(), ray=cluster, resume=args.resume is not None)  # fmt: skip
    finally:
        if view is not None:
            view.close()
    doc = write_run(exp, outputs, run_dir, backend=backend)
    if view is not None:
        from l3_bringup.reports.layout import live_layout

        (run_dir / "foxglove_layout.json").write_text(live_layout(list(trials)))
    print(format_table2(algorithm_metrics(doc), PAPER_TABLE2))
    print(run_dir)
    return 0


def cmd_layout(args) -> int:
    from l3_bringup.reports.layout import graph_layout

    exp = Experiment(load_experiment(args.config))
    text = graph_layout(args.namespace, exp.graph_labels, joints=exp.settings["target"]["domain"] == "humanoid")
    if args.out is None:
        print(text)
        return 0
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text)
    print(args.out)
    return 0


def cmd_reproduce(args) -> int:
    from l3_bringup.commands import reproduce
    from l3_bringup.experiments.stages import Placement

    over = command_line_overrides(trials=args.trials, episodes=args.episodes, seed=args.seed, sets=args.set)
    humanoid = args.what in reproduce.HUMANOID_COMMANDS or args.what in ("table5", "pairing")
    config = args.config or ("humanoid" if humanoid else "mountain_car")
    cluster = _cluster(args)
    if cluster is not None and args.what in ("table1", "table5", "pairing", "state_mapping"):
        raise UsageError(f"reproduce {args.what} runs in this process (its work is not trials of learners): "
                         "drop --ray")  # fmt: skip
    place = Placement(args.workers, cluster, args.resume, args.runs_dir)  # (--resume without --ray: refused)
    if args.what in ("table1", "table5", "state_mapping"):
        print(getattr(reproduce, args.what)(config, seeds=args.seeds, overrides=over, place=place))
    elif args.what in reproduce.HUMANOID_COMMANDS:
        print(reproduce.COMMANDS[args.what](config, overrides=over, place=place, quick=args.quick))
    else:
        print(reproduce.COMMANDS[args.what](config, overrides=over, place=place))
    return 0


def cmd_record(args) -> int:
    from l3_bringup.recording.record import record, selection_of

    try:
        selection = selection_of(args.include, args.exclude, args.rate)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    return record(args.namespace, args.out, selection, services_out=args.services_out, metadata=args.metadata,
                  quiet_s=args.quiet_s, wait_for=args.wait_for, wait_s=args.wait_s)  # fmt: skip


def cmd_sweep(args) -> int:
    from l3_bringup.commands.sweep import run_sweep

    out = run_sweep(args.sweep_file, args.runs_dir, cluster=_cluster(args), workers=args.workers,
                    threads_per_point=args.threads, resume=args.resume)  # fmt: skip
    print((out / "sweep.md").read_text())
    print(out)
    return 0


def cmd_analyze(args) -> int:
    from l3_bringup.reports.analysis import analyze

    out = args.out or (args.bags[0].parent / "analysis")
    doc = analyze(args.bags, out, baseline=args.baseline, config=args.config)
    print(doc["run"]["table"])
    for line in doc["run"]["damage"]:
        print(f"damaged: {line}")
    print(out)
    return 0


def cmd_bag(args) -> int:
    from l3_bringup.recording.bags import repair

    out = args.out or args.bag.with_name(args.bag.name + "-repaired")
    result = repair(args.bag, out)
    for line in result.damage:
        print(f"damaged: {line}")
    print(f"kept {sum(result.counts.values())} messages on {len(result.counts)} topics: "
          + ", ".join(f"{t} {n}" for t, n in sorted(result.counts.items())))  # fmt: skip
    print(out)
    return 0


def cmd_replay(args) -> int:
    from l3_bringup.recording.replay import replay

    count = replay(args.bags, rate=args.rate, namespace=args.namespace, wait_s=args.wait)
    print(f"published {count} messages")
    return 0


def _pages(root: Path) -> list[Path]:
    return [root / "README.md", *sorted((root / "docs").glob("*.md"))]


def cmd_results(args) -> int:
    from l3_bringup.reports import results

    root = Path.cwd()
    if args.action == "export":
        if args.run is None or args.name is None:
            raise UsageError("results export takes RUN_DIR NAME (the run folder, then docs/results/NAME)")
        print(results.export(args.run, root / "docs" / "results" / args.name, command=args.run_command,
                             wall_s=args.wall_s, allow_dirty=args.allow_dirty))  # fmt: skip
        return 0
    if args.action == "sync":
        for page in results.sync(_pages(root), root):
            print(f"rewrote {page}")
        return 0
    stale = results.stale(_pages(root), root)
    for line in stale:
        print(f"stale: {line}")
    return 1 if stale else 0


def cmd_stage(args) -> int:
    from l3_bringup.commands.nodes import stage

    return stage(_experiment(args), args.stage, ns=args.ns, learner=args.learner, print_goal=args.print_goal)


def cmd_casebase(args) -> int:
    from l3_bringup.commands.nodes import casebase

    return casebase(args.action, ns=args.ns, name=args.name, limit=args.limit, states=args.state,
                    projections=args.projection, similarity=args.similarity, threshold=args.threshold)  # fmt: skip


def cmd_mapper(args) -> int:
    from l3_bringup.commands.nodes import mapper

    return mapper(args.action, ns=args.ns, target_action=args.target_action)


def cmd_params(args) -> int:
    from l3_bringup.commands.nodes import params

    return params(args.config, args.out)


def cmd_nodes(_args) -> int:
    from l3_bringup.commands.nodes import nodes

    return nodes()


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="l3", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command", required=True)

    def sized(q, config, runs_here: bool = True):
        """The experiment's options; ``runs_here``: the command runs it (workers, a run folder)."""
        q.add_argument("--config", default=config, help="experiment YAML (path or packaged name)")
        q.add_argument("--trials", type=int, help="override the number of trials")
        q.add_argument("--episodes", type=int, help="override the number of target episodes")
        q.add_argument("--seed", type=int, help="override the experiment seed")
        q.add_argument("--set", action="append", metavar="KEY=VALUE",
                       help="override any setting: a dotted key and a YAML value, e.g. mapping.parallel=1")  # fmt: skip
        if runs_here:
            q.add_argument("--workers", type=int, default=None, help="parallel processes (default: cores)")
            q.add_argument("--runs-dir", default="runs", type=Path)

    q = sub.add_parser("demo", help="the L3 pipeline through the node graph (small)")
    sized(q, DEFAULT_CONFIG["demo"])
    q.add_argument("--attach", metavar="NS", help="use the node graph running under /NS (ros2 launch) instead")
    q.set_defaults(func=cmd_demo)

    def on_ray(q, resume_help: str) -> None:
        q.add_argument("--ray", metavar="ADDRESS",
                       help="run every stage's trials as shards over Ray: local (a new instance here), auto (the "
                            "cluster this machine joined), host:6379 or ray://host:10001")  # fmt: skip
        q.add_argument("--shards", type=int, help="--ray: shards per learner (default: the cluster's CPUs)")
        q.add_argument("--resume", type=Path, metavar="DIR", help=resume_help)

    q = sub.add_parser("run", help="run an experiment")
    sized(q, None)
    on_ray(q, "--ray: finish the run in this run folder, running only its missing shards")
    q.add_argument("config_file", nargs="?", help="experiment YAML (overrides --config)")
    q.add_argument("--backend", choices=BACKENDS, default="inprocess")
    q.add_argument("--attach", metavar="NS", help="graph backend: the node graph running under /NS (ros2 launch)")
    q.add_argument("--live", action="store_true", help="in-process: serve a live Foxglove view (curves, scene)")
    q.add_argument("--live-port", type=int, default=0, help="the live view's port (default: a free one, printed)")
    q.set_defaults(func=cmd_run)
    q = sub.add_parser("reproduce", help="reproduce a table/figure of the paper (full size)")
    q.add_argument("what", choices=("table1", "table2", "table3", "table4", "fig2", "fig4", "fig5", "fig6", "fig7",
                                    "trust", "table5", "fig8", "fig9", "fig10", "fig11", "pairing",
                                    "state_mapping"))  # fmt: skip
    sized(q, None)
    q.add_argument("--seeds", type=int, default=10, help="table1/table5/state_mapping: number of mapping seeds")
    q.add_argument("--quick", action="store_true", help="Experiment 2 at the smaller size of reproduce.HUMANOID_QUICK")
    on_ray(q, "--ray: finish the run in this run folder, running only its missing shards")
    q.set_defaults(func=cmd_reproduce)
    q = sub.add_parser("record", help="record a node graph's topics to a bag, as its own process (ros2 bag record)")
    q.add_argument("namespace", help="the graph's namespace (its topics are /NAMESPACE/...)")
    q.add_argument("--out", type=Path, required=True, help="the bag folder to write (must not exist)")
    q.add_argument("--include", action="append", default=[], metavar="RE", help="keep only topics matching one")
    q.add_argument("--exclude", action="append", default=[], metavar="RE", help="drop topics matching one")
    q.add_argument(
        "--rate",
        action="append",
        default=[],
        metavar="RE=HZ",
        help="at most HZ messages a second of the topics matching RE (default: markers at 5; 0: all)",
    )
    q.add_argument("--services-out", type=Path, help="the bag of the service events (default: none recorded)")
    q.add_argument("--metadata", type=Path, help="a YAML mapping stored as the bag's custom metadata")
    q.add_argument(
        "--quiet-s", type=float, default=0.5, help="after a stop, record until this long passes without a message"
    )
    q.add_argument(
        "--wait-for",
        action="append",
        default=[],
        metavar="TOPIC",
        help="say 'recording' only once matched to a publisher of each (below the namespace)",
    )
    q.add_argument("--wait-s", type=float, default=120.0, help="how long --wait-for waits before it fails")
    q.set_defaults(func=cmd_record)
    q = sub.add_parser("sweep", help="a grid of experiments, on local processes or a Ray cluster")
    q.add_argument("sweep_file", type=Path)
    on_ray(q, "--ray: finish the sweep in this sweep folder (finished points kept, the others' missing shards run)")
    q.add_argument("--workers", type=int, help="local processes (default: cores)")
    q.add_argument("--threads", type=int, default=1, help="threads (trials in parallel) per point")
    q.add_argument("--runs-dir", default="runs", type=Path)
    q.set_defaults(func=cmd_sweep)
    q = sub.add_parser("analyze", help="metrics, tables and plots of a run from its bag(s)")
    q.add_argument("bags", nargs="+", type=Path, help="bag folders or .mcap files")
    q.add_argument("--out", type=Path, help="output folder (default: <bag>/../analysis)")
    q.add_argument("--baseline", help="the learner to compare with (default: the run's; any learner recorded)")
    q.add_argument("--config", help="experiment settings (default: those stored in the bag)")
    q.set_defaults(func=cmd_analyze)
    q = sub.add_parser("bag", help="bag tools: repair a bag cut short by a crash")
    q.add_argument("action", choices=["repair"])
    q.add_argument("bag", type=Path, help="the damaged bag folder or .mcap file")
    q.add_argument("--out", type=Path, help="the repaired bag (default: <bag>-repaired)")
    q.set_defaults(func=cmd_bag)
    q = sub.add_parser("replay", help="re-publish a bag's topics in time order")
    q.add_argument("bags", nargs="+", type=Path)
    q.add_argument("--rate", type=float, default=1.0, help="speed factor (2 = twice as fast)")
    q.add_argument("--namespace", default="", help="prefix for the republished topics")
    q.add_argument("--wait", type=float, default=1.0, help="seconds for subscribers to discover the topics")
    q.set_defaults(func=cmd_replay)
    q = sub.add_parser("results", help="committed results: export a run folder, sync or check the docs quoting them")
    q.add_argument("action", choices=("export", "sync", "check"))
    q.add_argument("run", nargs="?", type=Path, help="export: the run folder")
    q.add_argument("name", nargs="?", help="export: the results folder's name (docs/results/NAME)")
    q.add_argument(
        "--command",
        dest="run_command",  # (not `command`: that is the subcommand's name)
        help="export: the command that made the run (when its metrics.json has none)",
    )
    q.add_argument("--wall-s", type=float, help="export: the run's wall time (when its metrics.json has none)")
    q.add_argument("--allow-dirty", action="store_true", help="export a run made on uncommitted changes")
    q.set_defaults(func=cmd_results)
    q = sub.add_parser("stage", help="one stage of an experiment through a running node graph")
    q.add_argument("stage", choices=("source", "mapping", "target"))
    sized(q, DEFAULT_CONFIG["stage"], runs_here=False)  # (the running graph does the work)
    q.add_argument("--ns", default="l3", help="graph namespace (the nodes are <ns>/source, <ns>/agent, ...)")
    q.add_argument("--learner", help="target: the learner (default: the experiment's first that uses cases)")
    q.add_argument("--print-goal", action="store_true", help="print the action goal for `ros2 action send_goal`")
    q.set_defaults(func=cmd_stage)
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
    q.add_argument("--out", type=Path, help="write <out>/<experiment>.yaml instead of printing")
    q.set_defaults(func=cmd_params)
    q = sub.add_parser("layout", help="a Foxglove layout for a node graph's topics (markers, curves, joints)")
    q.add_argument("--namespace", default="l3", help="the graph's namespace")
    q.add_argument("--config", default="demo", help="the experiment whose learners the plots show")
    q.add_argument("--out", type=Path, help="write it here instead of printing it")
    q.set_defaults(func=cmd_layout)
    q = sub.add_parser("nodes", help="how to start each node")
    q.set_defaults(func=cmd_nodes)
    return p


STOPPED = "l3: stopped by {}; the run folder keeps what was recorded (its bags are closed)"
LEARNING_COMMANDS = ("demo", "run", "reproduce", "sweep")


def main(argv: list[str] | None = None) -> int:
    from l3_common.service import PeerUnavailable, RemoteError

    args = parser().parse_args(argv)
    signals: list[int] = []

    def on_stop(signum, frame) -> None:  # rclpy's handler, installed later, calls this one after its own
        signals.append(signum)
        raise KeyboardInterrupt

    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, on_stop)
    if args.command in LEARNING_COMMANDS:
        from l3_bringup.provenance import source_at_start

        source_at_start()  # the checkout this run starts from, whatever lands while it runs
    try:
        return int(args.func(args) or 0)
    except RemoteError as exc:  # "<service>: <CODE>: <message>"
        if not signals:
            print(f"l3: {exc}", file=sys.stderr)
            return 1
    except PeerUnavailable as exc:
        if not signals:
            print(f"l3: UNAVAILABLE: {exc}", file=sys.stderr)
            return 1
    except ClusterRunError as exc:
        if not signals:
            print(f"l3: {exc}", file=sys.stderr)
            return 1
    except SettingsError as exc:  # every problem of the settings, one line each, before any stage
        if not signals:
            for line in exc.lines:
                print(f"l3: settings: {line}", file=sys.stderr)
            return 2
    except (UsageError, FileNotFoundError, FileExistsError) as exc:
        if not signals:
            print(f"l3: error: {exc}", file=sys.stderr)
            return 2
    except KeyboardInterrupt:
        pass
    except Exception:
        if not signals:  # a signal shuts rclpy's context down under a running call: that error is the stop
            traceback.print_exc()
            said = (f"l3: internal error: a bug in l3, not a bad argument (the traceback is above; what "
                    f"`l3 {args.command}` had finished is in its run folder, printed as it went)")  # fmt: skip
            print(said, file=sys.stderr)
            return 70
    name = signal.Signals(signals[0]).name if signals else "SIGINT"
    print(STOPPED.format(name), file=sys.stderr)
    return 128 + (signals[0] if signals else signal.SIGINT)


if __name__ == "__main__":
    sys.exit(main())
