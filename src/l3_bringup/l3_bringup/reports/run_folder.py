"""A run's folder: what ``l3 run`` and every reproduction command write::

runs/<time>-<experiment>/
    config.yaml      resolved settings (every paper-vs-code choice included)
    metrics.json     per algorithm: jumpstart, asymptotic_performance, total_reward,
                     transfer_ratio, time_to_threshold; the mapping; stage timings; the
                     commit, library versions and machine (``run``)
    curves.npz       per-trial episode returns of every learner (and of the source), and
                     |T| per episode of every learner against the baseline (``t/<label>``)
    bag/             (in-process and Ray runs) every learner's episodes as episode_stats (MCAP)
    shards/          (Ray runs) every finished shard, for ``--resume`` (``experiments.shards``)
    casebase.sqlite  the case bases built in stage 1
    report.md        the tables, beside the paper's numbers
    plots/*.png      learning curves (Fig. 2 style) and |T| curves (Fig. 4 style)
"""

from __future__ import annotations

import json
import time
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import yaml

from l3_bringup.experiments.errors import UsageError
from l3_bringup.experiments.outputs import RunOutputs
from l3_bringup.experiments.settings import Experiment
from l3_bringup.provenance import run_metadata, run_record
from l3_bringup.reports import plots
from l3_bringup.reports.metrics import PAPER_TABLE2, format_table2, t_curves, transfer_metrics
from l3_casebase.core import CaseStore

RUNS_DIR = Path("runs")
CURVES = ("return", "goals")


def performance(exp: Experiment, returns: dict[str, np.ndarray], steps: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Per learner the per-episode figure the metrics and plots read (``metrics.curve``).

    ``return`` (default): the episode's return. ``goals``: how many steps of the episode
    reached the goal, (return + steps) / 2 for a reward of +1 at the goal and -1 elsewhere (the
    humanoid's, Fig. 8's y axis).
    """
    curve = exp.settings.get("metrics", {}).get("curve", "return")
    if curve not in CURVES:
        raise UsageError(f"unknown metrics.curve {curve!r}; expected one of {CURVES}")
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


def start_run_dir(exp: Experiment, name: str, root: Path = RUNS_DIR, resume: Path | None = None) -> Path:
    """A new run folder named ``name`` with ``exp``'s settings in ``config.yaml`` from the start;
    or, with ``resume``, that run folder, which must have been started with the same settings."""
    if resume is None:
        path = new_run_dir(name, root)
        (path / "config.yaml").write_text(yaml.safe_dump(exp.settings, sort_keys=False, allow_unicode=True))
        return path
    resume = Path(resume)
    stored = resume / "config.yaml"
    if not stored.is_file():
        raise FileNotFoundError(f"{resume} is not a run folder (it has no config.yaml)")
    before = yaml.safe_load(stored.read_text())
    now = yaml.safe_load(yaml.safe_dump(exp.settings, allow_unicode=True))
    if before != now:
        keys = ", ".join(_differences(before, now)[:5])
        raise UsageError(f"{resume} was started with other settings (they differ at {keys}): resume it with the "
                         "same command and options")  # fmt: skip
    return resume


def _differences(a, b, prefix: str = "") -> list[str]:
    """The dotted keys at which two settings trees differ."""
    if isinstance(a, dict) and isinstance(b, dict):
        return [d for k in dict.fromkeys([*a, *b]) for d in _differences(a.get(k), b.get(k), f"{prefix}{k}.")]
    return [] if a == b else [prefix.rstrip(".") or "(the whole file)"]


def experiment_metrics(exp: Experiment, target_returns: dict[str, np.ndarray]) -> dict[str, dict]:
    """The paper's metrics of each target learner (of its ``performance`` curves), with the
    experiment's metric settings, against its ``baseline`` (None: no metrics against one);
    each entry names the curve it was computed on."""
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
        **({"state_mapping": outputs.state_mapping} if outputs.state_mapping else {}),
        "run": {
            "experiment": exp.name,
            "backend": backend,
            **run_record(),
            "algorithms": list(metrics),
            "baseline": exp.baseline,
            "source": {
                "domain": s["source"]["domain"],
                "final_mean_return": float(outputs.source_returns[:, -1].mean()),
            },
            "timings_s": outputs.timings,
            **({"execution": outputs.execution} if outputs.execution else {}),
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
    if backend in ("inprocess", "ray") and outputs.inprocess_curves:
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
    reference = next((k for k in perf if k.startswith("L3")), exp.baseline)
    if len(perf) > 1 and reference is not None:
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
    from l3_bringup.recording.bags import write_case_usage, write_curves
    from l3_bringup.recording.recorder import BagWriter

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
