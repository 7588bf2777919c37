"""``l3 reproduce ...``: the paper's mountain-car tables and figures, in-process at full size.

Each command prints progress, then its table beside the paper's, and as its last line the
run folder (which holds ``metrics.json``, ``curves.npz``, ``report.md`` and ``plots/``).
"""

from __future__ import annotations

import json
import time

import numpy as np

from l3_bringup import plots
from l3_bringup.experiment import Experiment, load_experiment
from l3_bringup.inprocess import run_mapping
from l3_bringup.metrics import PAPER_TABLE2, format_table2
from l3_bringup.pipeline import algorithm_metrics, new_run_dir, run_inprocess, write_run

PAPER_TABLE1 = {"neutral": "neutral", "north": "right", "east": "right", "south": "left", "west": "left"}


def table1(config: str = "mountain_car", seeds: int = 10, overrides: dict | None = None) -> str:
    """Learn the mapping with ``seeds`` seeds; count how many reproduce Table 1."""
    exp = Experiment(load_experiment(config, overrides))
    s = exp.settings
    run_dir = new_run_dir(f"{exp.name}-table1")
    per_seed, times = {}, []
    for k in range(seeds):
        t0 = time.perf_counter()
        mapping = run_mapping(
            s["mapping"],
            s["source"]["domain"],
            s["target"]["domain"],
            int(s["seed"]) + k,
            s["source"].get("domain_options"),
            s["target"].get("domain_options"),
        )
        times.append(time.perf_counter() - t0)
        per_seed[str(int(s["seed"]) + k)] = mapping.table()
        print(f"seed {int(s['seed']) + k}: {mapping.table()}  ({times[-1]:.3f} s)", flush=True)
    hits = sum(table == PAPER_TABLE1 for table in per_seed.values())
    doc = {
        "mapping": per_seed,
        "reproduces_table1": hits,
        "seeds": seeds,
        "paper_table1": PAPER_TABLE1,
        "mapping_time_s": {"mean": float(np.mean(times)), "std": float(np.std(times))},
        "settings": s["mapping"],
    }
    (run_dir / "metrics.json").write_text(json.dumps(doc, indent=1))
    print("\n3D action  -> 2D action (paper)   | ours (share of seeds)")
    for target, source in PAPER_TABLE1.items():
        share = sum(t[target] == source for t in per_seed.values()) / seeds
        print(f"  {target:8s} -> {source:8s}          | {share:.0%}")
    print(f"Table 1 reproduced for {hits} of {seeds} seeds")
    return str(run_dir)


def _run(config: str, overrides: dict | None, suffix: str, workers: int | None, algorithms: dict | None = None):
    settings = load_experiment(config, overrides)
    if algorithms is not None:
        settings["algorithms"] = algorithms
    exp = Experiment(settings)
    run_dir = new_run_dir(f"{exp.name}-{suffix}")
    outputs = run_inprocess(exp, workers=workers)
    doc = write_run(exp, outputs, run_dir, backend="inprocess")
    return exp, outputs, doc, run_dir


def table2(config: str = "mountain_car", overrides: dict | None = None, workers: int | None = None) -> str:
    """Tables 2 and 3: SARSA(λ), HA-SARSA(λ), L3-SARSA(λ) at full size."""
    _, outputs, doc, run_dir = _run(config, overrides, "table2", workers)
    print(format_table2(algorithm_metrics(doc), PAPER_TABLE2))
    print(f"timings: {json.dumps({k: round(v, 2) for k, v in outputs.timings.items()})}")
    return str(run_dir)


def _case_base_figure(
    name: str, constructions: list[str], title: str, config: str, overrides: dict | None, workers: int | None
) -> str:
    """SARSA(λ) and L3-SARSA(λ) with each named case-base construction (Figs. 5, 6)."""
    algorithms = {"SARSA(λ)": {"heuristic": {"type": "none"}}}
    for c in constructions:
        algorithms[f"L3-SARSA(λ) {c}"] = {"heuristic": {"type": "cases"}, "case_base": {"construction": c}}
    _, outputs, doc, run_dir = _run(config, overrides, name, workers, algorithms)
    plots.learning_curves(outputs.target_returns, run_dir / "plots" / f"{name}.png", error_bars=False, title=title)
    print(format_table2(algorithm_metrics(doc)))
    return str(run_dir)


def fig5(config: str = "mountain_car", overrides: dict | None = None, workers: int | None = None) -> str:
    """Fig. 5: L3-SARSA(λ) with the argmax, non-worst and best-Q case bases."""
    return _case_base_figure(
        "fig5",
        ["argmax", "non_worst", "best_q"],
        "Fig. 5: L3-SARSA(λ) with different case bases",
        config,
        overrides,
        workers,
    )


