"""Trial shards: a learning job's trials in blocks that run anywhere and join into the job's run.

A shard of trials k..k+n-1 is the job with ``trials = n`` and ``first_trial = k``: its learners
(``TDAgent``) and its domain (``make_domain``) draw the random numbers, and the humanoid's
robots stand where, those trials do in the whole job. Trials never interact (each has its own
learner, stream and robot), so the shards' curves stacked in trial order
(``LearningCurves.stack``) are the job's, to the bit, for any split. The case bases a source
job builds come from one trial's Q (``CaseBuildSpec.trial``): the shard holding that trial
samples and evaluates them, and hands on that trial's weights (value transfer reads them).

``ShardStore`` keeps finished shards in a run folder (``<run>/shards/``), so a run that stopped
part way (a lost cluster, Ctrl-C) re-runs only what is missing (``l3 run --resume RUN_DIR``).
"""

from __future__ import annotations

import hashlib
import json
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from l3_agent.core.job import CaseBuildSpec, LearningJob, job_to_dict
from l3_agent.core.runner import CURVE_KEYS, EpisodeBatch, LearningCurves
from l3_agent.core.schedule import CaseTallies
from l3_casebase.core import CaseBase

TALLY_KEYS = ("uses", "episodes_used", "return_sum", "credit", "weight")


@dataclass(frozen=True)
class Shard:
    """Trials ``first``..``first + count - 1`` of a job (the job's own numbering)."""

    first: int
    count: int

    @property
    def stop(self) -> int:
        return self.first + self.count

    def __str__(self) -> str:
        return f"trials {self.first}..{self.stop - 1}"


def split_trials(trials: int, shards: int) -> list[Shard]:
    """``trials`` in ``min(shards, trials)`` consecutive blocks, sizes differing by at most one
    (the larger first)."""
    if trials < 1 or shards < 1:
        raise ValueError(f"trials and shards must be >= 1, got {trials} and {shards}")
    shards = min(shards, trials)
    size, extra = divmod(trials, shards)
    out, first = [], 0
    for k in range(shards):
        count = size + (k < extra)
        out.append(Shard(first, count))
        first += count
    return out


def kept_trial(job: LearningJob) -> int:
    """The trial whose weights a run keeps: the first case build's (the source's Q that value
    transfer reads), else the last trial."""
    trial = job.build_cases[0].trial if job.build_cases else -1
    return _resolved(trial, job.trials)


def _resolved(trial: int, trials: int) -> int:
    resolved = trial if trial >= 0 else trials + trial
    if not 0 <= resolved < trials:
        raise ValueError(f"trial {trial} out of range for {trials} trials")
    return resolved


def shard_job(job: LearningJob, shard: Shard) -> LearningJob:
    """``job`` reduced to ``shard``'s trials: the case builds whose trial it holds, renumbered."""
    if not (shard.first >= 0 and shard.count >= 1 and shard.stop <= job.trials):
        raise ValueError(f"{shard} is not within the job's {job.trials} trials")
    builds = tuple(replace(b, trial=_resolved(b.trial, job.trials) - shard.first) for b in job.build_cases
                   if shard.first <= _resolved(b.trial, job.trials) < shard.stop)  # fmt: skip
    return replace(job, trials=shard.count, first_trial=job.first_trial + shard.first, build_cases=builds)


@dataclass
class ShardResult:
    """What one shard hands on: its curves (with case tallies), the case samples of the builds
    whose trial it holds (by the build's index in the job), and the kept trial's weights if it
    holds that trial."""

    shard: Shard
    curves: LearningCurves
    case_samples: dict[int, tuple[np.ndarray, np.ndarray]]
    weights: np.ndarray | None = None


def run_shard(
    job: LearningJob,
    shard: Shard,
    case_base: CaseBase | Sequence[CaseBase] | None = None,
    mapping: np.ndarray | None = None,
    on_episodes: Callable[[EpisodeBatch], None] | None = None,
) -> ShardResult:
    """``shard`` of ``job`` in this process, on one thread (``inprocess.run_job``);
    ``case_base``: the job's, or one per trial of the whole job (the shard takes its own)."""
    from l3_bringup.experiments.inprocess import run_job

    part = shard_job(job, shard)
    if isinstance(case_base, (list, tuple)):
        case_base = list(case_base[shard.first : shard.stop])
    result = run_job(part, case_base, mapping, workers=1, on_episodes=on_episodes)
    held = [k for k, b in enumerate(job.build_cases) if shard.first <= _resolved(b.trial, job.trials) < shard.stop]
    samples = {k: (states, values) for k, (_, states, values) in zip(held, result.case_samples, strict=True)}
    kept = kept_trial(job)
    weights = result.agent.theta[kept - shard.first].copy() if shard.first <= kept < shard.stop else None
    return ShardResult(shard, result.curves, samples, weights)


