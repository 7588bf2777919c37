"""Speed and scale benchmarks (issue 5): prints each figure beside its target, writes JSON.

    make bench                       # everything, writes bench/latest.json
    python bench/bench.py --quick    # 100 target episodes instead of 1000 (about a minute)

Figures, all measured in this one run. This machine's speed drifts by tens of per cent within
minutes, so every repeated figure is reported as the median of its runs (the headline, and
what a target is checked against) with the best and the worst run beside it:
  * one MC3D SARSA(lambda) trial on one core: the engine beside a C++ build of the same learner
    (``bench/cpp``), in turns, 3 runs each; then that C++ build on both cores at once (two
    processes, steps/s summed), the like-for-like reference of the 30-trial figure;
  * the Table-2 experiment in-process (SARSA(lambda), HA-SARSA(lambda), L3-SARSA(lambda),
    30 trials x 1000 episodes, stage 1 and 2 included) -> wall time, peak RSS, agent-steps/s
    per learner; SARSA(lambda) and L3-SARSA(lambda) then run twice more on the same case bases
    and mapping (their curves must come out identical): 3 runs of each;
  * the graph's tick rate with 30 trials per tick (agent node stepping the sim node) beside
    the raw rclpy publish->reply round-trip rate between two processes (``bench/echo.py``),
    in alternating rounds (each round against the mean of the floors either side of it);
  * case-query latency p50/p99 in-process at 500 .. 10^6 cases (Eq. 11, two projections), and
    over the case-base service beside an empty call (in turns, p50 of each);
  * Hebbian mapping time for 100 000 iterations (5 runs);
  * Experiment 2: the Acrobot on the batch engine (Q-learning, 30 trials, humanoid.yaml's
    source settings) beside gymnasium's Acrobot-v1 stepping alone in Python; the humanoid's
    control steps per second of Fig. 8's three learners (30 robots each, one process each, on
    every core, learners and case retrieval included), beside one learner alone on one core,
    the same world stepped with random actions (no learner) and its bare ``stepSimulation``
    (motors held, no per-robot Python), 3 runs each in turns;
  * ``bench/ray_shards.py`` in its own process (its own table, ``bench/ray_shards.md``): the
    shard overhead per shard and per episode, Fig. 8's target stage on 1 and 2 Ray workers.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from l3_bringup.experiments import inprocess
from l3_bringup.experiments.settings import Experiment, load_experiment
from l3_bringup.experiments.stages import run_inprocess
from l3_bringup.provenance import git_commit
from l3_casebase.core import CaseBase, retrieve
from l3_sim.core import make_domain

HERE = Path(__file__).resolve().parent
TARGETS = {
    "mc3d_sarsa_steps_per_s": (">=", 2.0e6),
    "mc3d_l3_steps_per_s": (">=", 1.5e6),
    "table2_wall_s": ("<=", 60.0),
    "graph_tick_ratio": (">=", 0.5),
    "graph_recorder_tick_ratio": (">=", 0.95),  # issue 15: the recorder beside a lockstep run costs <= 5 %
    "mapping_100k_s": ("<=", 0.03),
    "peak_rss_mib": ("<", 1024.0),
    "case_query_p50_us_500": ("<=", 20.0),
    "case_query_p50_us_1000000": ("<=", 200.0),
    "service_query_over_empty": ("<=", 2.0),
    # the full Fig. 8 (3 learners x 30 trials x 400 episodes x 6000 control steps = 216 M) in 90 min
    "humanoid_control_steps_per_s": (">=", 216e6 / 5400),
    # issue 32: one learner on 30 robots, one core: 1 - learner / bare stepSimulation
    "humanoid_non_physics_share": ("<=", 0.25),
}
AUTHORS_CPP_STEPS_PER_S = {"sarsa": 420e3, "l3": 305e3}  # issue 5, g++ -O2, one core (not run here)


def log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def mapping_indices(exp: Experiment, table: dict[str, str]) -> np.ndarray:
    """A run's mapping (target action name -> source action name) as source action indices."""
    s = exp.settings
    source_actions = make_domain(s["source"]["domain"], 1, 0).action_names
    return np.array([source_actions.index(table[t]) for t in make_domain(s["target"]["domain"], 1, 0).action_names])


def spread(runs: list[float], higher_is_better: bool = True) -> dict:
    """Median of ``runs`` (the headline), the best and the worst run, and every run."""
    values = [float(v) for v in runs]
    best, worst = (max(values), min(values)) if higher_is_better else (min(values), max(values))
    return {"median": float(np.median(values)), "best": best, "worst": worst, "runs": values}


def fmt_spread(d: dict, scale: float = 1.0, digits: int = 0) -> str:
    """``median (best .. worst)`` of a ``spread``."""
    f = f"{{:.{digits}f}}"
    return f"{f.format(d['median'] / scale)} (best {f.format(d['best'] / scale)}, worst {f.format(d['worst'] / scale)})"


