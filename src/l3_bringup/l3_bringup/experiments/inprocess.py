"""The in-process backend: every stage calls the package cores directly (fast batch runs).

Learning jobs on domains with compiled physics run on the batch engine (``engine.py``), the
trials of a job spread over ``workers`` threads (default: one per core); other domains (the
humanoid, gymnasium environments) run through the lockstep runner, which their progress bars
name, several target jobs in parallel processes. Results do not depend on the number of
workers.
"""

from __future__ import annotations

import multiprocessing
import os
import queue as queue_module
import time
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from l3_agent.core.job import JobResult, LearningJob, case_base_names, execute
from l3_agent.core.runner import EpisodeBatch, LearningCurves
from l3_bringup.experiments.engine import execute_batch, supports
from l3_bringup.experiments.errors import UsageError
from l3_bringup.progress import EpisodeProgress
from l3_casebase.core import CaseBase, build_case_base, retrieve
from l3_mapper.core import ActionMapping, HebbianSettings, VelocityChangeProbe, learn_mapping
from l3_sim.core import make_domain


@dataclass(frozen=True)
class Watch:
    """What an in-process run reports while it runs (a live view, ``l3_bringup.live``): every
    job's ended episodes, ``episodes(label, batch)``, and for jobs on the lockstep runner the
    scene of their ``scene_trials``, ``scene(label, shapes)``, at most ``scene_rate_hz`` a
    second (the batch engine's steps run inside compiled loops: its jobs report episodes only)."""

    episodes: Callable[[str, EpisodeBatch], None]
    scene: Callable[[str, list], None] | None = None
    scene_trials: tuple[int, ...] = (0, 1, 2)
    scene_rate_hz: float = 20.0


def scene_tap(send: Callable[[list], None], trials, rate_hz: float) -> Callable:
    """A runner's ``on_step``: the scene of ``trials`` (those the domain has) to ``send`` at most
    ``rate_hz`` times a second, for domains that draw one."""
    last = [float("-inf")]

    def on_step(env) -> None:
        now = time.monotonic()
        if hasattr(env, "scene") and now - last[0] >= 1.0 / rate_hz:
            last[0] = now
            send(env.scene([t for t in trials if t < env.num_trials]))

    return on_step


def _watched(label: str, watch: Watch | None, bar_update: Callable) -> tuple[Callable, Callable | None]:
    """A job's ``on_episodes`` (the progress bar and the watch) and ``on_step`` (the scene)."""
    if watch is None:
        return bar_update, None

    def on_episodes(batch: EpisodeBatch) -> None:
        bar_update(batch)
        watch.episodes(label, batch)

    scene = None if watch.scene is None else scene_tap(lambda shapes: watch.scene(label, shapes), watch.scene_trials,
                                                        watch.scene_rate_hz)  # fmt: skip
    return on_episodes, scene


@dataclass
class SourceOutput:
    curves: LearningCurves
    case_bases: dict[str, CaseBase]  # by name
    weights: np.ndarray  # the case-build trial's weights (value transfer reads its Q)


def run_job(
    job: LearningJob,
    case_base: CaseBase | Sequence[CaseBase] | None = None,
    mapping: np.ndarray | None = None,
    *,
    env=None,
    workers: int | None = None,
    on_episodes: Callable[[EpisodeBatch], None] | None = None,
    on_step: Callable | None = None,
) -> JobResult:
    """One learning job in this process: the batch engine when the domain is compiled.

    ``env``: the domain to learn on (default: a new ``job.domain``; the job resets it).
    ``case_base``: every trial's, or a sequence of one per trial (``heuristic.per_trial``, the
    job's row order). ``mapping``: the target -> source action mapping of a cases heuristic; a job that carries
    its own (``heuristic.mapping``) uses that one, as the agent node does. ``on_step(env)``
    after every tick of a lockstep job (the batch engine has none).
    """
    if job.heuristic.mapping is not None:
        mapping = np.asarray(job.heuristic.mapping, dtype=np.int64)
    env = env or make_domain(job.domain, job.trials, job.seed, first_trial=job.first_trial, **job.domain_options)
    if supports(env):
        return execute_batch(job, env, case_base=case_base, mapping=mapping, on_episodes=on_episodes, threads=workers)
    retriever = None
    if job.heuristic.type == "cases" and case_base is not None:
        per_trial = isinstance(case_base, (list, tuple))
        retriever = [case_retriever(cb, job) for cb in case_base] if per_trial else case_retriever(case_base, job)
    return execute(job, env, retriever=retriever, mapping=mapping, on_episodes=on_episodes, on_step=on_step)


