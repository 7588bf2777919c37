"""What running an experiment's trials as Ray shards costs, and what a second worker gives.

    python bench/ray_shards.py            # writes bench/ray_shards.json and bench/ray_shards.md
    python bench/ray_shards.py --quick    # fewer repeats, a shorter humanoid episode

``make bench`` runs it too. All on this machine, in turns, ``repeats`` runs of each (the median
the headline, the best and the worst beside it):

  * the shard overhead (driver -> task -> result): a mountain-car target stage of near-zero
    work (episodes of one step) run in process and on a local Ray cluster of two one-CPU
    worker nodes (``ray.cluster_utils.Cluster``), per shard with one trial in each shard, and
    per episode with two shards of many episodes;
  * Fig. 8's target stage (Q-learning, HAQL, L3-Q on ``trials`` robots for one episode of
    ``episode_s``) on a cluster of one and of two one-CPU worker nodes (the head holds no CPU),
    beside the same stage in process on one and on two threads: robot-steps per second of the
    target stage's wall time. Both worker nodes are processes on this machine, so two workers
    here share its two cores with the driver and the Ray processes.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from bench import fmt_spread, spread  # noqa: E402
from l3_bringup.experiments.cluster import RayCluster, run_on_ray  # noqa: E402
from l3_bringup.experiments.settings import Experiment, load_experiment  # noqa: E402
from l3_bringup.experiments.stages import run_inprocess  # noqa: E402
from l3_bringup.provenance import git_commit  # noqa: E402

FIG8_LEARNERS = ("Q-learning", "HAQL", "L3-Q")
# the source and mapping stages only have to give the target stage its 500 cases and a mapping
SMALL_SOURCE = {"source": {"episodes": 300, "domain_options": {"max_steps": 2000}}, "mapping": {"iterations": 2000}}
TINY_SOURCE = {"source": {"episodes": 3, "domain_options": {"max_steps": 200}}, "mapping": {"iterations": 500}}


class _Workers:
    """A Ray cluster on this machine: a head without CPUs and ``n`` one-CPU worker nodes."""

    def __init__(self, n: int):
        self.n = n

    def __enter__(self) -> str:
        import ray
        from ray.cluster_utils import Cluster

        self.cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": 0})
        for _ in range(self.n):
            self.cluster.add_node(num_cpus=1)
        self.cluster.wait_for_nodes()
        ray.init(address=self.cluster.address, include_dashboard=False, log_to_driver=False)
        return self.cluster.address

    def __exit__(self, *exc) -> None:
        import ray

        ray.shutdown()
        self.cluster.shutdown()


def _target_s(exp: Experiment, address: str | None, shards: int | None = None, workers: int | None = None) -> float:
    """The target stage's wall seconds of one run of ``exp``: on Ray at ``address``, else in process."""
    with tempfile.TemporaryDirectory() as tmp:
        if address is None:
            outputs = run_inprocess(exp, workers=workers, progress=False)
        else:
            outputs = run_on_ray(exp, RayCluster(address, shards=shards), Path(tmp), progress=False)
    return outputs.timings["target_learning_s"]