def in_own_process(section, *args):
    """``section(*args)`` in a fresh process of its own (spawned; the compiled kernels come from
    the on-disk cache the sections before it filled), so that the peak RSS it reports is its
    own, not the largest of every section this process ran before it."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn")) as pool:
        return pool.submit(section, *args).result()


def table2(overrides: dict, reruns: int) -> dict:
    """The Table-2 experiment as ``l3 reproduce table2`` runs it, timed by its own stage timings.

    Then SARSA(λ) and L3-SARSA(λ) run ``reruns`` more times on the run's case bases and mapping;
    their agent-steps/s are the ``spread`` of all runs (the curves must come out identical each time).
    """

    exp = Experiment(load_experiment("mountain_car", overrides))
    t0 = time.perf_counter()
    outputs = run_inprocess(exp)
    out = {"wall_s": time.perf_counter() - t0, "learners": {}, **outputs.timings}
    out["peak_rss_mib"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    for label, curves in outputs.inprocess_curves.items():
        wall, steps = outputs.timings[f"target_learning_s/{label}"], int(curves.steps.sum())
        out["learners"][label] = {"wall_s": wall, "agent_steps": steps, "steps_per_s": steps / wall,
                                  "runs_steps_per_s": [steps / wall]}  # fmt: skip
    mapping = mapping_indices(exp, outputs.mapping)
    jobs = [exp.target_job(label) for label in ("SARSA(λ)", "L3-SARSA(λ)")]
    for k in range(reruns):
        log(f"SARSA(λ) and L3-SARSA(λ) again ({k + 1}/{reruns}) ...")
        timings: dict[str, float] = {}
        again = inprocess.run_targets(jobs, outputs.case_bases, mapping, progress=False, timings=timings)
        for label, curves in again.items():
            first = outputs.inprocess_curves[label]
            if not np.array_equal(curves.returns, first.returns):
                raise RuntimeError(f"{label}: a rerun gave other episodes than the Table-2 run")
            entry = out["learners"][label]
            entry["runs_steps_per_s"].append(entry["agent_steps"] / timings[f"target_learning_s/{label}"])
    for entry in out["learners"].values():
        entry["spread_steps_per_s"] = spread(entry["runs_steps_per_s"])
    return out


def side_by_side(episodes: int, repeats: int = 3) -> dict:
    """One trial of MC3D SARSA(λ): ``bench/cpp/sarsa_mc3d.cpp`` (g++ -O2) vs the engine, one core each.

    The two run in turns, ``repeats`` times each (a ``spread`` of each). Then the C++ build runs
    as two processes at once, one per core, ``repeats`` times: their summed steps/s is what
    the same C++ learner does on this 2-core machine, the like-for-like reference of the
    30-trial engine figure (which uses both cores).
    """
    import shutil

    from l3_bringup.experiments.engine import execute_batch

    exp = Experiment(load_experiment("mountain_car"))
    job = replace(exp.target_job("SARSA(λ)"), trials=1, episodes=episodes)
    execute_batch(replace(job, episodes=2), make_domain(job.domain, 1, job.seed, **job.domain_options), threads=1)

    def engine() -> float:
        t0 = time.perf_counter()
        result = execute_batch(job, make_domain(job.domain, 1, job.seed, **job.domain_options), threads=1)
        return float(result.curves.steps.sum()) / (time.perf_counter() - t0)

    def cpp(exe: Path, copies: int) -> float:
        procs = [subprocess.Popen([str(exe), str(episodes)], stdout=subprocess.PIPE, text=True) for _ in range(copies)]
        total = 0.0
        for proc in procs:
            steps, seconds = proc.communicate()[0].split()
            if proc.returncode:
                raise RuntimeError(f"{exe} exited with {proc.returncode}")
            total += int(steps) / float(seconds)
        return total

    cores = os.cpu_count() or 1
    runs: dict[str, list[float]] = {"engine_steps_per_s": [], "cpp_steps_per_s": [], "cpp_all_cores_steps_per_s": []}
    with tempfile.TemporaryDirectory() as tmp:
        exe = Path(tmp) / "sarsa_mc3d"
        if shutil.which("g++"):
            subprocess.run(["g++", "-O2", "-o", str(exe), str(HERE / "cpp" / "sarsa_mc3d.cpp")], check=True)
        for _ in range(repeats):
            runs["engine_steps_per_s"].append(engine())
            if exe.exists():
                runs["cpp_steps_per_s"].append(cpp(exe, 1))
        if exe.exists():
            for _ in range(repeats):
                runs["cpp_all_cores_steps_per_s"].append(cpp(exe, cores))
    out = {key: spread(values) for key, values in runs.items() if values}
    out["cores"] = cores
    log(f"one trial, one core: engine {fmt_spread(out['engine_steps_per_s'], 1e3)} k steps/s")
    if "cpp_steps_per_s" in out:
        log(f"C++ one core {fmt_spread(out['cpp_steps_per_s'], 1e3)} k steps/s; C++ on {cores} cores at once "
            f"{fmt_spread(out['cpp_all_cores_steps_per_s'], 1e3)} k steps/s")  # fmt: skip
    return out


def case_queries(sizes: list[int], repeats: int) -> dict:
    rng = np.random.default_rng(0)
    out = {}
    for m in sizes:
        problems = rng.uniform([-1.2, -0.07], [0.6, 0.07], (m, 2))
        cb = CaseBase("bench", "mountain_car_2d", ("x", "x_dot"), ("l", "n", "r"), problems, rng.integers(0, 3, m),
                      rng.normal(size=m))  # fmt: skip
        t0 = time.perf_counter()
        cb.tree()
        build_s = time.perf_counter() - t0
        queries = rng.uniform([-1.2, -0.07] * 2, [0.6, 0.07] * 2, (repeats, 1, 4))
        proj = np.array([[0, 1], [2, 3]])
        times = []
        for q in queries:
            t0 = time.perf_counter_ns()
            retrieve(cb, q, similarity="manhattan", threshold=0.1, projections=proj)
            times.append((time.perf_counter_ns() - t0) / 1e3)
        out[str(m)] = {"p50_us": float(np.percentile(times, 50)), "p99_us": float(np.percentile(times, 99)),
                       "build_s": build_s}  # fmt: skip
        log(f"case query {m:>8} cases: p50 {out[str(m)]['p50_us']:.1f} us, p99 {out[str(m)]['p99_us']:.1f} us")
    return out


def mapping_time(repeats: int = 5) -> dict:
    """Seconds for the 100 000-iteration Hebbian mapping, ``spread`` of ``repeats`` after a warm-up."""
    exp = Experiment(load_experiment("mountain_car"))
    s = dict(exp.settings["mapping"], iterations=100_000)
    inprocess.run_mapping(s, "mountain_car_2d", "mountain_car_3d", 0)  # warm-up
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        inprocess.run_mapping(s, "mountain_car_2d", "mountain_car_3d", 0)
        times.append(time.perf_counter() - t0)
    return spread(times, higher_is_better=False)


def graph(rounds: int, ticks_episodes: int, max_steps: int, calls: int) -> dict:
    """Graph tick rate (30 trials per tick) against the raw round-trip floor, the same run with
    the recorder subscribed to every topic, and service query latency.

    The floor drifts with the machine's load (1.2-2.4 k round trips/s within minutes here), so
    floor and graph are measured in turns -- floor, graph, floor, ..., floor -- and each graph
    run is compared with the mean of the floors either side of it; the median ratio is reported.
    Each round also runs the job with the recorder (``l3 record`` as a process, as `l3 demo`
    runs it: its default selection, every topic and the markers at 5 a second; settled by a short
    job first as `l3 demo` settles it before its lockstep) between two runs without it (a first
    run without it settles the machine after the floor); the median over rounds of with /
    mean(without either side) is reported.
    """
    import rclpy

    from l3_bringup.experiments.graph import GraphClient, launch_graph
    from l3_bringup.recording.record import RecorderProcess
    from l3_casebase.conversions import case_messages
    from l3_msgs.srv import DescribeCaseBase, InsertCases, QueryCases

    def floor(attempts: int = 3) -> float:
        """One 3-s echo run; a failed run (a lost echo, a hang) is logged and run again."""
        for attempt in range(1, attempts + 1):
            try:
                run = subprocess.run([sys.executable, str(HERE / "echo.py"), "--trials", "30", "--seconds", "3"],
                                     capture_output=True, text=True, check=True, timeout=60)  # fmt: skip
                return float(json.loads(run.stdout.strip().splitlines()[-1])["roundtrips_per_s"])
            except (subprocess.SubprocessError, ValueError, IndexError, KeyError) as exc:
                detail = (getattr(exc, "stderr", "") or "").strip().splitlines()[-1:]
                log(f"floor run {attempt}/{attempts} failed: {exc}{': ' + detail[0] if detail else ''}")
        raise RuntimeError(f"the DDS floor could not be measured in {attempts} runs")

    rclpy.init()
    out: dict = {"rounds": []}
    with tempfile.TemporaryDirectory() as logs, launch_graph("bench", Path(logs)):
        client = GraphClient("bench")
        try:
            client.wait_for_graph()
            exp = Experiment(load_experiment("mountain_car"))
            job = exp.target_job("SARSA(λ)")
            warm = replace(job, episodes=1, domain_options={**job.domain_options, "max_steps": 20})
            client.run_job("bench-warmup", "target", warm)  # the agent's JIT cache loads, peers connect
            job = replace(job, episodes=ticks_episodes, domain_options={**job.domain_options, "max_steps": max_steps})

            def tick_rate(label: str) -> float:
                result = client.run_job(label, "target", job)
                ticks = int(np.asarray(result["curves"]["steps"]).sum(axis=1).max())
                return ticks / result["learning_s"]  # the agent's own clock: no polling delay in it

            def recorded_tick_rate(label: str) -> float:
                # `l3 demo`'s recorder: `l3 record` as a process, its default selection, matched
                # to the lockstep's topics before the run starts
                topics = ("target/state", "target/action", "agent/episode_stats")
                args = ["--out", str(Path(logs) / f"bag-{label}"), *(a for t in topics for a in ("--wait-for", t))]
                recorder = RecorderProcess("bench", args, Path(logs) / f"recorder-{label}.log").start(60)
                try:
                    # as in `l3 demo`, the lockstep starts once the recorder is settled: a short
                    # job first, so that matching its new subscriptions is not in the figure
                    client.run_job(f"{label}-settle", "target", warm)
                    return tick_rate(label)
                finally:
                    recorder.stop()

            floors = [floor()]
            for k in range(rounds):
                rate = tick_rate(f"bench-{k}")
                floors.append(floor())
                # the recorder run between two runs without it, right after each other (drift)
                without = [tick_rate(f"bench-{k}-a"), tick_rate(f"bench-{k}-b")]
                recorded = recorded_tick_rate(f"bench-rec-{k}")
                without.append(tick_rate(f"bench-{k}-c"))
                mean_floor = (floors[-2] + floors[-1]) / 2
                beside = (without[1] + without[2]) / 2
                out["rounds"].append({"ticks_per_s": rate, "floor_roundtrips_per_s": mean_floor,
                                      "ratio": rate / mean_floor, "recorded_ticks_per_s": recorded,
                                      "recorder_ratio": recorded / beside})  # fmt: skip
                log(f"graph round {k + 1}/{rounds}: {rate:.0f} ticks/s; with the recorder {recorded:.0f} between "
                    f"{without[1]:.0f} and {without[2]:.0f} without; floor {floors[-2]:.0f} before, "
                    f"{floors[-1]:.0f} after (round trips/s)")  # fmt: skip
            median = sorted(out["rounds"], key=lambda r: r["ratio"])[len(out["rounds"]) // 2]
            out.update(ticks_per_s=median["ticks_per_s"], floor_roundtrips_per_s=median["floor_roundtrips_per_s"],
                       tick_ratio=median["ratio"], trials_per_tick=int(job.trials), floors=floors,
                       tick_ratio_spread=spread([r["ratio"] for r in out["rounds"]]),
                       recorder_ratio_spread=spread([r["recorder_ratio"] for r in out["rounds"]]))  # fmt: skip
            from l3_agent.core.job import LearningJob

            gym_job = LearningJob.from_dict({**CARTPOLE_JOB, "episodes": 20})
            gym_rates = []
            for k in range(3):  # a gymnasium environment through the graph (the sim node steps 30 copies)
                result = client.run_job(f"bench-gym-{k}", "target", gym_job)
                gym_rates.append(float(np.asarray(result["curves"]["steps"]).sum()) / result["learning_s"])
            out["gym_cartpole_agent_steps_per_s"] = spread(gym_rates)
            log(f"gym:CartPole-v1 through the graph: {fmt_spread(out['gym_cartpole_agent_steps_per_s'], 1e3, 1)} k "
                "agent-steps/s (30 trials a tick)")  # fmt: skip
            rng = np.random.default_rng(0)
            problems = rng.uniform([-1.2, -0.07], [0.6, 0.07], (500, 2))
            cb = CaseBase("bench", "mountain_car_2d", ("x", "x_dot"), ("left", "neutral", "right"), problems,
                          rng.integers(0, 3, 500), rng.normal(size=500))  # fmt: skip
            insert = InsertCases.Request(name="bench", source_domain=cb.source_domain,
                                         state_names=list(cb.state_names), action_names=list(cb.action_names),
                                         cases=case_messages(cb))  # fmt: skip
            client.caller.call(InsertCases, client.service("casebase", "insert"), insert)
            query = QueryCases.Request(name="bench", dimension=4, problems=[-0.5, 0.0, -0.4, 0.01],
                                       projection=[0, 1, 2, 3], projection_width=2, similarity="manhattan",
                                       use_threshold=True, threshold=0.1)  # fmt: skip
            empty = DescribeCaseBase.Request(name="bench")
            calls_of = (("query", QueryCases, query, client.service("casebase", "query")),
                        ("empty", DescribeCaseBase, empty, client.service("casebase", "describe")))  # fmt: skip
            times: dict[str, list[float]] = {name: [] for name, *_ in calls_of}
            for k in range(calls + 1):  # in turns, so that drift touches both alike; the first is a warm-up
                for name, srv, req, path in calls_of:
                    t0 = time.perf_counter_ns()
                    client.caller.call(srv, path, req)
                    if k:
                        times[name].append((time.perf_counter_ns() - t0) / 1e3)
            for name, samples in times.items():
                out[f"service_{name}_p50_us"] = float(np.percentile(samples, 50))
            log(f"service query p50 {out['service_query_p50_us']:.0f} us, empty {out['service_empty_p50_us']:.0f} us")
        finally:
            client.destroy()
            rclpy.try_shutdown()
    log(f"graph: median round {out['ticks_per_s']:.0f} ticks/s of {out['trials_per_tick']} trials over "
        f"{out['floor_roundtrips_per_s']:.0f} round trips/s = {out['tick_ratio']:.2f}")  # fmt: skip
    return out


def acrobot(repeats: int = 3, episodes: int = 300) -> dict:
    """Agent-steps/s of Q-learning on the Acrobot (30 trials, batch engine, humanoid.yaml's
    source settings) and, in turns, env steps/s of gymnasium's Acrobot-v1 (one env, Python)."""
    import gymnasium

    from l3_bringup.experiments.engine import execute_batch

    exp = Experiment(load_experiment("humanoid"))
    job = replace(exp.source_job(), episodes=episodes, build_cases=())
    warm = replace(job, episodes=2)
    execute_batch(warm, make_domain(job.domain, job.trials, job.seed, **job.domain_options))
    ours, gym_runs = [], []
    actions = np.random.default_rng(0).integers(0, 3, 20_000)
    for _ in range(repeats):
        t0 = time.perf_counter()
        result = execute_batch(job, make_domain(job.domain, job.trials, job.seed, **job.domain_options))
        ours.append(float(result.curves.steps.sum()) / (time.perf_counter() - t0))
        env = gymnasium.make("Acrobot-v1").unwrapped
        env.reset(seed=0)
        t0 = time.perf_counter()
        for a in actions:
            if env.step(int(a))[2]:
                env.reset()
        gym_runs.append(len(actions) / (time.perf_counter() - t0))
        env.close()
    out = {"agent_steps_per_s": spread(ours), "gymnasium_env_steps_per_s": spread(gym_runs), "trials": job.trials}
    log(f"acrobot: {fmt_spread(out['agent_steps_per_s'], 1e3)} k agent-steps/s (30 trials, learner included); "
        f"gymnasium Acrobot-v1 alone {fmt_spread(out['gymnasium_env_steps_per_s'], 1e3)} k env steps/s")  # fmt: skip
    return out


