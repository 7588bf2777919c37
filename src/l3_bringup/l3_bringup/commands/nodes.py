"""Commands that talk to a running node graph (``l3 stage``, ``l3 casebase``, ``l3 mapper``), and
how to start one (``l3 nodes``, ``l3 params``).

``l3 stage source|mapping|target`` runs one stage of an experiment through the nodes under
``/<ns>``: the source job through the agent's ``run_job`` action (the case base node builds
the experiment's case bases), the Hebbian mapping through the mapper's ``learn`` action, one
target learner's job through the agent. ``--print-goal`` prints the goal instead, as the YAML
``ros2 action send_goal`` takes. ``l3 casebase`` and ``l3 mapper`` call the case base's and
the mapper's services and print their answers with names (actions by name, not index).

A node's refusal (a non-OK ``l3_msgs/Status``) or a node that does not answer is one line on
standard error, ``l3: <service>: <CODE>: <message>``, and exit code 1 (``cli.main``).
"""

from __future__ import annotations

import json
from pathlib import Path

import yaml

from l3_bringup.experiments.errors import UsageError
from l3_bringup.experiments.settings import Experiment

STAGES = ("source", "mapping", "target")


def _caller():
    import rclpy

    from l3_common.caller import ServiceCaller

    rclpy.init()
    return ServiceCaller("l3_cli", timeout_s=10.0)


def _base(ns: str, node: str) -> str:
    ns = ns.strip("/")
    return f"/{ns}/{node}" if ns else f"/{node}"


def _goal_yaml(fields: dict) -> str:
    """A goal as one YAML flow mapping (strings JSON-quoted: valid YAML, one shell argument)."""
    return "{" + ", ".join(f"{k}: {json.dumps(v, ensure_ascii=False)}" for k, v in fields.items()) + "}"


def stage(exp: Experiment, which: str, *, ns: str, learner: str | None = None, print_goal: bool = False) -> int:
    """One stage of ``exp`` through the graph under ``/ns`` (see the module docstring)."""
    from l3_bringup.experiments.graph import GraphClient

    s = exp.settings
    if which == "target":
        label = learner or next((k for k in exp.labels if (s["algorithms"][k] or {}).get("heuristic", {})
                                 .get("type") == "cases"), exp.labels[0])  # fmt: skip
        if label not in exp.labels:
            raise UsageError(f"--learner {label!r} is not a learner of {exp.name!r}; learners: {exp.labels}")
        job, experiment_stage = exp.target_job(label), "target"
    elif which == "source":
        job, experiment_stage = exp.source_job(exp.constructions()), "source"
    if print_goal:
        if which == "mapping":
            from l3_mapper.conversions import OVERRIDABLE

            overrides = {k: s["mapping"][k] for k in OVERRIDABLE if k in s["mapping"]}
            print(_goal_yaml({"source_domain": s["source"]["domain"], "target_domain": s["target"]["domain"],
                              "seed": int(s["seed"]) + 2, "overrides_yaml": yaml.safe_dump(overrides)}))  # fmt: skip
        else:
            print(_goal_yaml({"settings_yaml": GraphClient.job_settings(exp.name, experiment_stage, job)}))
        return 0
    import rclpy

    from l3_bringup.progress import EpisodeProgress

    rclpy.init()
    client = GraphClient(ns.strip("/"), timeout_s=10.0)
    try:
        if which == "mapping":
            m = client.learn_mapping(s["mapping"], s["source"]["domain"], s["target"]["domain"], int(s["seed"]) + 2)
            print(f"mapping {m.target_domain} -> {m.source_domain} ({m.iterations} iterations):")
            for t, i in zip(m.target_actions, m.target_to_source, strict=True):
                print(f"  {t} -> {m.source_actions[i]}")
            return 0
        with EpisodeProgress(f"{job.label or which} ({client.ns})", job.trials * job.episodes) as bar:
            result = client.run_job(exp.name, experiment_stage, job, progress=bar.advance)
        returns = [r[-1] for r in result["curves"]["returns"]]
        print(f"{job.label or which}: {job.trials} trials x {job.episodes} episodes on {job.domain} in "
              f"{result['learning_s']:.1f} s; last episode's return, mean over trials: "
              f"{sum(returns) / len(returns):.1f}")  # fmt: skip
        for name in result.get("case_bases", []):
            info = client.describe(name)
            print(f"case base {name}: {info.num_cases} cases ({info.construction}), kept by {client.ns}/casebase")
        return 0
    finally:
        client.destroy()
        rclpy.try_shutdown()