def fig6(config: str = "mountain_car", overrides: dict | None = None, workers: int | None = None) -> str:
    """Fig. 6: negative transfer with the argmin case base."""
    return _case_base_figure(
        "fig6", ["argmin"], "Fig. 6: negative transfer (argmin case base)", config, overrides, workers
    )


# Table 4: seconds per trial (one core, the authors' 2.66 GHz Xeon VM), mean ± std
PAPER_TABLE4 = {
    "SARSA(λ)": "18.2 ± 0.8",
    "HA-SARSA(λ)": "15.7 ± 1.5",
    "L3-SARSA(λ)": "9.29 ± 0.08",
    "case acquisition": "0.11 ± 0.003",
    "mapping": "0.03 ± 0.0005",
}


def table4(config: str = "mountain_car", overrides: dict | None = None, workers: int | None = None) -> str:
    """Table 4: stage timings of the Table-2 experiment beside the paper's (per trial, one core).

    Our learners run their trials on ``workers`` threads (default: all cores), so the per-trial
    figure is wall time x threads / trials: core-seconds per trial, the paper's unit.
    """
    import os

    exp, outputs, _, run_dir = _run(config, overrides, "table4", workers)
    t, trials = outputs.timings, int(exp.settings["trials"])
    threads = min(workers or os.cpu_count() or 1, trials)
    rows = [(label, t[f"target_learning_s/{label}"]) for label in exp.labels]
    rows += [("case acquisition", t["source_learning_and_case_acquisition_s"]), ("mapping", t["mapping_s"])]
    lines = ["| stage | our wall s (all trials) | our core-s per trial | paper s per trial |", "|---|---|---|---|"]
    table = {}
    for label, wall in rows:
        per_trial = wall * threads / trials if label != "mapping" else wall
        table[label] = {"wall_s": wall, "core_s_per_trial": per_trial, "paper": PAPER_TABLE4.get(label, "")}
        lines.append(f"| {label} | {wall:.2f} | {per_trial:.3f} | {PAPER_TABLE4.get(label, '–')} |")
    note = (
        f"\n{trials} trials on {threads} threads; case acquisition here includes learning the 2D source "
        "task (the paper times only the acquisition); the mapping is one learn (not per trial)."
    )
    text = "\n".join(lines) + note
    (run_dir / "table4.md").write_text(text + "\n")
    (run_dir / "table4.json").write_text(json.dumps(table, indent=1, ensure_ascii=False))
    print(text)
    return str(run_dir)


def table3(config: str = "mountain_car", overrides: dict | None = None, workers: int | None = None) -> str:
    """Table 3 (time to threshold) comes from the Table-2 run: its table has the ToT columns."""
    return table2(config, overrides, workers)


def fig2(config: str = "mountain_car", overrides: dict | None = None, workers: int | None = None) -> str:
    """Fig. 2 (learning curves, error bars every 25 episodes) and Fig. 4 (|T| per episode)
    are plots of the Table-2 run: ``plots/learning_curves.png`` and ``plots/t_test.png``."""
    run_dir = table2(config, overrides, workers)
    print(f"Fig. 2: {run_dir}/plots/learning_curves.png\nFig. 4: {run_dir}/plots/t_test.png")
    return run_dir


def fig7(config: str = "mountain_car", overrides: dict | None = None, workers: int | None = None) -> str:
    """Fig. 7: negative transfer (argmin cases) undone by (a) an eta decay, (b) a xi decay,
    (c) a heuristic cutoff episode; beside SARSA(λ) and argmin with fixed eta and xi."""
    argmin = {"heuristic": {"type": "cases"}, "case_base": {"construction": "argmin"}}
    fixed = {"xi_decay": 1.0, "eta_decay": 1.0, "kill_switch_bad_episodes": None}
    algorithms = {
        "SARSA(λ)": {"heuristic": {"type": "none"}},
        "L3 argmin, fixed η ξ": {**argmin, "schedule": fixed},
        "L3 argmin, η decay 0.99 (a)": {**argmin, "schedule": {**fixed, "eta_decay": 0.99}},
        "L3 argmin, ξ decay 0.99 (b)": {**argmin, "schedule": {**fixed, "xi_decay": 0.99}},
        "L3 argmin, cutoff 100 (c)": {**argmin, "schedule": {**fixed, "cutoff_episode": 100}},
    }
    _, outputs, doc, run_dir = _run(config, overrides, "fig7", workers, algorithms)
    plots.learning_curves(outputs.target_returns, run_dir / "plots" / "fig7.png", error_bars=False,
                          title="Fig. 7: negative transfer with η decay, ξ decay and cutoff")  # fmt: skip
    print(format_table2(algorithm_metrics(doc)))
    return str(run_dir)


COMMANDS = {
    "table1": table1,
    "table2": table2,
    "table3": table3,
    "table4": table4,
    "fig2": fig2,
    "fig4": fig2,
    "fig5": fig5,
    "fig6": fig6,
    "fig7": fig7,
}