CARTPOLE_JOB = {  # a gymnasium environment as an L3 domain (its velocities unbounded: explicit widths)
    "domain": "gym:CartPole-v1", "trials": 30, "episodes": 60, "seed": 0,
    "learner": {"algorithm": "q_learning", "alpha": 0.1, "gamma": 0.99, "epsilon": 0.1},
    "tile_coding": {"num_tilings": 4, "memory_size": 16384, "num_actions": 2, "tile_widths": [0.5, 0.5, 0.05, 0.5]},
}  # fmt: skip


def gymnasium_cartpole(repeats: int = 3, episodes: int = 60) -> dict:
    """What a gymnasium environment costs as an L3 domain: Q-learning on gym:CartPole-v1 (30
    trials, the lockstep runner: one Python env call per trial per step) in-process, agent-steps/s,
    beside gymnasium's own CartPole-v1 stepped alone (one env), env steps/s, in turns."""
    import gymnasium

    from l3_agent.core.job import LearningJob, execute

    job = LearningJob.from_dict({**CARTPOLE_JOB, "episodes": episodes})
    ours, alone = [], []
    actions = np.random.default_rng(0).integers(0, 2, 20_000)
    for _ in range(repeats):
        t0 = time.perf_counter()
        result = execute(job, make_domain(job.domain, job.trials, job.seed))
        ours.append(float(result.curves.steps.sum()) / (time.perf_counter() - t0))
        env = gymnasium.make("CartPole-v1")
        env.reset(seed=0)
        t0 = time.perf_counter()
        for a in actions:
            _, _, term, trunc, _ = env.step(int(a))
            if term or trunc:
                env.reset()
        alone.append(len(actions) / (time.perf_counter() - t0))
        env.close()
    out = {"inprocess_agent_steps_per_s": spread(ours), "gymnasium_env_steps_per_s": spread(alone),
           "trials": job.trials}  # fmt: skip
    log(f"gym:CartPole-v1: {fmt_spread(out['inprocess_agent_steps_per_s'], 1e3, 1)} k agent-steps/s in-process "
        f"(30 trials, lockstep runner); gymnasium CartPole-v1 alone {fmt_spread(out['gymnasium_env_steps_per_s'], 1e3)}"
        " k env steps/s")  # fmt: skip
    return out