def overhead(repeats: int, episodes: int = 5000) -> dict:
    """Seconds per shard (one trial per shard) and microseconds per episode that Ray adds to a
    mountain-car target stage of one-step episodes, against the same stage in process."""
    base = {"trials": 16, "source": {"episodes": 5, "domain_options": {"max_steps": 200}},
            "casebase": {"num_cases": 50}, "mapping": {"iterations": 2000},
            "algorithms": {"SARSA(λ)": {"heuristic": {"type": "none"}}}}  # fmt: skip
    per_trial = Experiment(load_experiment("mountain_car", {**base, "target": {"episodes": 1,
                                           "domain_options": {"max_steps": 1}}}))  # fmt: skip
    per_episode = Experiment(load_experiment("mountain_car", {**base, "trials": 2, "target": {
        "episodes": episodes, "domain_options": {"max_steps": 1}}}))  # fmt: skip
    runs: dict[str, list[float]] = {k: [] for k in ("trial_local", "trial_ray", "episode_local", "episode_ray")}
    with _Workers(2) as address:
        _target_s(per_trial, address, shards=16)  # warm-up: workers started, code imported
        for _ in range(repeats):
            runs["trial_local"].append(_target_s(per_trial, None, workers=2))
            runs["trial_ray"].append(_target_s(per_trial, address, shards=16))
            runs["episode_local"].append(_target_s(per_episode, None, workers=2))
            runs["episode_ray"].append(_target_s(per_episode, address, shards=2))
    trial = [(r - loc) / 16 for r, loc in zip(runs["trial_ray"], runs["trial_local"], strict=True)]
    episode = [(r - loc) / (2 * episodes) * 1e6 for r, loc in zip(runs["episode_ray"], runs["episode_local"],
                                                                     strict=True)]  # fmt: skip
    return {"per_shard_s": spread(trial, higher_is_better=False),
            "per_episode_us": spread(episode, higher_is_better=False),
            **{f"{k}_s": spread(v, higher_is_better=False) for k, v in runs.items()}}  # fmt: skip


def fig8_target(repeats: int, trials: int, episode_s: float, source: dict = SMALL_SOURCE) -> dict:
    """Robot-steps/s of Fig. 8's target stage on 1 and 2 one-CPU Ray workers and in process on
    1 and 2 threads, in turns."""
    settings = load_experiment("humanoid", {**source, "trials": trials, "target": {
        "episodes": 1, "domain_options": {"episode_s": episode_s}}})  # fmt: skip
    settings["algorithms"] = {label: settings["algorithms"][label] for label in FIG8_LEARNERS}
    exp = Experiment(settings)
    steps = len(FIG8_LEARNERS) * trials * round(episode_s / 0.02)
    runs: dict[str, list[float]] = {k: [] for k in ("ray_1", "ray_2", "local_1", "local_2")}
    for _ in range(repeats):
        for n in (1, 2):
            with _Workers(n) as address:
                runs[f"ray_{n}"].append(steps / _target_s(exp, address))
            runs[f"local_{n}"].append(steps / _target_s(exp, None, workers=n))
    out = {f"{k}_robot_steps_per_s": spread(v) for k, v in runs.items()}
    out["robot_steps"] = steps
    out["ray_2_over_ray_1"] = out["ray_2_robot_steps_per_s"]["median"] / out["ray_1_robot_steps_per_s"]["median"]
    return out


