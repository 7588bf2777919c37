"""The in-process backend: every stage calls the package cores directly (fast batch runs).

Learning jobs on domains with compiled physics run on the batch engine (``engine.py``), the
trials of a job spread over ``workers`` threads (default: one per core); other domains run
through the lockstep runner. Results do not depend on the number of workers.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from l3_agent.core.job import JobResult, LearningJob, execute
from l3_agent.core.runner import EpisodeBatch, LearningCurves
from l3_bringup.engine import execute_batch, supports
from l3_bringup.progress import EpisodeProgress
from l3_casebase.core import CaseBase, build_case_base, retrieve
from l3_mapper.core import ActionMapping, HebbianSettings, VelocityChangeProbe, learn_mapping
from l3_sim.core import make_domain


@dataclass
class SourceOutput:
    curves: LearningCurves
    case_bases: dict[str, CaseBase]  # by construction


def run_job(
    job: LearningJob,
    case_base: CaseBase | None = None,
    mapping: np.ndarray | None = None,
    *,
    env=None,
    workers: int | None = None,
    on_episodes: Callable[[EpisodeBatch], None] | None = None,
) -> JobResult:
    """One learning job in this process: the batch engine when the domain is compiled.

    ``env``: the domain to learn on (default: a new ``job.domain``; the job resets it).
    """
    env = env or make_domain(job.domain, job.trials, job.seed, **job.domain_options)
    if supports(env):
        return execute_batch(job, env, case_base=case_base, mapping=mapping, on_episodes=on_episodes, threads=workers)
    retriever = case_retriever(case_base, job) if job.heuristic.type == "cases" and case_base is not None else None
    return execute(job, env, retriever=retriever, mapping=mapping, on_episodes=on_episodes)


def run_source(
    job: LearningJob, source_domain: str, *, progress: bool = True, workers: int | None = None
) -> SourceOutput:
    env = make_domain(job.domain, job.trials, job.seed, **job.domain_options)
    with EpisodeProgress(f"source {job.domain}", job.trials * job.episodes, enabled=progress) as bar:
        result = run_job(job, env=env, workers=workers, on_episodes=bar.update)
    case_bases = {}
    for build, states, values in result.case_samples:
        case_bases[build.construction] = build_case_base(
            name=build.name,
            construction=build.construction,
            num_cases=build.num_cases,
            states=states,
            values=values,
            source_domain=source_domain,
            state_names=tuple(env.state_names),
            action_names=tuple(env.action_names),
            seed=build.seed,
            best_q_variant=build.best_q_variant,
            scopes=np.asarray(build.scope) if build.scope else None,
        )
    return SourceOutput(result.curves, case_bases)


def run_mapping(
    settings: dict,
    source_domain: str,
    target_domain: str,
    seed: int,
    source_options: dict | None = None,
    target_options: dict | None = None,
) -> ActionMapping:
    hebb = HebbianSettings(
        **{k: settings[k] for k in ("learning_rate", "bias", "iterations", "activation", "parallel")}
    )
    src = make_domain(source_domain, hebb.parallel, seed, **(source_options or {}))
    tgt = make_domain(target_domain, hebb.parallel, seed + 1, **(target_options or {}))
    after_reset = settings.get("after_reset", "pre_reset")
    return learn_mapping(
        VelocityChangeProbe(src, settings["source_consequences"], after_reset),
        VelocityChangeProbe(tgt, settings["target_consequences"], after_reset),
        hebb,
        seed=seed,
    )


def case_retriever(case_base: CaseBase, job: LearningJob):
    spec = job.heuristic
    projections = None if spec.projections is None else np.asarray(spec.projections)

    def retriever(states: np.ndarray):
        return retrieve(
            case_base, states, similarity=spec.similarity, threshold=spec.threshold, projections=projections
        )

    return retriever


def run_target(
    job: LearningJob,
    case_base: CaseBase | None,
    mapping: np.ndarray | None,
    *,
    progress: bool = True,
    workers: int | None = None,
) -> LearningCurves:
    with EpisodeProgress(job.label or job.domain, job.trials * job.episodes, enabled=progress) as bar:
        return run_job(job, case_base, mapping, workers=workers, on_episodes=bar.update).curves


def run_targets(
    jobs: list[LearningJob],
    case_bases: dict[str, CaseBase],
    mapping: np.ndarray,
    *,
    workers: int | None = None,
    progress: bool = True,
    timings: dict[str, float] | None = None,
) -> dict[str, LearningCurves]:
    """Each target job in turn, its trials in parallel; wall seconds per label into ``timings``."""
    by_name = {cb.name: cb for cb in case_bases.values()}
    curves = {}
    for job in jobs:
        t0 = time.perf_counter()
        curves[job.label] = run_target(
            job, by_name.get(job.heuristic.case_base), mapping, progress=progress, workers=workers
        )
        if timings is not None:
            timings[f"target_learning_s/{job.label}"] = time.perf_counter() - t0
    return curves