def live_view(repeats: int = 3, seconds: float = 6.0) -> dict:
    """What ``l3 run --live`` costs: one lockstep job (Q-learning on 10 humanoid robots, one
    episode of ``seconds``) without a view, with a watch that drops everything (the hooks
    alone), and served to a ``LiveView`` (curves and 20 scenes a second), in turns; robot-steps/s
    of each and the ratios to the run without."""
    from l3_bringup.experiments.inprocess import Watch, run_job, scene_tap
    from l3_bringup.reports.live import LiveView

    exp = Experiment(load_experiment("humanoid", {"trials": 10, "target": {"episodes": 1,
                                                  "domain_options": {"episode_s": seconds}}}))  # fmt: skip
    job = exp.target_job("Q-learning")
    runs: dict[str, list[float]] = {"off": [], "hooks": [], "live": []}
    hooks = Watch(lambda label, batch: None, lambda label, shapes: None)
    run_job(replace(job, domain_options={**job.domain_options, "episode_s": 0.2}))  # warm-up
    for _ in range(repeats):
        for name in runs:
            # a view takes each episode of a run once: every served run gets a view of its own
            view = LiveView("bench", {job.label: job.trials}) if name == "live" else None
            watch = view.watch() if view is not None else hooks if name == "hooks" else None
            try:
                on_episodes = None if watch is None else (lambda batch, w=watch: w.episodes(job.label, batch))
                on_step = None if watch is None else scene_tap(lambda shapes, w=watch: w.scene(job.label, shapes),
                                                               watch.scene_trials, 20.0)  # fmt: skip
                t0 = time.perf_counter()
                result = run_job(job, on_episodes=on_episodes, on_step=on_step)
                runs[name].append(float(result.curves.steps.sum()) / (time.perf_counter() - t0))
            finally:
                if view is not None:
                    view.close()
    out = {f"{k}_robot_steps_per_s": spread(v) for k, v in runs.items()}
    off = out["off_robot_steps_per_s"]["median"]
    out["hooks_ratio"] = out["hooks_robot_steps_per_s"]["median"] / off
    out["live_ratio"] = out["live_robot_steps_per_s"]["median"] / off
    log(f"live view: off {fmt_spread(out['off_robot_steps_per_s'], 1e3, 1)} k robot-steps/s; hooks only "
        f"{out['hooks_ratio']:.2f}x; served {out['live_ratio']:.2f}x")  # fmt: skip
    return out


