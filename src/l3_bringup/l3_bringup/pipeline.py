"""Run an experiment (the three L3 stages and the target learners) and write its run folder.

The stages are executed by a backend: ``inprocess`` (cores called directly, parallel
processes) or ``graph`` (the ROS 2 nodes as processes, see ``l3_bringup.graph``). Both
return the same ``RunOutputs``; ``write_run`` turns them into the run folder::

    runs/<time>-<experiment>/
        config.yaml      resolved settings (every paper-vs-code choice included)
        metrics.json     per algorithm: jumpstart, asymptotic_performance, total_reward,
                         transfer_ratio, time_to_threshold; the mapping; stage timings
        curves.npz       per-trial episode returns of every learner (and of the source), and
                         |T| per episode of every learner against the baseline (``t/<label>``)
        bag/             (in-process runs) every learner's episodes as episode_stats (MCAP)
        casebase.sqlite  the case bases built in stage 1
        report.md        the tables, beside the paper's numbers
        plots/*.png      learning curves (Fig. 2 style) and |T| curves (Fig. 4 style)
"""

from __future__ import annotations

import json
import subprocess
import time
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import yaml

from l3_bringup import plots
from l3_bringup.experiment import Experiment
from l3_bringup.metrics import PAPER_TABLE2, format_table2, t_curves, transfer_metrics
from l3_casebase.core import CaseStore

RUNS_DIR = Path("runs")


@dataclass
class RunOutputs:
    source_returns: np.ndarray
    case_bases: dict  # construction -> CaseBase (or None when only described)
    mapping: dict[str, str]  # target action -> source action
    target_returns: dict[str, np.ndarray]
    timings: dict[str, float] = field(default_factory=dict)
    inprocess_curves: dict = field(default_factory=dict)  # label -> LearningCurves of in-process learners
    target_steps: dict[str, np.ndarray] = field(default_factory=dict)  # label -> steps per episode
    value_transfer: dict = field(default_factory=dict)  # the value-transfer baselines' mappings
    case_base_of: dict[str, str] = field(default_factory=dict)  # label -> case base its cases came from


CURVES = ("return", "goals")