def run_source(
    job: LearningJob, source_domain: str, *, progress: bool = True, workers: int | None = None,
    watch: Watch | None = None,
) -> SourceOutput:  # fmt: skip
    env = make_domain(job.domain, job.trials, job.seed, first_trial=job.first_trial, **job.domain_options)
    label = f"source {job.domain}" + ("" if supports(env) else " [lockstep runner]")
    with EpisodeProgress(label, job.trials * job.episodes, enabled=progress) as bar:
        on_episodes, on_step = _watched("source", watch, bar.update)
        result = run_job(job, env=env, workers=workers, on_episodes=on_episodes, on_step=on_step)
    trial = job.build_cases[0].trial if job.build_cases else -1
    return source_output(result.curves, result.case_samples, result.agent.theta[trial].copy(), source_domain,
                         tuple(env.state_names), tuple(env.action_names))  # fmt: skip


def source_output(curves: LearningCurves, case_samples, weights: np.ndarray, source_domain: str,
                  state_names: tuple[str, ...], action_names: tuple[str, ...]) -> SourceOutput:  # fmt: skip
    """The source stage's output from its run: a case base per build (``case_samples`` as
    ``JobResult.case_samples``: the build, its sampled states, their Q), the kept weights."""
    case_bases = {}
    for build, states, values in case_samples:
        case_bases[build.name] = build_case_base(
            name=build.name,
            construction=build.construction,
            num_cases=build.num_cases,
            states=states,
            values=values,
            source_domain=source_domain,
            state_names=state_names,
            action_names=action_names,
            seed=build.seed,
            best_q_variant=build.best_q_variant,
            scopes=np.asarray(build.scope) if build.scope else None,
        )
    return SourceOutput(curves, case_bases, weights)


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

    def retriever(states: np.ndarray, projections: np.ndarray | None = projections, threshold: float = spec.threshold):
        return retrieve(case_base, states, similarity=spec.similarity, threshold=threshold, projections=projections)

    return retriever


def run_target(
    job: LearningJob,
    case_base: CaseBase | None,
    mapping: np.ndarray | None,
    *,
    progress: bool = True,
    workers: int | None = None,
    watch: Watch | None = None,
) -> LearningCurves:
    label = (job.label or job.domain) + ("" if _compiled(job) else " [lockstep runner]")
    with EpisodeProgress(label, job.trials * job.episodes, enabled=progress) as bar:
        on_episodes, on_step = _watched(job.label or job.domain, watch, bar.update)
        return run_job(job, case_base, mapping, workers=workers, on_episodes=on_episodes, on_step=on_step).curves


def run_targets(
    jobs: list[LearningJob],
    case_bases: dict[str, CaseBase],
    mapping: np.ndarray,
    *,
    workers: int | None = None,
    progress: bool = True,
    timings: dict[str, float] | None = None,
    on_done: Callable[[str, LearningCurves], None] | None = None,
    watch: Watch | None = None,
) -> dict[str, LearningCurves]:
    """Every target job; wall seconds per label into ``timings``; ``on_done(label, curves)``
    as each job ends; ``watch`` gets their episodes and scenes as they run.

    Jobs on compiled domains run one after another, each one's trials over ``workers``
    threads (the batch engine). Jobs on other domains (the PyBullet humanoid, whose physics
    holds the GIL) run all at once, one spawned process each, when there are several and more
    than one worker: the cores share them, so three learners on two cores finish together in
    1.5 times one learner's time (a script calling this needs Python's ``if __name__ ==
    "__main__":`` guard, as for any spawned process). Either way every job's episodes are those
    of the job run alone.
    """
    by_name = {cb.name: cb for cb in case_bases.values()}
    cases = [job_case_bases(job, by_name) for job in jobs]
    if len(jobs) > 1 and (workers or os.cpu_count() or 1) > 1 and not _compiled(jobs[0]):
        return _run_in_processes(jobs, cases, mapping, progress, timings, on_done, watch)
    curves = {}
    for job, case_base in zip(jobs, cases, strict=True):
        t0 = time.perf_counter()
        curves[job.label] = run_target(job, case_base, mapping, progress=progress, workers=workers, watch=watch)
        if timings is not None:
            timings[f"target_learning_s/{job.label}"] = time.perf_counter() - t0
        if on_done is not None:
            on_done(job.label, curves[job.label])
    return curves