class _Replay:
    """A domain that replays recorded steps of a real one (states, rewards, restarts): what the
    learner costs per robot-step with no simulation under it."""

    def __init__(self, env, steps: int, seed: int = 0):
        rng = np.random.default_rng(seed)
        self.num_trials, self.state_low, self.state_high = env.num_trials, env.state_low, env.state_high
        self._max_steps = env.settings.max_steps  # every trial's episode is truncated there, as the domain's
        self._start = env.reset(seed).states
        self._steps = [env.step(a) for a in rng.integers(0, len(env.action_names), (steps, env.num_trials))]
        self._k = 0

    def reset(self, seed=None, **_):
        from l3_sim.core.domain import ResetResult

        self._k = 0
        return ResetResult(self._start.copy())

    def step(self, actions):
        step = self._steps[self._k % len(self._steps)]
        self._k += 1
        moving = np.asarray(actions) >= 0
        ends = moving & (self._k % self._max_steps == 0)
        return replace(step, rewards=np.where(moving, step.rewards, 0.0), terminated=np.zeros_like(ends),
                       truncated=ends)  # fmt: skip


def humanoid(repeats: int = 3, seconds: float = 10.0) -> dict:
    """Humanoid robot control steps/s (robot-steps: one robot's 20 ms step).

    Headline (``fig8``): Fig. 8's three learners (Q-learning, HAQL, L3-Q with its case
    retrieval), 30 robots each, one episode of ``seconds``, one process each as ``l3 reproduce
    fig8`` runs them on every core: all their robot steps over the slowest learner's time in its
    process (process start-up excluded). Beside it, in turns: one Q-learning learner alone
    (one process, one core), that world with random actions (no learner), and its bare
    ``stepSimulation`` (motors held, no per-robot Python): the reference. Per robot-step beside
    them: the state read (three PyBullet calls a robot) and the learner alone, on a replay of
    recorded steps (``_Replay``: no simulation under it). Issue 32's headline is the share of a
    learner's robot-step that is not physics, 1 - learner / bare (medians).
    """
    from l3_agent.core.job import execute

    small = {
        "trials": 30,
        "source": {"episodes": 100},
        "mapping": {"iterations": 2000, "parallel": 10},
        "target": {"episodes": 1, "domain_options": {"episode_s": seconds}},
        "algorithms": ["Q-learning", "HAQL", "L3-Q"],
    }  # fmt: skip  (the docstring's three, not the variants)
    exp = Experiment(load_experiment("humanoid", small))
    outputs = run_inprocess(exp, progress=False)  # the case bases and mapping L3-Q retrieves from
    mapping = mapping_indices(exp, outputs.mapping)
    jobs = [exp.target_job(label) for label in exp.labels]
    job = jobs[0]
    execute(replace(job, trials=2), make_domain(job.domain, 2, job.seed, **job.domain_options))  # JIT warm-up
    runs: dict[str, list[float]] = {"fig8": [], "learner": [], "domain": [], "physics": [], "read": [],
                                    "learner_alone": []}  # fmt: skip
    for _ in range(repeats):
        timings: dict[str, float] = {}
        curves = inprocess.run_targets(jobs, outputs.case_bases, mapping, progress=False, timings=timings)
        steps = sum(float(c.steps.sum()) for c in curves.values())
        runs["fig8"].append(steps / max(timings[f"target_learning_s/{label}"] for label in curves))
        env = make_domain(job.domain, job.trials, job.seed, **job.domain_options)
        t0 = time.perf_counter()
        result = execute(job, env)
        runs["learner"].append(float(result.curves.steps.sum()) / (time.perf_counter() - t0))
        actions = np.random.default_rng(0).integers(0, len(env.action_names), (200, env.num_trials))
        env.reset(0)
        t0 = time.perf_counter()
        for a in actions:
            env.step(a)
        runs["domain"].append(actions.size / (time.perf_counter() - t0))
        client, substeps = env._client, env.settings.physics_steps
        t0 = time.perf_counter()
        for _ in range(200 * substeps):
            client.stepSimulation()
        runs["physics"].append(200 * env.num_trials / (time.perf_counter() - t0))
        t0 = time.perf_counter()
        for _ in range(200):
            env._measure(range(env.num_trials))
        runs["read"].append(200 * env.num_trials / (time.perf_counter() - t0))
        replay = _Replay(env, 200)
        t0 = time.perf_counter()
        result = execute(job, replay)
        runs["learner_alone"].append(float(result.curves.steps.sum()) / (time.perf_counter() - t0))
        env.close()
    out = {f"{k}_robot_steps_per_s": spread(v) for k, v in runs.items()}
    out["robots_per_world"] = job.trials
    out["learners"] = list(exp.labels)
    us = {k: 1e6 / out[f"{k}_robot_steps_per_s"]["median"] for k in runs if k != "fig8"}
    out["us_per_robot_step"] = {"physics": us["physics"], "state_read": us["read"],
                                "domain_beyond_physics": us["domain"] - us["physics"],
                                "learner_beyond_domain": us["learner"] - us["domain"],
                                "learner_alone": us["learner_alone"], "learner": us["learner"]}  # fmt: skip
    out["non_physics_share"] = 1.0 - us["physics"] / us["learner"]
    log("humanoid robot control steps/s: "
        + "; ".join(f"{k} {fmt_spread(out[f'{k}_robot_steps_per_s'], 1e3, 1)} k" for k in runs))  # fmt: skip
    return out


