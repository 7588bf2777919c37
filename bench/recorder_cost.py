"""Which of the recorder's subscriptions costs the lockstep its ticks (README, Benchmarks).

    python bench/recorder_cost.py --rounds 6 --variants all,none,agent,observers,record,record-nothing

Launches the graph, then per round and variant runs a SARSA(λ) job (30 trials, 2 episodes
of up to 3000 steps) with a recorder subscribed to the variant's topics, between runs without
one, and prints per variant the median of (ticks/s with) / mean(ticks/s of the runs either
side). In this process (a recorder node spinning in a thread, ``recorder.start_recorder``):
``all`` (every topic of the graph), ``none`` (a recorder node subscribed to nothing),
``agent`` (the agent's topics), ``observers`` (the target simulator's ``state``, ``action``
and ``markers``). As a process of its own (``l3 record``, as ``l3 demo`` and ``make bench``
run it): ``record`` (its default selection), ``record-all`` (every topic, markers at 5 a
second), ``record-nothing`` (an include that matches no topic), ``record-agent`` (the agent's
topics), ``record-observers`` (the target simulator's). The recorder settles 1.5 s before
each run.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

IN_PROCESS = {"all": "bench", "none": "nothing", "agent": "bench/agent", "observers": "bench/target"}
RECORD = {"record": [], "record-all": ["--include", "."], "record-nothing": ["--include", "^$"],
          "record-agent": ["--include", "^agent/"], "record-observers": ["--include", "^target/"]}  # fmt: skip


def main() -> None:
    import rclpy

    from l3_bringup.experiments.graph import GraphClient, launch_graph
    from l3_bringup.experiments.settings import Experiment, load_experiment
    from l3_bringup.recording.record import RecorderProcess
    from l3_bringup.recording.recorder import BagWriter, start_recorder

    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--rounds", type=int, default=6)
    parser.add_argument("--variants", default="all,none")
    args = parser.parse_args()
    variants = args.variants.split(",")
    unknown = sorted(set(variants) - set(IN_PROCESS) - set(RECORD))
    if unknown:
        parser.error(f"unknown variant(s) {unknown}; known: {sorted(IN_PROCESS) + sorted(RECORD)}")
    rclpy.init()
    with tempfile.TemporaryDirectory() as logs, launch_graph("bench", Path(logs)):
        client = GraphClient("bench")
        try:
            client.wait_for_graph()
            job = Experiment(load_experiment("mountain_car")).target_job("SARSA(λ)")
            warm = replace(job, episodes=1, domain_options={**job.domain_options, "max_steps": 20})
            client.run_job("warm", "target", warm)
            job = replace(job, episodes=2, domain_options={**job.domain_options, "max_steps": 3000})

            def rate(label: str) -> float:
                result = client.run_job(label, "target", job)
                return int(np.asarray(result["curves"]["steps"]).sum(axis=1).max()) / result["learning_s"]

            def recorded(label: str, variant: str) -> float:
                bag = Path(logs) / f"bag-{label}"
                if variant in IN_PROCESS:
                    _, stop = start_recorder(IN_PROCESS[variant], BagWriter(bag, {}))
                else:
                    recorder = RecorderProcess("bench", ["--out", str(bag), *RECORD[variant]],
                                               Path(logs) / f"recorder-{label}.log").start(60)  # fmt: skip
                    stop = recorder.stop
                time.sleep(1.5)
                try:
                    return rate(label)
                finally:
                    stop()

            ratios: dict[str, list[float]] = {v: [] for v in variants}
            before = rate("first")
            for k in range(args.rounds):
                for v in variants:
                    with_it = recorded(f"{v}-{k}", v)
                    after = rate(f"without-{v}-{k}")
                    ratios[v].append(with_it / ((before + after) / 2))
                    before = after
                print(f"round {k + 1}/{args.rounds}: " + ", ".join(f"{v} {ratios[v][-1]:.2f}" for v in variants),
                      flush=True)  # fmt: skip
            for v, r in ratios.items():
                print(f"{v}: median {np.median(r):.3f} (best {max(r):.2f}, worst {min(r):.2f})")
        finally:
            client.destroy()
            rclpy.try_shutdown()


if __name__ == "__main__":
    main()
