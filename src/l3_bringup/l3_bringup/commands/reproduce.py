"""``l3 reproduce ...``: the paper's tables and figures at full size, in this process or where
``place`` says (``stages.Placement``: the workers here, or shards on a Ray cluster).

Experiment 1 (mountain car): table1-table4, fig2, fig4-fig7, and ``trust`` (the heuristic
schedules with good and misleading case bases). Experiment 2 (Acrobot ->
humanoid, ``humanoid.yaml``): table5, fig8 (= fig9, fig11: the same run's plots), fig10; each
takes ``quick`` (``HUMANOID_QUICK``, a smaller size for a first look). Each command prints
progress, then its table beside the paper's, and as its last line the run folder (which holds
``metrics.json``, ``curves.npz``, ``report.md`` and ``plots/``).
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from l3_bringup.experiments.inprocess import run_mapping
from l3_bringup.experiments.outputs import learned_state_mapping
from l3_bringup.experiments.settings import Experiment, checked_experiment, deep_merge, load_experiment
from l3_bringup.experiments.stages import HERE, Placement, run_experiment
from l3_bringup.provenance import run_record
from l3_bringup.reports import plots
from l3_bringup.reports.metrics import PAPER_TABLE2, compare, format_table2
from l3_bringup.reports.run_folder import algorithm_metrics, new_run_dir, performance, start_run_dir, write_run
from l3_sim.core.humanoid import ACTION_NAMES, STATE_NAMES

PAPER_TABLE1 = {"neutral": "neutral", "north": "right", "east": "right", "south": "left", "west": "left"}


def table1(config: str = "mountain_car", seeds: int = 10, overrides: dict | None = None,
           place: Placement = HERE) -> str:  # fmt: skip
    """Learn the mapping with ``seeds`` seeds; count how many reproduce Table 1."""
    return _mapping_table(config, seeds, overrides, "table1", PAPER_TABLE1, place.runs_dir)


# Table 5: the humanoid actions the Acrobot's torques map to (the others are not in the table)
PAPER_TABLE5 = {"hip+": "torque+", "hip-": "torque-", "none": "torque0"}


def table5(config: str = "humanoid", seeds: int = 10, overrides: dict | None = None, place: Placement = HERE) -> str:
    """Learn the Acrobot -> humanoid mapping with ``seeds`` seeds; count how many give Table 5."""
    return _mapping_table(config, seeds, overrides, "table5", PAPER_TABLE5, place.runs_dir)


def _mapping_table(config: str, seeds: int, overrides: dict | None, name: str, paper: dict[str, str],
                   runs_dir: Path) -> str:  # fmt: skip
    """Learn the experiment's mapping with ``seeds`` seeds; count those whose table holds ``paper``."""
    exp = checked_experiment(load_experiment(config, overrides))
    s = exp.settings
    run_dir = new_run_dir(f"{exp.name}-{name}", runs_dir)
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
    hits = sum(all(table[t] == a for t, a in paper.items()) for table in per_seed.values())
    doc = {
        "mapping": per_seed,
        f"reproduces_{name}": hits,
        "seeds": seeds,
        f"paper_{name}": paper,
        "mapping_time_s": {"mean": float(np.mean(times)), "std": float(np.std(times))},
        "settings": s["mapping"],
        "run": run_record(),
    }
    (run_dir / "metrics.json").write_text(json.dumps(doc, indent=1))
    print("\ntarget action -> source action (paper) | ours (share of seeds)")
    for target, source in paper.items():
        share = sum(t[target] == source for t in per_seed.values()) / seeds
        print(f"  {target:8s} -> {source:8s}             | {share:.0%}")
    print(f"{name.capitalize()} reproduced for {hits} of {seeds} seeds")
    return str(run_dir)