def meets(name: str, value: float) -> bool:
    op, target = TARGETS[name]
    return value >= target if op == ">=" else value <= target if op == "<=" else value < target


def write_markdown(path: Path, doc: dict, verdicts: list) -> None:
    """The run's figures as the README's benchmark table (median, best, worst, target)."""
    lines = [
        f"Run of {doc['date']}, commit {doc['git_commit'][:8]}, {doc['machine']['cpus']} cores; "
        "median of the runs, best and worst run beside it.",
        "",
        "| figure | median | best | worst | target |",
        "|---|---|---|---|---|",
    ]
    for text, value, sp, key, how, ok in verdicts:
        op, target = TARGETS[key]
        if sp is None:
            best = worst = "–"
            shown = f"{value:,.3g}"
        else:
            scale, digits, unit = how
            shown, best, worst = (f"{v / scale:.{digits}f}{unit}" for v in (value, sp["best"], sp["worst"]))
        lines.append(f"| {text} | {shown} | {best} | {worst} | {op} {target:g} ({'met' if ok else 'missed'}) |")
    one = doc["one_core"]
    if "cpp_steps_per_s" in one:

        def row(text: str, d: dict) -> str:
            return f"| {text} | {d['median'] / 1e3:.0f} k | {d['best'] / 1e3:.0f} k | {d['worst'] / 1e3:.0f} k | – |"

        lines += [
            row("one trial on one core: the engine, steps/s", one["engine_steps_per_s"]),
            row("one trial on one core: our C++ build (`bench/cpp`, g++ -O2), steps/s", one["cpp_steps_per_s"]),
            row(f"that C++ on {one['cores']} cores at once (summed), steps/s", one["cpp_all_cores_steps_per_s"]),
            f"| 30 trials on {one['cores']} cores / that C++ on {one['cores']} cores (medians) | "
            f"{doc['ratios']['sarsa_30_trials_vs_cpp_all_cores']:.2f} | – | – | – |",
        ]
    for text, d, scale, unit in (
        ("humanoid, one Q-learning learner alone (30 robots, one core), robot steps/s",
         doc["humanoid"]["learner_robot_steps_per_s"], 1e3, " k"),
        ("humanoid, 30 robots in one world: the domain alone (random actions), robot steps/s",
         doc["humanoid"]["domain_robot_steps_per_s"], 1e3, " k"),
        ("humanoid: the same world's bare stepSimulation (motors held), robot steps/s",
         doc["humanoid"]["physics_robot_steps_per_s"], 1e3, " k"),
        ("Acrobot, Q-learning on the batch engine, 30 trials, agent-steps/s", doc["acrobot"]["agent_steps_per_s"],
         1e3, " k"),
        ("gymnasium Acrobot-v1 alone (one env, Python), env steps/s", doc["acrobot"]["gymnasium_env_steps_per_s"],
         1e3, " k"),
        ("gym:CartPole-v1, Q-learning in-process (lockstep runner), 30 trials, agent-steps/s",
         doc["gym_cartpole"]["inprocess_agent_steps_per_s"], 1e3, " k"),
        ("gymnasium CartPole-v1 alone (one env, Python), env steps/s", doc["gym_cartpole"]["gymnasium_env_steps_per_s"],
         1e3, " k"),
        ("humanoid, one lockstep job (10 robots), robot steps/s without a live view",
         doc["live_view"]["off_robot_steps_per_s"], 1e3, " k"),
        ("the same served to a live view (l3 run --live), robot steps/s", doc["live_view"]["live_robot_steps_per_s"],
         1e3, " k"),
        *((("gym:CartPole-v1, the same through the node graph, agent-steps/s",
            doc["graph"]["gym_cartpole_agent_steps_per_s"], 1e3, " k"),) if "graph" in doc else ()),
    ):  # fmt: skip
        lines.append(f"| {text} | {d['median'] / scale:.1f}{unit} | {d['best'] / scale:.1f}{unit} | "
                     f"{d['worst'] / scale:.1f}{unit} | – |")  # fmt: skip
    b = doc["humanoid"]["us_per_robot_step"]
    lines.append(
        "| humanoid µs per robot-step (medians): bare physics / state read / domain beyond physics / learner "
        f"beyond the domain / learner alone on replayed steps | {b['physics']:.1f} / {b['state_read']:.1f} / "
        f"{b['domain_beyond_physics']:.1f} / {b['learner_beyond_domain']:.1f} / {b['learner_alone']:.1f} | – | – | – |"
    )
    r = doc["ratios"]
    lines.append(
        f"| per core: SARSA(λ) / L3-SARSA(λ) over the authors' one-core C++ figure (420 k / 305 k steps/s) | "
        f"{r['sarsa_per_core_vs_authors_cpp_figure']:.2f} / {r['l3_per_core_vs_authors_cpp_figure']:.2f} | – | – | – |"
    )
    path.write_text("\n".join(lines) + "\n")


@dataclass(frozen=True)
class Sizes:
    """How much each figure runs: the full benchmark, ``--quick`` and ``--smoke`` (every figure's
    code path at tiny sizes, for the suite: its figures mean nothing)."""

    repeats: int
    cpp_episodes: int
    case_sizes: tuple[int, ...]
    case_repeats: int
    acrobot_episodes: int
    cartpole_episodes: int
    live_seconds: float
    table2_overrides: dict
    table2_reruns: int
    humanoid_seconds: float
    graph: tuple[int, int, int, int]  # rounds, episodes per run, steps per episode, service calls
    ray_flag: str