def job_case_bases(job: LearningJob, case_bases: dict[str, CaseBase]) -> CaseBase | list[CaseBase] | None:
    """The case base ``job`` queries among ``case_bases`` (by name): one for all its trials, or
    with ``heuristic.per_trial`` each trial's own (``job.case_base_names``); None for a job
    without cases or whose case base is not there (the job then says so as it starts)."""
    if job.heuristic.type != "cases":
        return None
    if not job.heuristic.per_trial:
        return case_bases.get(job.heuristic.case_base)
    names = case_base_names(job)
    missing = [n for n in names if n not in case_bases]
    if missing:
        raise UsageError(f"learner {job.label!r}: no case base {missing[0]!r} for its trial (per_trial needs one "
                         f"per target trial from the source stage; have {sorted(case_bases)})")  # fmt: skip
    return [case_bases[n] for n in names]


def _compiled(job: LearningJob) -> bool:
    """Whether ``job.domain`` runs on the batch engine (a one-trial instance is asked)."""
    env = make_domain(job.domain, 1, job.seed, **job.domain_options)
    try:
        return supports(env)
    finally:
        getattr(env, "close", lambda: None)()


def _target_process(index: int, job: LearningJob, case_base: CaseBase | None, mapping: np.ndarray, queue,
                    scene: tuple | None = None) -> None:  # fmt: skip
    """One target job in a child process; its episodes, its result and (``scene``: the watch's
    trials and rate) its scenes go to ``queue``."""

    def report(batch: EpisodeBatch) -> None:
        queue.put(("episodes", index, batch))

    on_step = None if scene is None else scene_tap(lambda shapes: queue.put(("scene", index, shapes)), *scene)
    try:
        t0 = time.perf_counter()
        curves = run_job(job, case_base, mapping, workers=1, on_episodes=report, on_step=on_step).curves
        queue.put(("done", index, (curves, time.perf_counter() - t0)))
    except BaseException:  # the parent raises it, with the child's traceback
        queue.put(("error", index, traceback.format_exc()))


def _run_in_processes(
    jobs: list[LearningJob],
    cases: list[CaseBase | None],
    mapping: np.ndarray,
    progress: bool,
    timings: dict[str, float] | None,
    on_done: Callable[[str, LearningCurves], None] | None = None,
    watch: Watch | None = None,
) -> dict[str, LearningCurves]:
    """``jobs`` in one spawned process each, at once; a bar per job; a failed or vanished
    child stops the others and raises RuntimeError naming the job."""
    ctx = multiprocessing.get_context("spawn")
    queue = ctx.Queue()
    scene = None if watch is None or watch.scene is None else (watch.scene_trials, watch.scene_rate_hz)
    children = [
        ctx.Process(
            target=_target_process,
            args=(k, job, cases[k], mapping, queue, scene),
            daemon=True,
            name=f"l3-target-{job.label}",
        )
        for k, job in enumerate(jobs)
    ]
    bars = [
        EpisodeProgress(
            f"{job.label or job.domain} [lockstep runner]", job.trials * job.episodes, enabled=progress, position=k
        )
        for k, job in enumerate(jobs)
    ]
    results: dict[int, LearningCurves] = {}
    try:
        for child in children:
            child.start()
        while len(results) < len(jobs):
            try:
                kind, k, payload = queue.get(timeout=1.0)
            except queue_module.Empty:
                gone = [c for i, c in enumerate(children) if i not in results and not c.is_alive()]
                if gone:
                    raise RuntimeError(f"target process {gone[0].name} ended (exit code {gone[0].exitcode}) "
                                       "without a result") from None  # fmt: skip
                continue
            if kind == "episodes":
                bars[k].update(payload)
                if watch is not None:
                    watch.episodes(jobs[k].label, payload)
            elif kind == "scene":
                watch.scene(jobs[k].label, payload)
            elif kind == "error":
                raise RuntimeError(f"target job {jobs[k].label!r} failed in its process:\n{payload}")
            else:
                results[k], seconds = payload
                if timings is not None:
                    timings[f"target_learning_s/{jobs[k].label}"] = seconds
                if on_done is not None:
                    on_done(jobs[k].label, results[k])
    finally:
        for child in children:
            if child.pid is None:  # never started
                continue
            if child.is_alive():
                child.terminate()
            child.join()
        for bar in bars:
            bar.close()
    return {job.label: results[k] for k, job in enumerate(jobs)}