def state_mapping(config: str = "mountain_car", seeds: int = 10, overrides: dict | None = None,
                  place: Placement = HERE) -> str:  # fmt: skip
    """The state mapping learned by regression scoring (``outputs.state_mapping_of``) with
    ``seeds`` seeds (``state_mapping.seed`` from the experiment's + 3 on): per seed the
    projections and each target action's projection, and how many seeds give the experiment's
    hand mapping (``target.projections`` and ``action_projection``; the same variables per
    action, whatever order the projections come in). Writes ``metrics.json`` and
    ``state_mapping.md``."""
    from l3_bringup.experiments.outputs import state_mapping_of

    exp = checked_experiment(load_experiment(config, overrides))
    s, run_dir = exp.settings, new_run_dir(f"{exp.name}-state-mapping", place.runs_dir)
    first = int((s.get("state_mapping") or {}).get("seed", int(s["seed"]) + 3))
    per_seed, rows, hand = {}, [], None
    for seed in range(first, first + seeds):
        t0 = time.perf_counter()
        learned = state_mapping_of(Experiment(deep_merge(s, {"state_mapping": {"seed": seed}})))
        actions = len(learned["target_action_names"])
        hand = _action_variables(s["target"].get("projections"), s["target"].get("action_projection"), actions)
        mine = _action_variables(learned["projections"], learned["action_projection"], actions)
        names = learned["target_state_names"]
        read = {a: "–" if v is None else "(" + ", ".join(names[i] for i in v) + ")"
                for a, v in zip(learned["target_action_names"], mine, strict=True)}  # fmt: skip
        per_seed[str(seed)] = {**learned, "hand_mapping": mine == hand, "seconds": time.perf_counter() - t0}
        rows.append(f"| {seed} | " + " | ".join(read.values()) + f" | {'yes' if mine == hand else 'no'} |")
        print(f"seed {seed}: {read} ({per_seed[str(seed)]['seconds']:.1f} s)", flush=True)
    hits = sum(v["hand_mapping"] for v in per_seed.values())
    head = "| seed | " + " | ".join(learned["target_action_names"]) + " | the hand mapping |"
    table = "\n".join([head, "|---" * (len(learned["target_action_names"]) + 2) + "|", *rows])
    doc = {"state_mapping": per_seed, "hand_mapping_seeds": hits, "seeds": seeds, "run": run_record(),
           "table_md": "state_mapping.md"}  # fmt: skip
    (run_dir / "metrics.json").write_text(json.dumps(doc, indent=1, ensure_ascii=False))
    text = (f"The cases each target action takes are read on (its projection's variables), per seed; "
            f"{learned['target_transitions']} target transitions each.\n\n{table}\n\n"
            f"The hand mapping of `{config}` for {hits} of {seeds} seeds.\n")  # fmt: skip
    (run_dir / "state_mapping.md").write_text(text)
    print(text)
    return str(run_dir)


def _action_variables(projections, action_projection, num_actions: int) -> list[tuple[int, ...] | None] | None:
    """Per target action, the target variables its cases are read on (None: it takes none);
    no action projection with one projection: every action takes its cases; None when that
    cannot be said (no projections, or several without an action projection)."""
    if projections is None or (action_projection is None and len(projections) != 1):
        return None
    if action_projection is None:
        action_projection = [0] * num_actions
    return [None if j < 0 else tuple(projections[j]) for j in action_projection]


# Experiment 2 at a size for a first look (README gives its time): 10 trials, 20 episodes of 60 s
HUMANOID_QUICK = {"trials": 10, "source": {"episodes": 3000},
                  "target": {"episodes": 20, "domain_options": {"episode_s": 60.0}}}  # fmt: skip
# Fig. 8's comparisons (Fig. 9's |T|): (learner, against, the paper's "statistically distinct up
# to" episode, Sec. 5.2: L3-Q against Q-learning 350, against HAQL 50; None: not in the paper)
FIG8_PAIRS = (
    ("L3-Q", "Q-learning", 350),
    ("L3-Q", "HAQL", 50),
    ("HAQL", "Q-learning", None),
    ("L3-Q [torso pitch]", "Q-learning", None),
    ("L3-Q [torso pitch]", "L3-Q", None),
    ("HAQL [hip joint]", "Q-learning", None),
    ("HAQL [hip joint]", "HAQL", None),
)


def _humanoid_overrides(overrides: dict | None, quick: bool) -> dict:
    return deep_merge(HUMANOID_QUICK, overrides or {}) if quick else dict(overrides or {})