SIZES = {
    "full": Sizes(3, 300, (500, 10_000, 100_000, 1_000_000), 2000, 300, 60, 6.0, {"target": {"episodes": 1000}}, 2,
                  120.0, (5, 2, 1500, 1000), ""),
    "quick": Sizes(2, 300, (500, 10_000, 100_000), 500, 100, 60, 6.0, {"target": {"episodes": 100}}, 1, 20.0,
                   (3, 2, 1500, 300), "--quick"),
    "smoke": Sizes(1, 5, (500, 100_000), 20, 3, 3, 0.5, {"trials": 2, "source": {"episodes": 3},
                   "mapping": {"iterations": 2000}, "target": {"episodes": 3}}, 1, 0.5, (1, 1, 50, 10), "--smoke"),
}  # fmt: skip
SECTIONS = ("one_core", "mapping", "queries", "acrobot", "cartpole", "live", "table2", "humanoid", "graph")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    size = parser.add_mutually_exclusive_group()
    size.add_argument("--quick", action="store_true", help="100 target episodes, fewer repeats")
    size.add_argument("--smoke", action="store_true", help="every figure's code path at tiny sizes (the suite's check)")
    parser.add_argument("--no-graph", action="store_true", help="skip the ROS graph figures")
    parser.add_argument(
        "--graph-only", action="store_true", help="only the ROS graph figures, printed; nothing written"
    )
    parser.add_argument("--only", metavar="SECTION[,SECTION]", help=f"only these sections ({', '.join(SECTIONS)}), "
                        "their figures printed as JSON; nothing written")  # fmt: skip
    parser.add_argument("--out", type=Path, default=HERE / "latest.json")
    args = parser.parse_args(argv)
    z = SIZES["smoke" if args.smoke else "quick" if args.quick else "full"]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    if args.graph_only:
        g = graph(*z.graph)
        for key, value, sp in (("graph_tick_ratio", g["tick_ratio"], g["tick_ratio_spread"]),
                               ("graph_recorder_tick_ratio", g["recorder_ratio_spread"]["median"],
                                g["recorder_ratio_spread"])):  # fmt: skip
            op, target = TARGETS[key]
            verdict = "met" if meets(key, value) else "missed"
            print(
                f"{key}: {value:.2f} (best {sp['best']:.2f}, worst {sp['worst']:.2f}); target {op} {target} ({verdict})"
            )
        return 0
    sections = {
        "one_core": lambda: side_by_side(z.cpp_episodes, z.repeats),
        "mapping": lambda: mapping_time(1 if args.smoke else 5),
        "queries": lambda: case_queries(list(z.case_sizes), z.case_repeats),
        "acrobot": lambda: acrobot(z.repeats, z.acrobot_episodes),
        "cartpole": lambda: gymnasium_cartpole(z.repeats, z.cartpole_episodes),
        "live": lambda: live_view(z.repeats, z.live_seconds),
        "table2": lambda: in_own_process(table2, z.table2_overrides, z.table2_reruns),
        "humanoid": lambda: humanoid(z.repeats, z.humanoid_seconds),
        "graph": lambda: graph(*z.graph),
    }
    if args.only:
        chosen = args.only.split(",")
        unknown = sorted(set(chosen) - set(sections))
        if unknown:
            parser.error(f"unknown section(s) {unknown}; expected some of {sorted(sections)}")
        for name in chosen:
            print(json.dumps({name: sections[name]()}, indent=1, ensure_ascii=False, default=float))
        return 0

    log("side by side with C++, one trial on one core ...")
    one_core = sections["one_core"]()
    log("Hebbian mapping, 100k iterations ...")
    map_s = sections["mapping"]()
    log("case queries ...")
    queries = sections["queries"]()
    log("Experiment 2: the Acrobot and the humanoid ...")
    acro = sections["acrobot"]()
    log("a gymnasium environment as a domain: CartPole-v1 ...")
    cartpole = sections["cartpole"]()
    log("the live view's cost ...")
    live = sections["live"]()
    episodes = z.table2_overrides["target"]["episodes"]
    log(f"Table-2 experiment, {episodes} target episodes ...")
    t2 = sections["table2"]()  # (its own process: its own peak RSS)
    hum = sections["humanoid"]()
    g = {} if args.no_graph else sections["graph"]()
    log("an experiment's trials as Ray shards (bench/ray_shards.py, its own process and table) ...")
    ray_out = args.out.with_name("ray_shards.json") if args.smoke else HERE / "ray_shards.json"
    subprocess.run([sys.executable, str(HERE / "ray_shards.py"), *([z.ray_flag] if z.ray_flag else []),
                    "--out", str(ray_out)], check=True)  # fmt: skip

    sarsa_spread = t2["learners"]["SARSA(λ)"]["spread_steps_per_s"]
    l3_spread = t2["learners"]["L3-SARSA(λ)"]["spread_steps_per_s"]
    sarsa, l3 = sarsa_spread["median"], l3_spread["median"]
    cpp = one_core.get("cpp_steps_per_s", {}).get("median")
    cpp_all = one_core.get("cpp_all_cores_steps_per_s", {}).get("median")
    cores = one_core["cores"]
    doc = {
        "machine": {
            "cpus": os.cpu_count(),
            "processor": platform.processor() or platform.machine(),
            "python": platform.python_version(),
            "node": platform.node(),
        },
        "git_commit": git_commit(),
        "date": time.strftime("%Y-%m-%d %H:%M:%S %Z"),
        "target_episodes": episodes,
        "headline": "median of the runs; best and worst beside it in each *_spread",
        "mc3d_sarsa_steps_per_s": sarsa,
        "mc3d_sarsa_steps_per_s_spread": sarsa_spread,
        "mc3d_l3_steps_per_s": l3,
        "mc3d_l3_steps_per_s_spread": l3_spread,
        "table2_wall_s": t2["wall_s"],
        "table2": t2,
        "peak_rss_mib": t2["peak_rss_mib"],
        "case_query_p50_us": {m: q["p50_us"] for m, q in queries.items()},
        "case_query_p99_us": {m: q["p99_us"] for m, q in queries.items()},
        "mapping_100k_s": map_s["median"],
        "mapping_100k_s_spread": map_s,
        "one_core": one_core,
        "acrobot_steps_per_s": acro["agent_steps_per_s"]["median"],
        "acrobot": acro,
        "gym_cartpole": cartpole,
        "live_view": live,
        "humanoid_control_steps_per_s": hum["fig8_robot_steps_per_s"]["median"],
        "humanoid": hum,
        "ratios": {
            # like with like: the 30 trials on every core over the C++ learner on every core
            "sarsa_30_trials_vs_cpp_all_cores": sarsa / cpp_all if cpp_all else None,
            "engine_vs_cpp_one_core": one_core["engine_steps_per_s"]["median"] / cpp if cpp else None,
            # the authors' figure is one core: per core of ours against it
            "sarsa_per_core_vs_authors_cpp_figure": sarsa / cores / AUTHORS_CPP_STEPS_PER_S["sarsa"],
            "l3_per_core_vs_authors_cpp_figure": l3 / cores / AUTHORS_CPP_STEPS_PER_S["l3"],
            "case_query_1e5_over_500": queries["100000"]["p50_us"] / queries["500"]["p50_us"],
        },
    }
    if g:
        doc.update(graph_ticks_per_s=g["ticks_per_s"], graph_floor_roundtrips_per_s=g["floor_roundtrips_per_s"],
                   graph=g)  # fmt: skip
        doc["ratios"]["graph_tick_ratio"] = g["tick_ratio"]
        doc["ratios"]["graph_recorder_tick_ratio"] = g["recorder_ratio_spread"]["median"]
        doc["ratios"]["service_query_over_empty"] = g["service_query_p50_us"] / g["service_empty_p50_us"]
    args.out.write_text(json.dumps(doc, indent=2, ensure_ascii=False) + "\n")

    # (what, median, its spread or None, target key, how to print the spread)
    rows = [
        ("MC3D SARSA(λ) agent-steps/s, 30 trials", sarsa, sarsa_spread, "mc3d_sarsa_steps_per_s", (1e6, 2, " M")),
        ("MC3D L3-SARSA(λ) agent-steps/s, 30 trials", l3, l3_spread, "mc3d_l3_steps_per_s", (1e6, 2, " M")),
        (f"Table-2 experiment wall s ({episodes} target episodes)", t2["wall_s"], None, "table2_wall_s", None),
        ("peak RSS MiB", t2["peak_rss_mib"], None, "peak_rss_mib", None),
        ("Hebbian mapping 100k iterations s", map_s["median"], map_s, "mapping_100k_s", (1e-3, 0, " ms")),
        (
            "humanoid robot control steps/s, Fig. 8's 3 learners x 30 robots, all cores",
            hum["fig8_robot_steps_per_s"]["median"],
            hum["fig8_robot_steps_per_s"],
            "humanoid_control_steps_per_s",
            (1e3, 1, " k"),
        ),
        (
            "humanoid non-physics share of a learner's robot-step (1 - learner / bare, one core, 30 robots)",
            hum["non_physics_share"],
            None,
            "humanoid_non_physics_share",
            None,
        ),
    ]
    for m in ("500", "1000000"):
        if m in queries:
            rows.append((f"case query p50 us at {int(m):,} cases", queries[m]["p50_us"], None,
                         f"case_query_p50_us_{m}", None))  # fmt: skip
    if g:
        rows.append(("graph ticks/s over raw round trips/s", doc["ratios"]["graph_tick_ratio"],
                     g["tick_ratio_spread"], "graph_tick_ratio", (1.0, 2, "")))  # fmt: skip
        rows.append(("graph ticks/s with the recorder over without it", doc["ratios"]["graph_recorder_tick_ratio"],
                     g["recorder_ratio_spread"], "graph_recorder_tick_ratio", (1.0, 2, "")))  # fmt: skip
        rows.append(("case query over the service / empty call, p50", doc["ratios"]["service_query_over_empty"],
                     None, "service_query_over_empty", None))  # fmt: skip
    verdicts = [(text, value, sp, key, how, meets(key, value)) for text, value, sp, key, how in rows]
    print("headline: the median of the runs; (best, worst run) beside it")
    for text, value, sp, key, how, ok in verdicts:
        op, target = TARGETS[key]
        extra = ""
        if sp is not None:
            scale, digits, unit = how
            extra = f"   (best {sp['best'] / scale:.{digits}f}{unit}, worst {sp['worst'] / scale:.{digits}f}{unit})"
        print(f"{text:<58} {value:>14,.3f}   {'meets' if ok else 'MISSES'} target {op} {target:g}{extra}")
    for m, q in queries.items():
        print(f"{'case query p50 / p99 us at ' + m + ' cases':<58} {q['p50_us']:>7.1f} / {q['p99_us']:.1f}")
    if g:
        print(f"{'graph ticks/s (30 trials/tick); raw round trips/s':<58} {g['ticks_per_s']:>8.0f}; "
              f"{g['floor_roundtrips_per_s']:.0f}")  # fmt: skip
        print(f"{'service query p50 us; empty call p50 us':<58} {g['service_query_p50_us']:>8.0f}; "
              f"{g['service_empty_p50_us']:.0f}")  # fmt: skip
    r = doc["ratios"]
    if cpp:
        print(f"{'one trial on one core: engine / our C++ (g++ -O2), k steps/s':<58} "
              f"{fmt_spread(one_core['engine_steps_per_s'], 1e3)} / {fmt_spread(one_core['cpp_steps_per_s'], 1e3)}"
              f" = {r['engine_vs_cpp_one_core']:.2f}")  # fmt: skip
        print(f"{f'30 trials / the same C++ on {cores} cores at once':<58} "
              f"{sarsa / 1e3:.0f} k / {fmt_spread(one_core['cpp_all_cores_steps_per_s'], 1e3)} k = "
              f"{r['sarsa_30_trials_vs_cpp_all_cores']:.2f}")  # fmt: skip
    print(
        f"{'humanoid robot steps/s: domain alone; bare stepSimulation':<58} "
        f"{fmt_spread(hum['domain_robot_steps_per_s'], 1e3, 1)} k; "
        f"{fmt_spread(hum['physics_robot_steps_per_s'], 1e3, 1)} k"
    )
    print(
        f"{'Acrobot agent-steps/s (30 trials, engine); gymnasium env':<58} "
        f"{fmt_spread(acro['agent_steps_per_s'], 1e3)} k; {fmt_spread(acro['gymnasium_env_steps_per_s'], 1e3)} k"
    )
    per_core = r["sarsa_per_core_vs_authors_cpp_figure"], r["l3_per_core_vs_authors_cpp_figure"]
    print(f"per core, against the authors' one-core C++ figure (420 k/s SARSA, 305 k/s L3; issue 5, not run "
          f"here): {per_core[0]:.2f}x, {per_core[1]:.2f}x")  # fmt: skip
    write_markdown(args.out.with_suffix(".md"), doc, verdicts)
    missed = [text for text, *_, ok in verdicts if not ok]
    print(
        f"targets: {len(verdicts) - len(missed)} of {len(verdicts)} met"
        + (f"; missed: {'; '.join(missed)}" if missed else "")
    )
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
