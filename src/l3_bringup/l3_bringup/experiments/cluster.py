"""One experiment's trials over a Ray cluster: every stage's trials as shards, run as Ray tasks.

``run_on_ray(exp, cluster, run_dir)`` runs the stages of ``stages.run_inprocess`` with the
trials of each learning job split into shards (``shards.split_trials``; a shard of the humanoid
is one PyBullet world of its robots): the source job's shards and the mapping (one task) at
once, then every target job's shards, the case bases and the mapping handed to them once
through Ray's object store. The driver joins the shards in trial order
(``shards.join``): curves, case bases, mappings and metrics are those of the local run with the
same seed, to the bit, for any shard count and any placement.

Each shard is a Ray generator task: it reports its finished episodes at a fixed set of counts
(``PROGRESS_TICKS`` per shard, the same on every attempt), then its result. A task whose worker
or node dies is run again by Ray (``max_retries``); Ray passes on only what the new attempt
yields beyond what the caller already had, so the progress bars never count twice and the
result is the same. Every finished shard is written to the run folder (``shards.ShardStore``)
as it arrives; a run that stops (a cluster without CPUs for ``lost_after_s``, a shard that
failed, Ctrl-C) raises ``ClusterRunError`` naming what is kept, and
``run_on_ray(..., resume=True)`` on the same run folder runs only the missing shards. The run's
plan (``shards/plan.json``: shards per job and the commit it started from) is written before
the first shard: a resumed run splits as the plan says, whatever the cluster's size now, and
refuses another ``--shards`` or another checkout in one line. At connect, every node with CPUs
reports the commit its workers import (``check_worker_commits``): a node at another commit is
refused in one line before any shard runs.
"""

from __future__ import annotations

import copy
import json
import math
import os
import queue
import threading
import time
import uuid
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from l3_agent.core.job import LearningJob
from l3_bringup.experiments.errors import ClusterRunError, UsageError
from l3_bringup.experiments.outputs import RunOutputs, assemble_outputs, learned_state_mapping, value_baselines
from l3_bringup.experiments.shards import Shard, ShardResult, ShardStore, join, run_shard, split_trials
from l3_bringup.progress import EpisodeProgress
from l3_bringup.provenance import source_at_start

PROGRESS_TICKS = 100  # progress reports per shard (at fixed episode counts)


@dataclass(frozen=True)
class RayCluster:
    """Where and how a run's shards go.

    ``address``: ``"local"`` (a new Ray instance on this machine), ``"auto"`` (the cluster this
    machine belongs to, ``ray start``), ``host:6379`` or ``ray://host:10001``. ``shards``: per
    learning job (None: the cluster's CPUs); results do not depend on it. ``max_retries``: how
    often Ray runs a shard again whose worker died. ``lost_after_s``: how long the cluster may
    have no CPU at all before the run fails.
    """

    address: str
    shards: int | None = None
    max_retries: int = 3
    lost_after_s: float = 60.0

    def __post_init__(self) -> None:
        if not self.address:
            raise UsageError("a Ray address is needed: local, auto, host:port or ray://host:port")
        if self.shards is not None and self.shards < 1:
            raise UsageError(f"shards must be >= 1, got {self.shards}")
        if self.max_retries < 0 or not self.lost_after_s > 0:
            raise UsageError("max_retries must be >= 0 and lost_after_s > 0")


def connect(cluster: RayCluster):
    """``ray.init`` for ``cluster`` (once per process; a second call reuses the connection).
    ``local`` is Ray's own address for a new instance in this process, never a cluster another
    process left behind (``ray.init()`` without an address would join the one recorded in
    ``/tmp/ray``, even a dead one)."""
    import ray

    if not ray.is_initialized():
        ray.init(address=cluster.address, include_dashboard=False, log_to_driver=False)
    return ray


def worker_source(cache_token: str = "") -> tuple[str, bool | None, bool]:
    """The commit and dirty state of the l3 checkout this process imports, and whether the file
    ``cache_token`` (which the driver put in its numba cache) is in this process's
    ``NUMBA_CACHE_DIR``: then this worker loads what the driver compiles (a Ray task's answer)."""
    from l3_bringup.provenance import git_commit, git_dirty

    cache = os.environ.get("NUMBA_CACHE_DIR")
    shares = bool(cache_token and cache and (Path(cache) / cache_token).is_file())
    return git_commit(), git_dirty(), shares