def casebase(action: str, *, ns: str, name: str = "", limit: int = 20, states: list[str] = (),
             projections: list[str] = (), similarity: str = "", threshold: float | None = None) -> int:  # fmt: skip
    """``l3 casebase describe|list|query``: one call to the case base under ``/ns``."""
    import numpy as np

    from l3_msgs.srv import DescribeCaseBase, ListCases, QueryCases

    base = _base(ns, "casebase")
    caller = _caller()
    try:
        described = caller.read(DescribeCaseBase, f"{base}/describe", DescribeCaseBase.Request(name=name)).case_bases
        if action == "describe":
            if not described:
                print(f"no case bases stored in {base}")
            for cb in described:
                print(f"{cb.name}: {cb.num_cases} cases, {cb.construction}, from {cb.source_domain}, "
                      f"state {list(cb.state_names)}, actions {list(cb.action_names)}")  # fmt: skip
            return 0
        if action == "list":
            r = caller.read(ListCases, f"{base}/list", ListCases.Request(name=name, limit=limit))
            print(f"{r.total} cases" + (f" (the first {len(r.cases)})" if len(r.cases) < r.total else ""))
            for c in r.cases:
                problem = ", ".join(f"{v:.6g}" for v in c.problem)
                print(f"P=({problem}) A={c.action_name} R={c.expected_return:.3f}")
            return 0
        if not states:
            raise UsageError("query needs at least one --state (comma-separated values)")
        problems = np.array([[float(v) for v in row.split(",")] for row in states])
        request = QueryCases.Request(
            name=name,
            dimension=problems.shape[1],
            problems=problems.ravel().tolist(),
            similarity=similarity,
            use_threshold=threshold is not None,  # (left out: the node's threshold parameter)
            threshold=0.0 if threshold is None else threshold,
        )
        if projections:
            rows = [[int(v) for v in p.split(",")] for p in projections]
            request.projection = [v for row in rows for v in row]
            request.projection_width = len(rows[0])
        r = caller.read(QueryCases, f"{base}/query", request)
        # the action names of the case base asked (by name, or the only one stored)
        names = list(described[0].action_names) if len(described) == 1 else None
        for k, index in enumerate(r.case_index):
            found = index >= 0
            action = (names[r.action[k]] if names else int(r.action[k])) if found else None
            print(json.dumps({"problem": problems[k].tolist(), "case": int(index), "action": action,
                              "expected_return": r.expected_return[k] if found else None, "score": r.score[k],
                              "projection": int(r.projection_index[k])}, ensure_ascii=False))  # fmt: skip
            if not found:
                print(f"  (no case of {name or 'the default case base'} passes the threshold for this state)")
        return 0
    finally:
        caller.destroy()


def mapper(action: str, *, ns: str, target_action: str = "") -> int:
    """``l3 mapper table|map ACTION``: one call to the mapper under ``/ns``."""
    from l3_msgs.srv import GetMappingTable, MapAction

    base = _base(ns, "mapper")
    caller = _caller()
    try:
        if action == "table":
            m = caller.read(GetMappingTable, f"{base}/get_table", GetMappingTable.Request()).mapping
            print(f"mapping {m.target_domain} -> {m.source_domain} ({m.iterations} iterations):")
            for t, s in zip(m.target_actions, m.target_to_source, strict=True):
                print(f"  {t} -> {m.source_actions[s]}")
            return 0
        if not target_action:
            raise UsageError("map needs a target action name, e.g. `l3 mapper map north`")
        r = caller.read(MapAction, f"{base}/map", MapAction.Request(target_action=target_action))
        print(f"{target_action} -> {r.source_action}")
        return 0
    finally:
        caller.destroy()


def params(config: str, out: Path | None) -> int:
    """``l3 params CONFIG``: the nodes' ROS parameter file of an experiment (``ros2 launch``)."""
    from l3_bringup.experiments.graph import node_parameters, params_file_text
    from l3_bringup.experiments.settings import checked_experiment, load_experiment

    name = Path(config).stem  # (a packaged name, or a file's)
    text = params_file_text(name, node_parameters(checked_experiment(load_experiment(config)).settings))
    if out is None:
        print(text, end="")
        return 0
    out.mkdir(parents=True, exist_ok=True)
    path = out / f"{name}.yaml"
    path.write_text(text)
    print(path)
    return 0


def nodes() -> int:
    """``l3 nodes``: how to start each node here and on a full ROS install."""
    from l3_bringup.experiments.graph import NODES

    def args(sub: str) -> str:  # the target simulator starts on the experiment's target domain
        return f"--ros-args -r __ns:=/l3/{sub}" + (" -p domain:=mountain_car_3d" if sub == "target" else "")

    print("Start the graph's nodes here (wheels venv; in each terminal `source tools/env.sh` first):")
    for package, exe, sub, node in NODES:
        print(f"  install/{package}/lib/{package}/{exe} {args(sub)}   # /l3/{sub}/{node}")
    print("On a full ROS 2 Jazzy install:")
    for package, exe, sub, _ in NODES:
        print(f"  ros2 run {package} {exe} {args(sub)}")
    print("  ros2 launch l3_bringup l3.launch.py experiment:=mountain_car   # the whole graph under /l3")
    print("Then: l3 stage source | l3 stage mapping | l3 casebase query ... | l3 stage target (docs/walkthrough.md)")
    return 0
