"""Run an experiment: the three L3 stages and the target learners, on a backend.

``run_inprocess`` calls the package cores directly (``inprocess``: the batch engine, parallel
processes); ``run_graph`` drives the ROS 2 nodes (``graph``), with learners that say
``backend: inprocess`` on the cores beside it. Both return the same ``RunOutputs``, which
``l3_bringup.reports.run_folder.write_run`` turns into a run folder.
"""

from __future__ import annotations

import functools
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from l3_agent.core.runner import LearningCurves
from l3_bringup.experiments.errors import UsageError
from l3_bringup.experiments.outputs import RunOutputs, assemble_outputs, learned_state_mapping, value_baselines
from l3_bringup.experiments.settings import Experiment, deep_merge


@dataclass(frozen=True)
class Placement:
    """Where an experiment's stages run (``run_experiment``): in this process on ``workers``
    threads or processes (None: one per core), or with ``ray`` (a ``cluster.RayCluster``) as
    shards over a Ray cluster; ``resume``: the run folder of an interrupted run on Ray to finish;
    ``runs_dir``: where a new run folder is made."""

    workers: int | None = None
    ray: object | None = None
    resume: Path | None = None
    runs_dir: Path = Path("runs")


HERE = Placement()  # this process, every core


def run_experiment(exp: Experiment, run_dir, *, workers: int | None = None, progress: bool = True, watch=None,
                   ray=None, resume: bool = False) -> tuple[RunOutputs, str]:  # fmt: skip
    """The stages in this process (``run_inprocess``), or with ``ray`` (a ``cluster.RayCluster``)
    as shards over a Ray cluster (``cluster.run_on_ray``, finished shards kept in ``run_dir``;
    ``resume``: run only those missing). Returns the outputs and the backend's name."""
    if ray is None:
        if resume:
            raise UsageError("--resume continues a run on Ray (--ray ADDRESS): a run in one process keeps no shards")
        return run_inprocess(exp, workers=workers, progress=progress, watch=watch), "inprocess"
    if watch is not None:
        raise UsageError("--live serves a run in this process; a run on Ray shows its progress bars")
    from l3_bringup.experiments.cluster import run_on_ray

    compile_here = functools.partial(compile_kernels, exp)
    return run_on_ray(exp, ray, run_dir, progress=progress, resume=resume, compile_here=compile_here), "ray"


def run_inprocess(exp: Experiment, *, workers: int | None = None, progress: bool = True, watch=None) -> RunOutputs:
    """The stages in this process (``inprocess``); ``watch`` (``inprocess.Watch``) sees every
    job's episodes and, on the lockstep runner, its scene as they run."""
    return assemble_outputs(*_learn_inprocess(exp, workers, progress, watch))


def compile_kernels(exp: Experiment) -> None:
    """Learn ``exp``'s stages at their smallest in this process (one trial, one episode per
    job, the mapping at one batch of ``parallel`` draws), the results dropped: numba compiles
    every kernel the full run's shards call, with the same types, into this machine's cache
    (``NUMBA_CACHE_DIR``), where Ray workers on this machine load them instead of each compiling
    them again (``cluster.run_on_ray``'s ``compile_here``)."""
    s = exp.settings
    case_trial = s["source"].get("case_trial", -1)  # (a trial index must lie in the one trial)
    smallest = {
        "trials": 1,
        "source": {"episodes": 1, "case_trial": case_trial if isinstance(case_trial, str) else -1},
        "target": {"episodes": 1},
        "mapping": {"iterations": int(s["mapping"].get("parallel") or 1)},
    }
    _learn_inprocess(Experiment(deep_merge(exp.settings, smallest)), 1, False, None)


def _learn_inprocess(exp: Experiment, workers: int | None, progress: bool, watch) -> tuple:
    """The stages' results in this process, as ``assemble_outputs`` takes them."""
    from l3_bringup.experiments import inprocess

    s = exp.settings
    timings = {}
    t0 = time.perf_counter()
    source = inprocess.run_source(
        exp.source_job(exp.constructions()), s["source"]["domain"], progress=progress, workers=workers, watch=watch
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
    learned = learned_state_mapping(exp, timings)
    t0 = time.perf_counter()
    transfers, record = value_baselines(exp, source, mapping.target_to_source)
    jobs = [exp.target_job(label, transfers, learned) for label in exp.labels]
    curves = inprocess.run_targets(
        jobs, source.case_bases, mapping.target_to_source, workers=workers, progress=progress, timings=timings,
        watch=watch,
    )  # fmt: skip
    timings["target_learning_s"] = time.perf_counter() - t0
    return exp, source, mapping, jobs, curves, timings, record, learned


def run_graph(exp: Experiment, client, *, workers: int | None = None, progress: bool = True,
              on_inprocess: Callable[[str, LearningCurves], None] | None = None) -> RunOutputs:  # fmt: skip
    """The stages through the node graph (``client``: a connected ``GraphClient``).

    Target learners whose settings say ``backend: inprocess`` run on the cores instead
    (the graph == batch test shows both give identical episodes; the graph's per-tick cost
    makes long no-transfer baselines slow there); so does the source stage with
    ``source.backend: inprocess`` (the Acrobot's first episodes run to the 20 000-step cap),
    whose case bases are then inserted into the case-base node for the graph's learners.
    The in-process learners run before the graph's; ``on_inprocess(label, curves)`` is called
    as each one ends (the demo writes it into its bag then).
    """
    from l3_bringup.experiments import inprocess
    from l3_bringup.experiments.graph import curves_of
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
    case_bases = {b.name: client.case_base(b.name) for b in job.build_cases}
    timings["source_learning_and_case_acquisition_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    mapping_msg = client.learn_mapping(s["mapping"], s["source"]["domain"], s["target"]["domain"], int(s["seed"]) + 2)
    mapping = {
        t: mapping_msg.source_actions[i]
        for t, i in zip(mapping_msg.target_actions, mapping_msg.target_to_source, strict=True)
    }
    timings["mapping_s"] = time.perf_counter() - t0
    learned = learned_state_mapping(exp, timings, learn=client.learn_state_mapping)  # (the mapper node's)
    t0 = time.perf_counter()
    transfers, record = value_baselines(exp, local_source, mapping_msg.target_to_source)
    returns, steps, local_curves = {}, {}, {}
    local = exp.inprocess_labels
    if local:
        jobs = [exp.target_job(label, transfers, learned) for label in local]
        for label, curves in inprocess.run_targets(
            jobs, case_bases, np.asarray(mapping_msg.target_to_source), workers=workers, progress=progress,
            on_done=on_inprocess,
        ).items():  # fmt: skip
            returns[label] = curves.returns
            steps[label] = curves.steps
            local_curves[label] = curves
    for label in exp.labels:
        if label in local:
            continue
        job = exp.target_job(label, transfers, learned)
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
        state_mapping=learned or {},
    )