def check_worker_commits(ray, timeout_s: float = 120.0, cache_token: str = "") -> bool:
    """Every alive node with CPUs runs the driver's code: a zero-CPU task pinned to each node
    answers ``worker_source`` there; a node at another commit, or whose tracked files differ
    where the driver's do not (or the other way), raises ``ClusterRunError`` in one line before
    any shard is submitted. A side outside a git checkout (commit ``unknown``) cannot be
    compared and is let through; two checkouts that both have local changes are taken as equal.
    True when some node's workers share the driver's numba cache (``cache_token`` found)."""
    from ray.util.scheduling_strategies import NodeAffinitySchedulingStrategy

    driver = source_at_start()
    task = ray.remote(num_cpus=0, max_retries=0)(worker_source)
    nodes = [n for n in ray.nodes() if n.get("Alive") and n.get("Resources", {}).get("CPU", 0) > 0]
    refs = [task.options(scheduling_strategy=NodeAffinitySchedulingStrategy(n["NodeID"], soft=False))
            .remote(cache_token) for n in nodes]  # fmt: skip
    try:
        answers = ray.get(refs, timeout=timeout_s)
    except ray.exceptions.RayError as exc:
        lines = str(exc).strip().splitlines()
        raise ClusterRunError(f"asking the workers for their commit failed: {type(exc).__name__}: "
                              f"{lines[-1] if lines else exc}") from exc  # fmt: skip
    for node, (commit, dirty, _) in zip(nodes, answers, strict=True):
        if "unknown" in (commit, driver[0]) or (commit, dirty) == driver:
            continue
        where = node.get("NodeManagerAddress", node["NodeID"][:12])
        theirs = commit[:12] + (" with local changes" if dirty else "")
        ours = driver[0][:12] + (" with local changes" if driver[1] else "")
        raise ClusterRunError(f"the worker node at {where} runs commit {theirs}, this driver {ours}: check out "
                              f"one commit on every node (and rebuild) before running")  # fmt: skip
    return any(shares for _, _, shares in answers)


def _workers_share_the_cache(ray) -> bool:
    """``check_worker_commits`` with a token file put in this process's numba cache for it
    (and removed after); False without a ``NUMBA_CACHE_DIR``."""
    cache = os.environ.get("NUMBA_CACHE_DIR")
    if not cache:
        check_worker_commits(ray)
        return False
    token = Path(cache) / f"l3-driver-{uuid.uuid4().hex}"
    token.parent.mkdir(parents=True, exist_ok=True)
    token.touch()
    try:
        return check_worker_commits(ray, cache_token=token.name)
    finally:
        token.unlink(missing_ok=True)


def _ticks(total: int) -> list[int]:
    """The episode counts a shard of ``total`` episodes reports at (the same on every run)."""
    return sorted({math.ceil(total * j / PROGRESS_TICKS) for j in range(1, PROGRESS_TICKS + 1)})


def shard_task(job: LearningJob, shard: Shard, case_base, mapping):
    """A Ray generator task: ``("episodes", done, last mean return)`` at each of ``_ticks``, then
    ``("result", ShardResult)``. The shard runs on a thread of this worker; its exception, if
    any, is raised here (the task fails, with the shard's traceback). The arguments are copied
    first: arrays from Ray's object store are read-only, a type numba compiles every kernel for
    again, where the driver's ``compile_kernels`` compiled them for writable arrays."""
    job, case_base, mapping = copy.deepcopy((job, case_base, mapping))
    events: queue.Queue = queue.Queue()
    outcome: dict = {}

    def report(batch) -> None:
        events.put((len(batch.trials), batch.returns.mean()))

    def work() -> None:
        try:
            outcome["result"] = run_shard(job, shard, case_base, mapping, on_episodes=report)
        except BaseException as exc:  # raised again in the generator below
            outcome["error"] = exc
        finally:
            events.put(None)

    thread = threading.Thread(target=work, name=f"shard-{shard.first}", daemon=True)
    thread.start()
    done, last = 0, float("nan")
    pending = _ticks(shard.count * job.episodes)
    while (event := events.get()) is not None:
        done += event[0]
        last = float(event[1])
        while pending and pending[0] <= done:
            yield ("episodes", pending.pop(0), last)
    thread.join()
    if "error" in outcome:
        raise outcome["error"]
    for tick in pending:  # (a run that ended early reports what remains at its end)
        yield ("episodes", tick, last)
    yield ("result", outcome["result"])