def performance(exp: Experiment, returns: dict[str, np.ndarray], steps: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Per learner the per-episode figure the metrics and plots read (``metrics.curve``).

    ``return`` (default): the episode's return. ``goals``: how many steps of the episode
    reached the goal, (return + steps) / 2 for a reward of +1 at the goal and -1 elsewhere (the
    humanoid's, Fig. 8's y axis).
    """
    curve = exp.settings.get("metrics", {}).get("curve", "return")
    if curve not in CURVES:
        raise ValueError(f"unknown metrics.curve {curve!r}; expected one of {CURVES}")
    if curve == "return":
        return returns
    return {k: (v + steps[k]) / 2.0 for k, v in returns.items()}


def new_run_dir(experiment: str, root: Path = RUNS_DIR) -> Path:
    stamp = datetime.now(UTC).strftime("%Y%m%d-%H%M%S")
    path = root / f"{stamp}-{experiment}"
    k = 1
    while path.exists():
        path = root / f"{stamp}-{experiment}-{k}"
        k += 1
    path.mkdir(parents=True)
    return path


def git_commit() -> str:
    try:
        return subprocess.run(
            ["git", "rev-parse", "HEAD"], capture_output=True, text=True, check=True, cwd=Path(__file__).parent
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def run_inprocess(exp: Experiment, *, workers: int | None = None, progress: bool = True) -> RunOutputs:
    from l3_bringup import inprocess

    s = exp.settings
    timings = {}
    t0 = time.perf_counter()
    source = inprocess.run_source(
        exp.source_job(exp.constructions()), s["source"]["domain"], progress=progress, workers=workers
    )
    timings["source_learning_and_case_acquisition_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    mapping = inprocess.run_mapping(
        s["mapping"],
        s["source"]["domain"],
        s["target"]["domain"],
        int(s["seed"]) + 2,
        s["source"].get("domain_options"),
        s["target"].get("domain_options"),
    )
    timings["mapping_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    transfers, record = _value_baselines(exp, source, mapping.target_to_source)
    jobs = [exp.target_job(label, transfers) for label in exp.labels]
    curves = inprocess.run_targets(
        jobs, source.case_bases, mapping.target_to_source, workers=workers, progress=progress, timings=timings
    )
    timings["target_learning_s"] = time.perf_counter() - t0
    return RunOutputs(
        source.curves.returns,
        source.case_bases,
        mapping.table(),
        {k: v.returns for k, v in curves.items()},
        timings,
        curves,
        {k: v.steps for k, v in curves.items()},
        record,
        _case_bases_of(jobs),
    )


def _case_bases_of(jobs: list) -> dict[str, str]:
    """Per CB-HARL job's label, the case base it retrieved from."""
    return {job.label: job.heuristic.case_base for job in jobs if job.heuristic.type == "cases"}


def _value_baselines(exp: Experiment, source, target_to_source) -> tuple[dict | None, dict]:
    """The value-transfer learners' ``transfer`` settings and their record (none: ``None, {}``);
    ``source``: an in-process ``SourceOutput`` (its weights), or None when the source ran
    elsewhere."""
    if not exp.value_baselines():
        return None, {}
    if source is None:
        raise ValueError(f"{exp.value_baselines()} transfer the source's values: run the source stage in "
                         "process (source.backend: inprocess)")  # fmt: skip
    from l3_bringup.value_baselines import baseline_transfers

    return baseline_transfers(exp.settings, exp.source_job(exp.constructions()), source.weights,
                              np.asarray(target_to_source))  # fmt: skip


def experiment_metrics(exp: Experiment, target_returns: dict[str, np.ndarray]) -> dict[str, dict]:
    """The paper's metrics of each target learner (of its ``performance`` curves), with the
    experiment's metric settings; each entry names the curve it was computed on."""
    m = exp.settings.get("metrics", {})
    out = transfer_metrics(
        target_returns,
        exp.baseline,
        asymptote_window=int(m.get("asymptote_window", 100)),
        smoothing_window=int(m.get("smoothing_window", 25)),
        thresholds=[float(t) for t in m.get("thresholds", [])],
        significance_window=int(m.get("significance_window", 25)),
        confidence=float(m.get("confidence", 0.99)),
    )
    for entry in out.values():
        entry["curve"] = m.get("curve", "return")
    return out


def write_run(exp: Experiment, outputs: RunOutputs, run_dir: Path, *, backend: str) -> dict:
    s = exp.settings
    m = s.get("metrics", {})
    perf = performance(exp, outputs.target_returns, outputs.target_steps)
    metrics = experiment_metrics(exp, perf)
    doc = {
        **metrics,  # one key per algorithm, as printed
        "mapping": outputs.mapping,
        **({"value_transfer": outputs.value_transfer} if outputs.value_transfer else {}),
        "run": {
            "experiment": exp.name,
            "backend": backend,
            "git_commit": git_commit(),
            "algorithms": list(metrics),
            "source": {
                "domain": s["source"]["domain"],
                "final_mean_return": float(outputs.source_returns[:, -1].mean()),
            },
            "timings_s": outputs.timings,
        },
    }
    (run_dir / "config.yaml").write_text(yaml.safe_dump(s, sort_keys=False, allow_unicode=True))
    (run_dir / "metrics.json").write_text(json.dumps(doc, indent=1, ensure_ascii=False))
    t_abs = t_curves(perf, exp.baseline, float(m.get("confidence", 0.99)))
    curve = m.get("curve", "return")
    np.savez_compressed(
        run_dir / "curves.npz",
        source=outputs.source_returns,
        **{f"target/{k}": v for k, v in outputs.target_returns.items()},
        **({f"{curve}/{k}": v for k, v in perf.items()} if curve != "return" else {}),
        **{f"t/{k}": v for k, v in t_abs.items()},
    )
    if backend == "inprocess" and outputs.inprocess_curves:
        write_bag(exp, outputs, run_dir / "bag")
    store = CaseStore(run_dir / "casebase.sqlite")
    for cb in outputs.case_bases.values():
        if cb is not None:
            store.save(cb, overwrite=True)
    store.close()
    window = int(m.get("smoothing_window", 25))
    plots.learning_curves(
        perf,
        run_dir / "plots" / "learning_curves.png",
        window=window,
        title=f"{exp.name}: target learning ({backend})",
        ylabel=None if curve == "return" else f"{curve} per episode ({window}-episode mean)",
    )
    plots.learning_curves(
        {"source": outputs.source_returns},
        run_dir / "plots" / "source_curve.png",
        window=window,
        title=f"{s['source']['domain']}: source learning",
    )
    if len(perf) > 1:
        reference = next((k for k in perf if k.startswith("L3")), exp.baseline)
        plots.t_curves(perf, reference, run_dir / "plots" / "t_test.png")
    table = format_table2(metrics, PAPER_TABLE2)
    doc["run"]["table"] = table
    mapping_lines = "\n".join(f"| {t} | {src} |" for t, src in outputs.mapping.items())
    (run_dir / "report.md").write_text(
        f"# {exp.name} ({backend})\n\n```\n{table}\n```\n\n## Action mapping\n\n| target | source |\n|---|---|\n"
        f"{mapping_lines}\n\n## Timings (s)\n\n"
        + "\n".join(f"- {k}: {v:.2f}" for k, v in outputs.timings.items())
        + "\n"
    )
    return doc


def write_bag(exp: Experiment, outputs: RunOutputs, path: Path) -> Path:
    """An in-process run's learners as ``episode_stats`` in a bag, as a graph run records them."""
    from l3_bringup.bags import write_case_usage, write_curves
    from l3_bringup.recorder import BagWriter, run_metadata

    bag = BagWriter(path, run_metadata(yaml.safe_dump(exp.settings, sort_keys=False, allow_unicode=True)))
    try:
        stamp = time.time_ns()
        for label, curves in outputs.inprocess_curves.items():
            episodes = write_curves(bag, "/inprocess/agent/episode_stats", exp.name, label, curves, stamp)
            if curves.cases is not None:
                write_case_usage(bag, "/inprocess/agent/case_usage", exp.name, label, outputs.case_base_of[label],
                                 curves.cases, stamp + episodes)  # fmt: skip
    finally:
        bag.close()
    return path


def algorithm_metrics(doc: dict) -> dict[str, dict]:
    """The per-algorithm entries of a metrics.json document."""
    return {label: doc[label] for label in doc["run"]["algorithms"]}


def run_graph(exp: Experiment, client, *, workers: int | None = None, progress: bool = True) -> RunOutputs:
    """The stages through the node graph (``client``: a connected ``GraphClient``).

    Target learners whose settings say ``backend: inprocess`` run on the cores instead
    (the graph == batch test shows both give identical episodes; the graph's per-tick cost
    makes long no-transfer baselines slow there); so does the source stage with
    ``source.backend: inprocess`` (the Acrobot's first episodes run to the 20 000-step cap),
    whose case bases are then inserted into the case-base node for the graph's learners.
    """
    from l3_bringup import inprocess
    from l3_bringup.graph import curves_of
    from l3_bringup.progress import EpisodeProgress

    s = exp.settings
    timings = {}
    t0 = time.perf_counter()
    job = exp.source_job(exp.constructions())
    local_source = None
    if s["source"].get("backend") == "inprocess":
        local_source = inprocess.run_source(job, s["source"]["domain"], progress=progress, workers=workers)
        for cb in local_source.case_bases.values():
            client.insert_case_base(cb)
        source_returns = local_source.curves.returns
    else:
        with EpisodeProgress(f"source {job.domain} (graph)", job.trials * job.episodes, enabled=progress) as bar:
            source_returns = curves_of(client.run_job(exp.name, "source", job, progress=bar.advance)).returns
    case_bases = {b.construction: client.case_base(b.name) for b in job.build_cases}
    timings["source_learning_and_case_acquisition_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    mapping_msg = client.learn_mapping(s["mapping"], s["source"]["domain"], s["target"]["domain"], int(s["seed"]) + 2)
    mapping = {
        t: mapping_msg.source_actions[i]
        for t, i in zip(mapping_msg.target_actions, mapping_msg.target_to_source, strict=True)
    }
    timings["mapping_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    transfers, record = _value_baselines(exp, local_source, mapping_msg.target_to_source)
    returns, steps, local_curves = {}, {}, {}
    local = [label for label in exp.labels if (s["algorithms"][label] or {}).get("backend") == "inprocess"]
    if local:
        jobs = [exp.target_job(label, transfers) for label in local]
        for label, curves in inprocess.run_targets(
            jobs, case_bases, np.asarray(mapping_msg.target_to_source), workers=workers, progress=progress
        ).items():
            returns[label] = curves.returns
            steps[label] = curves.steps
            local_curves[label] = curves
    for label in exp.labels:
        if label in local:
            continue
        job = exp.target_job(label, transfers)
        with EpisodeProgress(f"{label} (graph)", job.trials * job.episodes, enabled=progress) as bar:
            remote = curves_of(client.run_job(exp.name, "target", job, progress=bar.advance))
            returns[label], steps[label] = remote.returns, remote.steps
    timings["target_learning_s"] = time.perf_counter() - t0
    return RunOutputs(
        source_returns,
        case_bases,
        mapping,
        {k: returns[k] for k in exp.labels},
        timings,
        local_curves,
        {k: steps[k] for k in exp.labels},
        record,
    )