def markdown(doc: dict) -> str:
    o, f = doc["overhead"], doc["fig8_target"]
    full = 216e6  # Fig. 8's target stage: 3 learners x 30 trials x 400 episodes x 6000 steps
    per_cpu = f["ray_2_robot_steps_per_s"]["median"] / 2  # two workers share this machine's two cores
    lines = [
        f"Run of {doc['date']}, commit {doc['git_commit'][:8]}, {doc['machine']['cpus']} cores "
        f"(`python bench/ray_shards.py{' --quick' if doc['quick'] else ''}`); median of "
        f"{doc['repeats']} runs, best and worst beside it.",
        "",
        "| figure | median | best | worst |",
        "|---|---|---|---|",
        f"| shard overhead per shard (one trial each, 16 shards on 2 workers), s | {o['per_shard_s']['median']:.3f} | "
        f"{o['per_shard_s']['best']:.3f} | {o['per_shard_s']['worst']:.3f} |",
        f"| shard overhead per episode (2 shards of {doc['overhead_episodes']} one-step episodes), µs | "
        + " | ".join(f"{o['per_episode_us'][k]:.1f}" for k in ("median", "best", "worst"))
        + " |",
    ]
    for key, text in (("local_1", "in process, --workers 1 (the jobs in turn)"),
                      ("local_2", "in process, --workers 2 (a process per job)"),
                      ("ray_1", "Ray, 1 worker (1 CPU)"), ("ray_2", "Ray, 2 workers (1 CPU each)")):  # fmt: skip
        d = f[f"{key}_robot_steps_per_s"]
        lines.append(
            f"| Fig. 8 target stage ({f['trials']} robots × 3 learners, {f['episode_s']:g} s), {text}, "
            "robot-steps/s | " + " | ".join(f"{d[k] / 1e3:.1f} k" for k in ("median", "best", "worst")) + " |"
        )
    lines += [
        "",
        f"Two workers over one: {f['ray_2_over_ray_1']:.2f}× (both workers, the driver and Ray's own processes "
        f"share this machine's two cores; in process, two cores give "
        f"{f['local_2_robot_steps_per_s']['median'] / f['local_1_robot_steps_per_s']['median']:.2f}× one). At the "
        f"two workers' rate per CPU ({per_cpu / 1e3:.1f} k robot-steps/s), Fig. 8's full target stage (216 M "
        "robot-steps) would take about "
        + ", ".join(
            f"{full / per_cpu / (k * 8) / 60:.0f} min on {k} machine{'s' if k > 1 else ''} of 8 CPUs" for k in (1, 2, 4)
        )
        + ", if the rate per CPU holds (30 trials: at most 30 busy CPUs per learner).",
    ]
    return "\n".join(lines) + "\n"


def measure(quick: bool = False, smoke: bool = False) -> dict:
    """Both figures; ``quick``: fewer repeats and robots; ``smoke``: every code path at tiny sizes."""
    import platform

    repeats = 1 if smoke else 2 if quick else 3
    trials, episode_s = (2, 0.5) if smoke else (4, 20.0) if quick else (10, 120.0)
    episodes = 50 if smoke else 5000
    doc = {"date": time.strftime("%Y-%m-%d %H:%M:%S %Z"), "git_commit": git_commit(), "quick": quick,
           "smoke": smoke, "repeats": repeats, "overhead_episodes": episodes,
           "machine": {"cpus": os.cpu_count(), "processor": platform.processor() or platform.machine()}}  # fmt: skip
    print("ray shards: overhead ...", file=sys.stderr, flush=True)
    doc["overhead"] = overhead(repeats, episodes)
    print("ray shards: Fig. 8's target stage on 1 and 2 workers ...", file=sys.stderr, flush=True)
    doc["fig8_target"] = {
        "trials": trials,
        "episode_s": episode_s,
        **fig8_target(repeats, trials, episode_s, TINY_SOURCE if smoke else SMALL_SOURCE),
    }
    f = doc["fig8_target"]
    print(f"ray shards: overhead {fmt_spread(doc['overhead']['per_shard_s'], 1e-3)} ms per shard, "
          f"{fmt_spread(doc['overhead']['per_episode_us'], 1, 1)} us per episode; Fig. 8 target: 1 worker "
          f"{fmt_spread(f['ray_1_robot_steps_per_s'], 1e3, 1)} k, 2 workers "
          f"{fmt_spread(f['ray_2_robot_steps_per_s'], 1e3, 1)} k robot-steps/s", file=sys.stderr)  # fmt: skip
    return doc


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    size = parser.add_mutually_exclusive_group()
    size.add_argument("--quick", action="store_true", help="2 repeats, 4 robots for 20 s")
    size.add_argument("--smoke", action="store_true", help="1 repeat, 2 robots for 0.5 s (the suite's check)")
    parser.add_argument("--out", type=Path, default=HERE / "ray_shards.json")
    args = parser.parse_args(argv)
    doc = measure(args.quick, args.smoke)
    args.out.write_text(json.dumps(doc, indent=2, ensure_ascii=False) + "\n")
    text = markdown(doc)
    args.out.with_suffix(".md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