def mapping_task(settings: dict, source_domain: str, target_domain: str, seed: int, source_options, target_options):
    """The mapping stage (``inprocess.run_mapping``) as one Ray task: (mapping, seconds)."""
    from l3_bringup.experiments.inprocess import run_mapping

    t0 = time.perf_counter()
    mapping = run_mapping(settings, source_domain, target_domain, seed, source_options, target_options)
    return mapping, time.perf_counter() - t0


@dataclass
class _Task:
    stage: str
    job: LearningJob
    shard: Shard
    done: int = 0  # episodes reported


class _Driver:
    """Submits shards, follows their progress and collects their results."""

    def __init__(self, ray, cluster: RayCluster, store: ShardStore, progress: bool, per_job: int | None = None):
        self.ray, self.cluster, self.store, self.progress = ray, cluster, store, progress
        remote = ray.remote(num_cpus=1, max_retries=cluster.max_retries)
        self._shard = remote(shard_task)
        self._mapping = remote(mapping_task)
        self.bars: dict[str, EpisodeProgress] = {}
        self.resumed = 0  # shards loaded from the store instead of run
        self._no_cpu_since: float | None = None
        # shards per job: the run plan's (a resumed run), else as asked, else the cluster's CPUs now
        self.per_job = per_job or cluster.shards or max(1, int(ray.cluster_resources().get("CPU", 1)))

    def shards_of(self, job: LearningJob) -> list[Shard]:
        return split_trials(job.trials, self.per_job)

    def run(self, stage: str, jobs: list[LearningJob], args: dict[str, tuple], extra: dict | None = None,
            on_job_done=None) -> tuple[dict[str, list[ShardResult]], dict]:  # fmt: skip
        """Every shard of ``jobs`` (``args[label]``: its case base and mapping, or object refs);
        the stored ones are loaded, not run. ``extra``: name -> object ref of other tasks to
        wait for alongside. Returns the shard results per label and the extras' values;
        ``on_job_done(label, results)`` as each job's last shard arrives."""
        results: dict[str, list[ShardResult]] = {job.label: [] for job in jobs}
        pending: dict = {}
        for position, job in enumerate(jobs):
            shards = self.shards_of(job)
            bar = EpisodeProgress(f"{job.label or job.domain} [ray, {len(shards)} shards]", job.trials * job.episodes,
                                  enabled=self.progress, position=position)  # fmt: skip
            self.bars[job.label] = bar
            for shard in shards:
                stored = self.store.load(stage, job, shard)
                if stored is not None:
                    self.resumed += 1
                    results[job.label].append(stored)
                    bar.advance(shard.count * job.episodes)
                    continue
                generator = self._shard.remote(job, shard, *args[job.label])
                pending[generator] = _Task(stage, job, shard)
        for job in jobs:
            if on_job_done is not None and len(results[job.label]) == len(self.shards_of(job)):
                on_job_done(job.label, results[job.label])
        extras = dict(extra or {})
        values = {}
        waiting = {ref: name for name, ref in extras.items()}
        try:
            while pending or waiting:
                ready, _ = self.ray.wait([*pending, *waiting], num_returns=1, timeout=1.0)
                if not ready:
                    self._check_cluster()
                    continue
                self._no_cpu_since = None
                for item in ready:
                    if item in waiting:
                        name = waiting.pop(item)
                        values[name] = self._get(item, f"the {name} task")
                        continue
                    task = pending[item]
                    try:
                        ref = next(item)
                    except StopIteration:  # (the result came before: the generator is spent)
                        pending.pop(item)
                        continue
                    kind, *payload = self._get(ref, f"{task.job.label or task.stage} {task.shard}")
                    if kind == "episodes":
                        done, last = payload
                        self.bars[task.job.label].advance(done - task.done, last)
                        task.done = done
                        continue
                    pending.pop(item)
                    result: ShardResult = payload[0]
                    self.store.save(stage, task.job, result)
                    results[task.job.label].append(result)
                    if on_job_done is not None and len(results[task.job.label]) == len(self.shards_of(task.job)):
                        on_job_done(task.job.label, results[task.job.label])
        except BaseException:
            for generator in pending:
                self.ray.cancel(generator, force=True)
            raise
        finally:
            for label in results:
                self.bars.pop(label).close()
        return results, values

    def _get(self, ref, what: str):
        try:
            return self.ray.get(ref)
        except self.ray.exceptions.RayError as exc:
            # one line: Ray's own error (its traceback and the worker's) stays on the exception chain
            lines = str(exc).strip().splitlines()
            raise ClusterRunError(f"{what} failed: {type(exc).__name__}: {lines[-1] if lines else exc}") from exc

    def _check_cluster(self) -> None:
        """Raise ``ClusterRunError`` once the cluster has had no CPU for ``lost_after_s``."""
        if self.ray.cluster_resources().get("CPU", 0.0) > 0:
            self._no_cpu_since = None
            return
        now = time.monotonic()
        self._no_cpu_since = self._no_cpu_since or now
        if now - self._no_cpu_since >= self.cluster.lost_after_s:
            raise ClusterRunError(f"the Ray cluster at {self.cluster.address!r} has had no CPU for "
                                  f"{self.cluster.lost_after_s:.0f} s (every worker lost)")  # fmt: skip