@dataclass
class JoinedShards:
    """A job's shards joined: what ``inprocess.run_job`` gives for the whole job."""

    curves: LearningCurves
    case_samples: list[tuple[CaseBuildSpec, np.ndarray, np.ndarray]]  # as ``JobResult.case_samples``
    weights: np.ndarray  # the kept trial's (``kept_trial``)


def join(job: LearningJob, results: list[ShardResult]) -> JoinedShards:
    """The shards of ``job`` (any order) as its whole run; ValueError unless they cover its
    trials exactly once."""
    results = sorted(results, key=lambda r: r.shard.first)
    expected = 0
    for r in results:
        if r.shard.first != expected:
            raise ValueError(f"the shards of {job.label or job.domain!r} do not cover its {job.trials} trials "
                             f"(have {[str(x.shard) for x in results]})")  # fmt: skip
        expected = r.shard.stop
    if expected != job.trials:
        raise ValueError(f"the shards of {job.label or job.domain!r} cover {expected} of its {job.trials} trials")
    samples = {k: v for r in results for k, v in r.case_samples.items()}
    builds = [(b, *samples[k]) for k, b in enumerate(job.build_cases)]
    weights = next(r.weights for r in results if r.weights is not None)
    return JoinedShards(LearningCurves.stack([r.curves for r in results]), builds, weights)


def job_key(job: LearningJob) -> str:
    """A short digest of everything that decides a job's episodes (its settings as a dict)."""
    text = json.dumps(job_to_dict(job), sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


class ShardStore:
    """Finished shards of a run, one ``.npz`` per shard under ``<root>/<stage>/<job>/``, beside
    the job's settings (``job.json``): a shard is reused only for the very same job."""

    def __init__(self, root: Path):
        self.root = Path(root)

    def _dir(self, stage: str, job: LearningJob) -> Path:
        name = re.sub(r"[^A-Za-z0-9_.+-]+", "_", job.label or job.domain).strip("_") or "job"
        return self.root / stage / f"{name}-{job_key(job)}"

    def path(self, stage: str, job: LearningJob, shard: Shard) -> Path:
        return self._dir(stage, job) / f"{shard.first:04d}+{shard.count:04d}.npz"

    def load(self, stage: str, job: LearningJob, shard: Shard) -> ShardResult | None:
        """The stored result of ``shard``, or None; a damaged file is reported and re-run."""
        path = self.path(stage, job, shard)
        if not path.is_file():
            return None
        try:
            with np.load(path, allow_pickle=False) as data:
                return _from_arrays(shard, dict(data))
        except (OSError, ValueError, KeyError) as exc:
            print(f"shards: {path} is unreadable ({exc}); running that shard again", flush=True)
            return None

    def save(self, stage: str, job: LearningJob, result: ShardResult) -> Path:
        folder = self._dir(stage, job)
        folder.mkdir(parents=True, exist_ok=True)
        settings = folder / "job.json"
        if not settings.exists():
            settings.write_text(json.dumps(job_to_dict(job), indent=1, ensure_ascii=False, default=str))
        path = self.path(stage, job, result.shard)
        partial = path.with_suffix(".partial.npz")
        np.savez(partial, **_to_arrays(result))
        partial.replace(path)  # a crash mid-write leaves no half file under the real name
        return path


def _to_arrays(result: ShardResult) -> dict[str, np.ndarray]:
    c = result.curves
    out = {f"curves/{k}": getattr(c, k) for k in CURVE_KEYS}
    if c.case_tallies is not None:
        out.update({f"tallies/{k}": getattr(c.case_tallies, k) for k in TALLY_KEYS})
    for k, (states, values) in result.case_samples.items():
        out[f"samples/{k}/states"], out[f"samples/{k}/values"] = states, values
    if result.weights is not None:
        out["weights"] = result.weights
    return out


def _from_arrays(shard: Shard, data: dict[str, np.ndarray]) -> ShardResult:
    tallies = CaseTallies(*(data[f"tallies/{k}"] for k in TALLY_KEYS)) if "tallies/uses" in data else None
    curves = LearningCurves(*(data[f"curves/{k}"] for k in CURVE_KEYS), cases=None if tallies is None else
                            tallies.statistics(), case_tallies=tallies)  # fmt: skip
    if curves.returns.shape[0] != shard.count:
        raise ValueError(f"it holds {curves.returns.shape[0]} trials, the shard has {shard.count}")
    builds = sorted({int(key.split("/")[1]) for key in data if key.startswith("samples/")})
    samples = {k: (data[f"samples/{k}/states"], data[f"samples/{k}/values"]) for k in builds}
    return ShardResult(shard, curves, samples, data.get("weights"))