def _goals_table(doc: dict) -> str:
    baseline = doc["run"].get("baseline") or "the baseline"
    rows = [f"| learner | first-episode goals | jumpstart (over {baseline}'s first episode) | last-window goals | "
            "total goals | transfer ratio |", "|---|---|---|---|---|---|"]  # fmt: skip
    for label in doc["run"]["algorithms"]:
        m = doc[label]
        jump = "–" if m["jumpstart"] is None else f"{m['jumpstart']:+.1f}"
        ratio = "–" if m["transfer_ratio"] is None else f"{m['transfer_ratio']:.2f}"
        rows.append(f"| {label} | {m['first_episode']:.1f} | {jump} | {m['asymptotic_performance']:.1f} ± "
                    f"{m['asymptotic_performance_std']:.1f} | {m['total_reward']:.0f} | {ratio} |")  # fmt: skip
    return "\n".join(rows)


def fig8(config: str = "humanoid", overrides: dict | None = None, place: Placement = HERE,
         quick: bool = False) -> str:  # fmt: skip
    """Fig. 8 (goals per episode of Q-learning, HAQL, L3-Q and the named variants, error bars)
    and Fig. 9 (|T| of L3-Q against each, 99 % line): ``plots/learning_curves.png``,
    ``plots/t_test.png``; ``fig8.md`` and ``metrics.json["comparisons"]``: per pair of
    ``FIG8_PAIRS`` how long they differ and who is ahead."""
    exp, outputs, doc, run_dir = _run(config, _humanoid_overrides(overrides, quick), "fig8", place)
    goals = performance(exp, outputs.target_returns, outputs.target_steps)
    print(_goals_table(doc))
    lines = _comparisons(exp, goals, FIG8_PAIRS, doc)
    print("\n".join(lines))
    (run_dir / "metrics.json").write_text(json.dumps(doc, indent=1, ensure_ascii=False))
    (run_dir / "fig8.md").write_text(_goals_table(doc) + "\n\n" + "\n".join(lines) + "\n")
    frames = robot_frames(exp.settings["target"].get("domain_options"), run_dir / "plots" / "robot.png")
    print(f"Fig. 8: {run_dir}/plots/learning_curves.png\nFig. 9: {run_dir}/plots/t_test.png\nrobot: {frames}")
    return str(run_dir)


def _comparisons(exp: Experiment, curves: dict[str, np.ndarray], pairs, doc: dict) -> list[str]:
    """``metrics.compare`` of each (learner, other, paper's episode) pair present in ``curves``,
    stored in ``doc["comparisons"]``; one line each."""
    m = exp.settings["metrics"]
    confidence, window = float(m.get("confidence", 0.99)), int(m.get("significance_window", 25))
    doc["comparisons"], lines = [], []
    for label, other, paper in pairs:
        if label not in curves or other not in curves:
            continue
        c = compare(curves[label], curves[other], confidence, window)
        doc["comparisons"].append({"learner": label, "against": other, **c, "paper_until": paper})
        until = "at no episode" if c["until"] is None else f"until episode {c['until']}"
        lines.append(f"{label} differs from {other} at {confidence:.0%} {until} (ahead in {c['ahead']}, behind in "
                     f"{c['behind']} of those episodes; paper: {'–' if paper is None else paper})")  # fmt: skip
    return lines