PLAN_FILE = "plan.json"


def write_plan(root: Path, shards_per_job: int) -> None:
    """The run's shard plan, beside its shards from the start: the split of every job's trials
    and the checkout the run started from (``provenance.source_at_start``)."""
    commit, dirty = source_at_start()
    root.mkdir(parents=True, exist_ok=True)
    plan = {"shards_per_job": int(shards_per_job), "git_commit": commit, "git_dirty": dirty}
    (root / PLAN_FILE).write_text(json.dumps(plan, indent=1))


def resumed_plan(root: Path, cluster: RayCluster) -> dict | None:
    """The plan of the run being resumed (None: a run started before plans were written, which
    splits as the cluster says). ``ClusterRunError`` in one line when ``--shards`` or the
    checkout differ from the plan's: shards of another split or another commit are not the
    same run."""
    path = root / PLAN_FILE
    if not path.is_file():
        return None
    plan = json.loads(path.read_text())
    run_dir = root.parent
    if cluster.shards is not None and cluster.shards != plan["shards_per_job"]:
        raise ClusterRunError(f"{run_dir} was started with {plan['shards_per_job']} shards per job, not "
                              f"--shards {cluster.shards}: resume it without --shards")  # fmt: skip
    commit, dirty = source_at_start()
    if plan.get("git_commit") and commit and (plan["git_commit"], plan.get("git_dirty")) != (commit, dirty):
        started = plan["git_commit"][:12] + (" with local changes" if plan.get("git_dirty") else "")
        now = commit[:12] + (" with local changes" if dirty else "")
        back = plan["git_commit"][:12]
        raise ClusterRunError(f"{run_dir} was started at commit {started}, this checkout is at {now}: resume "
                              f"it from that commit (git checkout {back}) or start a new run")  # fmt: skip
    return plan


def run_on_ray(exp, cluster: RayCluster, run_dir: Path, *, progress: bool = True, resume: bool = False,
               compile_here: Callable[[], None] | None = None) -> RunOutputs:  # fmt: skip
    """The experiment's stages with every job's trials as shards on ``cluster`` (module
    docstring); finished shards under ``run_dir/shards``. ``resume``: reuse those (else the
    folder must hold none). ``compile_here`` (``stages.compile_kernels``) runs in this process
    before the first shard when some node's workers share this process's numba cache (a local
    cluster): they then load the kernels it compiled, where each would compile them again
    (measured: ``l3 run --config demo --trials 4 --ray local`` on a cold cache 319 s, in process
    147 s)."""
    from l3_bringup.experiments.inprocess import job_case_bases, source_output
    from l3_sim.core import make_domain

    store = ShardStore(Path(run_dir) / "shards")
    if not resume and store.root.exists() and any(store.root.iterdir()):
        raise ClusterRunError(f"{run_dir} already holds shards of a run: resume it (--resume {run_dir}) or use "
                              "another folder")  # fmt: skip
    planned = resumed_plan(store.root, cluster) if resume else None
    ray = connect(cluster)
    compile_s = None
    if _workers_share_the_cache(ray) and compile_here is not None:
        if progress:
            print("l3: compiling the kernels in this process first; the workers on this machine load them from "
                  f"its numba cache ({os.environ['NUMBA_CACHE_DIR']})", flush=True)  # fmt: skip
        t0 = time.perf_counter()
        compile_here()
        compile_s = time.perf_counter() - t0
    driver = _Driver(ray, cluster, store, progress, per_job=None if planned is None else planned["shards_per_job"])
    if planned is None:
        write_plan(store.root, driver.per_job)
    s = exp.settings
    try:
        timings: dict[str, float] = {} if compile_s is None else {"compile_kernels_s": compile_s}
        t0 = time.perf_counter()
        source_job = exp.source_job(exp.constructions())
        mapping_ref = driver._mapping.remote(s["mapping"], s["source"]["domain"], s["target"]["domain"],
                                             int(s["seed"]) + 2, s["source"].get("domain_options"),
                                             s["target"].get("domain_options"))  # fmt: skip
        done, values = driver.run("source", [source_job], {source_job.label: (None, None)}, {"mapping": mapping_ref})
        joined = join(source_job, done[source_job.label])
        names = make_domain(source_job.domain, 1, source_job.seed, **source_job.domain_options)
        source = source_output(joined.curves, joined.case_samples, joined.weights, s["source"]["domain"],
                               tuple(names.state_names), tuple(names.action_names))  # fmt: skip
        getattr(names, "close", lambda: None)()
        mapping, timings["mapping_s"] = values["mapping"]
        timings["source_learning_and_case_acquisition_s"] = time.perf_counter() - t0

        learned = learned_state_mapping(exp, timings)
        t0 = time.perf_counter()
        transfers, record = value_baselines(exp, source, mapping.target_to_source)
        jobs = [exp.target_job(label, transfers, learned) for label in exp.labels]
        mapping_in_store = ray.put(np.asarray(mapping.target_to_source))
        by_name = {cb.name: cb for cb in source.case_bases.values()}
        case_refs = {name: ray.put(cb) for name, cb in by_name.items()}
        args = {  # a per-trial job's case bases go as one list (each shard takes its trials')
            job.label: (ray.put(job_case_bases(job, by_name)) if job.heuristic.per_trial
                        else case_refs.get(job.heuristic.case_base), mapping_in_store)
            for job in jobs
        }  # fmt: skip
        curves = {}

        def finished(label: str, results: list[ShardResult]) -> None:
            job = next(j for j in jobs if j.label == label)
            curves[label] = join(job, results).curves
            timings[f"target_learning_s/{label}"] = time.perf_counter() - t0

        driver.run("target", jobs, args, on_job_done=finished)
        timings["target_learning_s"] = time.perf_counter() - t0
    except (ClusterRunError, KeyboardInterrupt) as exc:
        kept = len(list(store.root.rglob("*+*.npz"))) if store.root.exists() else 0
        hint = (f"{kept} finished shard(s) are kept in {store.root}: continue with --resume {run_dir}" if kept else
                "no shard had finished")  # fmt: skip
        if isinstance(exc, KeyboardInterrupt):
            print(f"stopped: {hint}", flush=True)
            raise
        raise ClusterRunError(f"{exc}; {hint}") from exc
    outputs = assemble_outputs(exp, source, mapping, jobs, {job.label: curves[job.label] for job in jobs}, timings,
                               record, learned)  # fmt: skip
    outputs.execution = {
        "ray_address": cluster.address,
        "nodes": sum(1 for node in ray.nodes() if node.get("Alive")),
        "cpus": float(ray.cluster_resources().get("CPU", 0.0)),
        "shards_per_job": driver.per_job,
        "resumed_shards": driver.resumed,
    }
    return outputs