def robot_frames(domain_options: dict | None, path: Path, seed: int = 7, max_steps: int = 1000) -> Path:
    """The humanoid at its start, mid-way and at equilibrium, rendered offscreen (PNG).

    The robot is brought upright by the hip alone (hip- while the torso leans forward, hip+
    while it leans back), one 0.5 deg step per cycle: a picture of the task, not of a learner.
    A first pass finds the step that reaches the goal; a second, identical pass (same seed)
    renders the start, the middle and the last step before the goal.
    """
    from l3_sim.core import make_domain

    options = {**(domain_options or {}), "after_goal": "end", "after_fall": "end"}
    env = make_domain("humanoid", 1, seed, **options)

    def hip_towards_upright(state: np.ndarray) -> np.ndarray:
        return np.array([ACTION_NAMES.index("hip-" if state[3] > 0 else "hip+")])

    try:
        state, steps, reached = env.reset(seed).states[0], 0, False
        while steps < max_steps and not reached:
            result = env.step(hip_towards_upright(state))
            state, steps = result.states[0], steps + 1
            reached = bool(result.terminated[0]) and result.rewards[0] > 0
        state = env.reset(seed).states[0]
        shots = [(f"start: torso {np.degrees(state[3]):+.1f} deg", env.render(0))]
        for k in range(1, steps):
            final = env.step(hip_towards_upright(state)).final_states[0]
            state = final
            if k in (steps // 2, steps - 1):
                label = "mid-way" if k == steps // 2 else ("equilibrium" if reached else "end")
                shots.append((f"{label}, {k * 0.02:.2f} s: torso {np.degrees(final[3]):+.1f} deg", env.render(0)))
        return plots.frames(shots, path, title="humanoid stabilisation (hip only)")
    finally:
        env.close()


def pairing(config: str = "humanoid", overrides: dict | None = None, place: Placement = HERE,
            quick: bool = False) -> str:  # fmt: skip
    """What a retrieval pairing gives by itself: each L3 learner's case policy alone (every robot
    takes the first action its retrieved case favours, ``none`` where no case answers; no
    learning), ``trials`` robots for one target episode, with the experiment's source stage,
    case base and mapping. Per learner: goals, attempts, the retrieved case's changes per
    attempt, the share of its hip moves that turn against the body's lean (hip- leaning
    forward, hip+ leaning back: the moves that right the torso), and the torso pitch rate
    while the torso is inside the goal band (the goal asks for |rate| <= ``goal_rate``).
    Writes ``metrics.json`` and ``pairing.md``."""
    from l3_agent.core.job import make_heuristic
    from l3_bringup.experiments.inprocess import case_retriever, run_source
    from l3_sim.core import make_domain

    exp = checked_experiment(load_experiment(config, _humanoid_overrides(overrides, quick)))
    s = exp.settings
    run_dir = new_run_dir(f"{exp.name}-pairing", place.runs_dir)
    source = run_source(exp.source_job(exp.constructions()), s["source"]["domain"], workers=place.workers)
    mapping = run_mapping(s["mapping"], s["source"]["domain"], s["target"]["domain"], int(s["seed"]) + 2,
                          s["source"].get("domain_options"), s["target"].get("domain_options"))  # fmt: skip
    by_name = {cb.name: cb for cb in source.case_bases.values()}
    rows, doc = [], {"mapping": mapping.table(), "table_md": "pairing.md"}
    learned = learned_state_mapping(exp, {})
    if learned is not None:
        doc["state_mapping"] = learned
    for label in exp.labels:
        job = exp.target_job(label, state_mapping=learned)
        if job.heuristic.type != "cases":
            continue
        heuristic = make_heuristic(job, case_retriever(by_name[job.heuristic.case_base], job), mapping.target_to_source)
        env = make_domain(job.domain, job.trials, job.seed, **job.domain_options)
        try:
            doc[label] = {"projections": [list(p) for p in job.heuristic.projections or []],
                          **case_policy_rollout(env, heuristic)}  # fmt: skip
        finally:
            env.close()
        d = doc[label]
        rows.append(f"| {label} | {d['projections']} | {d['goals']} | {d['attempts']} | "
                    f"{d['case_changes_per_attempt']:.2f} | {d['righting_share']:.0%} | "
                    f"{d['median_rate_in_band']:.2f} |")  # fmt: skip
    head = (
        "| learner | projections | goals | attempts | case changes per attempt | hip moves that turn against "
        "the lean | median \\|pitch rate\\| in the goal band, rad/s |"
    )
    table = "\n".join([head, "|---|---|---|---|---|---|---|", *rows])
    doc["run"] = run_record()
    (run_dir / "metrics.json").write_text(json.dumps(doc, indent=1, ensure_ascii=False))
    (run_dir / "pairing.md").write_text(table + "\n")
    print(table)
    return str(run_dir)


def case_policy_rollout(env, heuristic) -> dict:
    """One episode of ``env`` (a humanoid domain) under the case policy of ``heuristic`` (a
    ``CaseHeuristic``): the counts ``pairing`` reports."""
    none, hip_up, hip_down = ACTION_NAMES.index("none"), ACTION_NAMES.index("hip+"), ACTION_NAMES.index("hip-")
    states = env.reset().states
    last = np.full(env.num_trials, -2)
    goals, attempts, changes, rates, hip_moves, righting = 0, env.num_trials, 0, [], 0, 0
    band = env.settings.goal_pitch_deg * np.pi / 180.0
    for _ in range(env.settings.max_steps):
        mask, cases = heuristic.select(states)
        actions = np.where(mask.any(axis=1), np.argmax(mask, axis=1), none)
        changes += int(((cases != last) & (cases >= 0)).sum())
        last = cases
        # a hip move rights the torso when it turns against the lean (torso pitch = ankle + knee + hip)
        hip_moves += int(np.isin(actions, (hip_up, hip_down)).sum())
        leaning = states[:, 3]
        righting += int((((actions == hip_down) & (leaning > 0)) | ((actions == hip_up) & (leaning < 0))).sum())
        result = env.step(actions)
        final = result.final_states
        rates.extend(np.abs(final[np.abs(final[:, 3]) <= band, 4]).tolist())
        restarted = (final != result.states).any(axis=1)
        goals += int((result.rewards > 0).sum())
        attempts += int(restarted.sum())
        last[restarted] = -2
        states = result.states
    return {"goals": goals, "attempts": attempts, "case_changes_per_attempt": changes / attempts,
            "righting_share": righting / hip_moves if hip_moves else float("nan"), "hip_moves": hip_moves,
            "median_rate_in_band": float(np.median(rates)) if rates else float("nan"),
            "goal_rate": env.settings.goal_rate, "robots": env.num_trials, "steps": env.settings.max_steps}  # fmt: skip


TRANSFER_JOINTS = ("hip", "knee", "ankle")
# Fig. 11 (Sec. 5.2): L3-Q at the hip better than at the feet until episode 100, than at the knee
# "only at the beginning"
FIG10_PAIRS = (
    ("L3-Q hip", "L3-Q ankle", 100),
    ("L3-Q hip", "L3-Q knee", None),
    ("L3-Q hip", "Q-learning", None),
    ("L3-Q knee", "Q-learning", None),
    ("L3-Q ankle", "Q-learning", None),
)


def fig10(config: str = "humanoid", overrides: dict | None = None, place: Placement = HERE,
          quick: bool = False) -> str:  # fmt: skip
    """Fig. 10: Q-learning and L3-Q transferring to the hip, the knee or the ankle; Fig. 11: |T|
    of L3-Q at the hip against the others (``plots/fig10.png``, ``plots/fig11.png``).

    One run: the source stage and its case base are shared; each joint gets its own Hebbian
    mapping (the joint's angle as the target consequence, ``mapping.target_consequences``) and
    its own actions (and ``none``) as the ones cases may favour; the four target learners then
    run at once.
    """
    settings = load_experiment(config, _humanoid_overrides(overrides, quick))
    s = settings
    algorithms = {"Q-learning": {"heuristic": {"type": "none"}}}
    tables = {}
    for joint in TRANSFER_JOINTS:
        takes_cases = (f"{joint}+", f"{joint}-", "none")
        mapping = run_mapping(deep_merge(s["mapping"], {"target_consequences": [STATE_NAMES.index(joint)]}),
                              s["source"]["domain"], s["target"]["domain"], int(s["seed"]) + 2,
                              s["source"].get("domain_options"), s["target"].get("domain_options"))  # fmt: skip
        tables[joint] = mapping.table()
        print(f"{joint}: mapping {tables[joint]}", flush=True)
        algorithms[f"L3-Q {joint}"] = {"heuristic": {
            "type": "cases", "mapping": [int(a) for a in mapping.target_to_source],
            "action_projection": [0 if name in takes_cases else -1 for name in ACTION_NAMES]}}  # fmt: skip
    exp, outputs, doc, run_dir = _run(config, {**_humanoid_overrides(overrides, quick), "baseline": "Q-learning"},
                                      "fig10", place, algorithms)  # fmt: skip
    doc["fig10"] = {joint: {"mapping": table} for joint, table in tables.items()}
    goals = performance(exp, outputs.target_returns, outputs.target_steps)
    window = int(exp.settings["metrics"].get("smoothing_window", 10))
    plots.learning_curves(goals, run_dir / "plots" / "fig10.png", window=window,
                          title="Fig. 10: Q-learning and L3-Q by transfer joint",
                          ylabel=f"goals per episode ({window}-episode mean)")  # fmt: skip
    plots.t_curves(goals, "L3-Q hip", run_dir / "plots" / "fig11.png")
    print(_goals_table(doc))
    lines = _comparisons(exp, goals, FIG10_PAIRS, doc)
    print("\n".join(lines))
    (run_dir / "metrics.json").write_text(json.dumps(doc, indent=1, ensure_ascii=False))
    (run_dir / "fig10.md").write_text(_goals_table(doc) + "\n\n" + "\n".join(lines) + "\n")
    print(f"Fig. 10: {run_dir}/plots/fig10.png\nFig. 11: {run_dir}/plots/fig11.png")
    return str(run_dir)


def _run(config: str, overrides: dict | None, suffix: str, place: Placement, algorithms: dict | None = None):
    """The experiment of a reproduction, where ``place`` says (``stages.Placement``)."""
    settings = load_experiment(config, overrides)
    if algorithms is not None:
        settings["algorithms"] = algorithms
    exp = checked_experiment(settings)
    run_dir = start_run_dir(exp, f"{exp.name}-{suffix}", place.runs_dir, resume=place.resume)
    outputs, backend = run_experiment(exp, run_dir, workers=place.workers, ray=place.ray,
                                      resume=place.resume is not None)  # fmt: skip
    doc = write_run(exp, outputs, run_dir, backend=backend)
    return exp, outputs, doc, run_dir


def table2(
    config: str = "mountain_car",
    overrides: dict | None = None,
    place: Placement = HERE,
) -> str:
    """Tables 2 and 3: SARSA(λ), HA-SARSA(λ), L3-SARSA(λ) at full size."""
    _, outputs, doc, run_dir = _run(config, overrides, "table2", place)
    print(format_table2(algorithm_metrics(doc), PAPER_TABLE2))
    print(f"timings: {json.dumps({k: round(v, 2) for k, v in outputs.timings.items()})}")
    return str(run_dir)


def _case_base_figure(
    name: str,
    constructions: list[str],
    title: str,
    config: str,
    overrides: dict | None,
    place: Placement,
) -> str:
    """SARSA(λ) and L3-SARSA(λ) with each named case-base construction (Figs. 5, 6)."""
    algorithms = {"SARSA(λ)": {"heuristic": {"type": "none"}}}
    for c in constructions:
        algorithms[f"L3-SARSA(λ) {c}"] = {"heuristic": {"type": "cases"}, "case_base": {"construction": c}}
    _, outputs, doc, run_dir = _run(config, overrides, name, place, algorithms)
    plots.learning_curves(outputs.target_returns, run_dir / "plots" / f"{name}.png", error_bars=False, title=title)
    print(format_table2(algorithm_metrics(doc)))
    return str(run_dir)


def fig5(
    config: str = "mountain_car",
    overrides: dict | None = None,
    place: Placement = HERE,
) -> str:
    """Fig. 5: L3-SARSA(λ) with the argmax, non-worst and best-Q case bases."""
    return _case_base_figure(
        "fig5",
        ["argmax", "non_worst", "best_q"],
        "Fig. 5: L3-SARSA(λ) with different case bases",
        config,
        overrides,
        place,
    )


def fig6(
    config: str = "mountain_car",
    overrides: dict | None = None,
    place: Placement = HERE,
) -> str:
    """Fig. 6: negative transfer with the argmin case base."""
    return _case_base_figure(
        "fig6", ["argmin"], "Fig. 6: negative transfer (argmin case base)", config, overrides, place
    )


# Table 4: seconds per trial (one core, the authors' 2.66 GHz Xeon VM), mean ± std
PAPER_TABLE4 = {
    "SARSA(λ)": "18.2 ± 0.8",
    "HA-SARSA(λ)": "15.7 ± 1.5",
    "L3-SARSA(λ)": "9.29 ± 0.08",
    "case acquisition": "0.11 ± 0.003",
    "mapping": "0.03 ± 0.0005",
}


def table4(
    config: str = "mountain_car",
    overrides: dict | None = None,
    place: Placement = HERE,
) -> str:
    """Table 4: stage timings of the Table-2 experiment beside the paper's (per trial, one core).

    Our learners run their trials on ``place.workers`` threads (default: all cores), so the per-trial
    figure is wall time x threads / trials: core-seconds per trial, the paper's unit.
    """
    import os

    exp, outputs, _, run_dir = _run(config, overrides, "table4", place)
    t, trials = outputs.timings, int(exp.settings["trials"])
    threads = min(place.workers or os.cpu_count() or 1, trials)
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


def table3(
    config: str = "mountain_car",
    overrides: dict | None = None,
    place: Placement = HERE,
) -> str:
    """Table 3 (time to threshold) comes from the Table-2 run: its table has the ToT columns."""
    return table2(config, overrides, place)


def fig2(
    config: str = "mountain_car",
    overrides: dict | None = None,
    place: Placement = HERE,
) -> str:
    """Fig. 2 (learning curves, error bars every 25 episodes) and Fig. 4 (|T| per episode)
    are plots of the Table-2 run: ``plots/learning_curves.png`` and ``plots/t_test.png``."""
    run_dir = table2(config, overrides, place)
    print(f"Fig. 2: {run_dir}/plots/learning_curves.png\nFig. 4: {run_dir}/plots/t_test.png")
    return run_dir


def fig7(
    config: str = "mountain_car",
    overrides: dict | None = None,
    place: Placement = HERE,
) -> str:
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
    _, outputs, doc, run_dir = _run(config, overrides, "fig7", place, algorithms)
    plots.learning_curves(outputs.target_returns, run_dir / "plots" / "fig7.png", error_bars=False,
                          title="Fig. 7: negative transfer with η decay, ξ decay and cutoff")  # fmt: skip
    print(format_table2(algorithm_metrics(doc)))
    return str(run_dir)


TRUST_CASE_BASES = ("argmax", "non_worst", "argmin")
TRUST_SCHEDULES = ("xi_decay", "eta_decay", "cutoff", "adaptive", "reuse")


def trust_algorithms(schedules: tuple[str, ...] = TRUST_SCHEDULES,
                     case_bases: tuple[str, ...] = TRUST_CASE_BASES) -> dict:  # fmt: skip
    """SARSA(λ), the paper's L3-SARSA(λ) (the authors' schedule, argmax cases), the value-transfer
    baselines TiMRLA and MASTER (``l3_bringup.experiments.value_baselines``), every named schedule
    (``schedules:`` of the config) with every case base, labelled ``L3-SARSA(λ)[schedule,case base]``,
    the case-seeded values with every case base, ``L3-SARSA(λ)[values,case base]``
    (``heuristic.use: values``: the cases seed Q, no H in the choice), the same with
    ``value_reach: scope``, ``L3-SARSA(λ)[values,case base,scope]``, the values with Eq. 3's
    heuristic under every named schedule, ``L3-SARSA(λ)[both,schedule,case base]``
    (``heuristic.use: both``), and the paper's learner
    with the state mapping learned, ``L3-SARSA(λ) [auto]`` (``projections: auto``)."""
    cases = {"heuristic": {"type": "cases"}}
    paper = {**cases, "schedule": {"preset": "paper"}, "case_base": {"construction": "argmax"}}
    out = {"SARSA(λ)": {"heuristic": {"type": "none"}}, "L3-SARSA(λ)": paper,
           "TiMRLA": {"heuristic": {"type": "none"}, "transfer": "timrla"},
           "MASTER": {"heuristic": {"type": "none"}, "transfer": "master"},
           "L3-SARSA(λ) [auto]": {**paper, "heuristic": {"type": "cases", "projections": "auto",
                                                         "action_projection": "auto"}}}  # fmt: skip
    for schedule in schedules:
        for construction in case_bases:
            out[f"L3-SARSA(λ)[{schedule},{construction}]"] = {
                **cases, "schedule": {"preset": schedule}, "case_base": {"construction": construction}}  # fmt: skip
    for schedule in schedules:
        for construction in case_bases:
            out[f"L3-SARSA(λ)[both,{schedule},{construction}]"] = {
                "heuristic": {"type": "cases", "use": "both"}, "schedule": {"preset": schedule},
                "case_base": {"construction": construction}}  # fmt: skip
    for construction in case_bases:
        for reach, tag in (("nearest", ""), ("scope", ",scope")):
            out[f"L3-SARSA(λ)[values,{construction}{tag}]"] = {
                "heuristic": {"type": "cases", "use": "values", "value_reach": reach},
                "case_base": {"construction": construction}}  # fmt: skip
    return out


def _trust_checks(doc: dict, baseline: str) -> list[str]:
    """The acceptance of the trust experiment, learner by learner, as lines of a table."""
    base = doc[baseline]
    base_asymptote = base["asymptotic_performance"]
    base_tot = base["time_to_threshold"].get("-1000")
    lines = ["| learner | asymptote vs SARSA(λ): one-sided p (worse at 99 %?) | within 10 % | ToT −1000 "
             "(SARSA(λ)'s) | jumpstart ≥ 4500, ToT all 0, TR ≥ 3 |", "|---|---|---|---|---|"]  # fmt: skip
    for label in doc["run"]["algorithms"]:
        if label == baseline:
            continue
        m = doc[label]
        vs = m["asymptote_vs_baseline"]
        within = abs(m["asymptotic_performance"] - base_asymptote) <= 0.1 * abs(base_asymptote)
        tot = m["time_to_threshold"].get("-1000")
        sooner = tot is not None and (base_tot is None or tot <= base_tot)
        tots = list(m["time_to_threshold"].values())
        strong = (m["jumpstart"] or 0) >= 4500 and all(t == 0 for t in tots) and (m["transfer_ratio"] or 0) >= 3
        lines.append(f"| {label} | {vs['p']:.3g} ({'worse' if vs['worse'] else 'not worse'}) | "
                     f"{'yes' if within else 'no'} | {tot} ({base_tot}) {'ok' if sooner else 'later'} | "
                     f"{'yes' if strong else 'no'} |")  # fmt: skip
    return lines


def trust(
    config: str = "mountain_car",
    overrides: dict | None = None,
    place: Placement = HERE,
) -> str:
    """Transfer that keeps learning: SARSA(λ), the paper's L3 and each named heuristic schedule
    with the argmax, non-worst and argmin case bases (30 x 1000 on the batch engine). Prints
    Tables 2-3 for them, the acceptance checks against SARSA(λ) and writes ``metrics.json``
    (with each learner's case statistics), ``trust.md`` and the plots (learning curves, |T|,
    ``plots/cases.png``: which cases helped, which misled)."""
    exp, outputs, doc, run_dir = _run(config, overrides, "trust", place, trust_algorithms())
    cases = {label: c.cases for label, c in outputs.inprocess_curves.items() if c.cases is not None}
    for label, stats in cases.items():
        doc[label]["cases"] = stats.to_dict()
    (run_dir / "metrics.json").write_text(json.dumps(doc, indent=1, ensure_ascii=False))
    curves = {label: outputs.target_returns[label] for label in exp.labels}
    plots.learning_curves(curves, run_dir / "plots" / "trust.png", error_bars=False,
                          title="Transfer that keeps learning: schedules x case bases")  # fmt: skip
    shown = {k: v for k, v in cases.items() if "adaptive" in k or k == "L3-SARSA(λ)"}
    plots.case_statistics(shown, run_dir / "plots" / "cases.png")
    table = format_table2(algorithm_metrics(doc))
    checks = "\n".join(_trust_checks(doc, exp.baseline))
    (run_dir / "trust.md").write_text(f"```\n{table}\n```\n\n{checks}\n")
    print(table)
    print(checks)
    print(f"plots: {run_dir}/plots/trust.png, {run_dir}/plots/cases.png")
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
    "trust": trust,
    "fig8": fig8,
    "fig9": fig8,
    "fig10": fig10,
    "fig11": fig10,
    "pairing": pairing,
    "state_mapping": state_mapping,
}
HUMANOID_COMMANDS = ("fig8", "fig9", "fig10", "fig11", "pairing")
