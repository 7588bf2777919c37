"""A learning job: one stage of L3 (source learning, or target learning with a heuristic).

``LearningJob.from_dict`` parses the job section of an experiment YAML (see
``l3_bringup/config/mountain_car.yaml``); ``execute`` runs it against an environment and,
for CB-HARL, a case retriever. The agent node and the in-process runner both call
``execute``; they differ only in what they pass as environment, retriever and case sink.
"""

from __future__ import annotations

import difflib
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, fields

import numpy as np

from l3_agent.core.heuristics import HAND_CODED_RULES, CaseHeuristic, Retriever, StateRuleHeuristic
from l3_agent.core.runner import RESTART_RETURNS, EpisodeBatch, LearningCurves, run_learning
from l3_agent.core.schedule import HeuristicSchedule
from l3_agent.core.td import TDAgent, TDSettings, given_prior
from l3_agent.core.tile_coding import TileCoderSpec
from l3_agent.core.value_transfer import ValueTransferSpec, value_prior
from l3_common.retrieval import every_case_threshold

HEURISTIC_TYPES = ("none", "hand_coded", "cases")
# what retrieved cases do: steer the action choice (Eq. 3's H, the paper) | seed the values
# (``heuristics.case_value_row``: Phi added to Q, no H in the choice)
CASE_USES = ("choice", "values", "both")
# whose return R the seeded values start from: the sum over the projections' nearest cases (each
# projection is one source task the target must solve) | the case Eq. 11 matched
VALUE_PROJECTIONS = ("sum", "matched")
VALUE_REACHES = ("nearest", "scope")


def closest_name(name: str, known) -> str | None:
    """The known name a misspelt ``name`` most likely meant (None: none is close)."""
    close = difflib.get_close_matches(str(name), sorted(known), n=1, cutoff=0.6)
    return close[0] if close else None


def _build(cls, data: dict | None, where: str, rename: dict[str, str] | None = None):
    data = dict(data or {})
    for old, new in (rename or {}).items():
        if old in data:
            data[new] = data.pop(old)
    known = {f.name for f in fields(cls)}
    unknown = sorted(set(data) - known)
    if unknown:
        hints = []
        for key in unknown:
            close = closest_name(key, known)
            hints.append(f"{key!r} (did you mean {close!r}?)" if close else repr(key))
        raise ValueError(f"{where}: unknown key(s) {', '.join(hints)}; known: {sorted(known)}")
    for key in ("tile_widths", "input_order", "scope"):
        if isinstance(data.get(key), list):
            data[key] = tuple(data[key])
    return cls(**data)


@dataclass(frozen=True)
class HeuristicSpec:
    type: str = "none"  # none | hand_coded | cases
    rules: str = ""  # hand_coded: name in HAND_CODED_RULES
    kind: str = ""  # advantage | constant; "" = advantage for cases, constant for rules
    case_base: str = ""  # cases: case-base name
    similarity: str = "manhattan"
    threshold: float = 0.10
    projections: tuple[tuple[int, ...], ...] | None = None  # Eq. 11 read-outs of a target state
    action_projection: tuple[int, ...] | None = None  # projection each target action acts on
    mapping: tuple[int, ...] | None = None  # target->source; None = ask the mapper
    use: str = "choice"  # cases: choice (Eq. 3) | values (case-seeded values) | both (CASE_USES)
    value_scale: float = 1.0  # values: Phi's scale of a case's return R (target per source reward)
    value_margin: float = 1.0  # values: how far below scale*R the other actions start (target reward)
    value_projections: str = "sum"  # values: R summed over every projection's nearest case | matched (Eq. 11's)
    value_reach: str = "nearest"  # values: R read off the nearest cases however far | scope (0 beyond it)
    # cases: each trial t queries its own case base, ``trial_case_base(case_base, t)`` (built from
    # source trial t) instead of ``case_base`` itself
    per_trial: bool = False

    def __post_init__(self) -> None:
        if self.type not in HEURISTIC_TYPES:
            raise ValueError(f"unknown heuristic type {self.type!r}; expected one of {HEURISTIC_TYPES}")
        if self.type == "hand_coded" and self.rules not in HAND_CODED_RULES:
            raise ValueError(f"unknown hand-coded rules {self.rules!r}; known: {sorted(HAND_CODED_RULES)}")
        if self.use not in CASE_USES:
            raise ValueError(f"unknown heuristic use {self.use!r}; expected one of {CASE_USES}")
        if self.use != "choice" and self.type != "cases":
            raise ValueError(f"heuristic use {self.use!r} needs heuristic type 'cases'")
        if self.per_trial and self.type != "cases":
            raise ValueError("heuristic per_trial (a case base per trial) needs heuristic type 'cases'")
        if self.value_projections not in VALUE_PROJECTIONS:
            raise ValueError(f"unknown value_projections {self.value_projections!r}; expected one of "
                             f"{VALUE_PROJECTIONS}")  # fmt: skip
        if self.value_reach not in VALUE_REACHES:
            raise ValueError(f"unknown value_reach {self.value_reach!r}; expected one of {VALUE_REACHES}")
        if not (np.isfinite(self.value_scale) and np.isfinite(self.value_margin) and self.value_margin >= 0):
            raise ValueError("value_scale must be finite and value_margin finite and >= 0")

    @property
    def seeds_values(self) -> bool:
        """The cases seed the learner's values (``use: values``, or ``both``: besides steering its choice)."""
        return self.type == "cases" and self.use in ("values", "both")

    @property
    def steers_choice(self) -> bool:
        """A heuristic enters the action choice (Eq. 3): rules, or cases used for the choice."""
        return self.type != "none" and self.use != "values"

    @property
    def resolved_kind(self) -> str:
        return self.kind or ("constant" if self.type == "hand_coded" else "advantage")


def trial_case_base(name: str, trial: int) -> str:
    """The name of trial ``trial``'s own case base in a set named ``name`` (``per_trial``)."""
    return f"{name}-trial{int(trial)}"


def case_base_names(job: LearningJob) -> list[str]:
    """The case base each of ``job``'s trials queries, in row order: ``heuristic.case_base`` for
    every trial, or with ``heuristic.per_trial`` each trial's own (trial ``first_trial + row``)."""
    name = job.heuristic.case_base
    if not job.heuristic.per_trial:
        return [name] * job.trials
    return [trial_case_base(name, job.first_trial + row) for row in range(job.trials)]


@dataclass(frozen=True)
class CaseBuildSpec:
    """After learning: sample states, evaluate Q of one trial, build a case base."""

    name: str = ""
    construction: str = "argmax"
    num_cases: int = 500
    best_q_variant: str = "paper"
    trial: int = -1  # which trial's weights (-1 = last, as the authors' loop over runs)
    seed: int = 0
    samples: int = 0  # states to sample and evaluate (the construction's need; see l3_casebase)
    scope: tuple[float, ...] = ()  # per-attribute scope radii tau of every case (Eq. 14); () = unbounded


@dataclass(frozen=True)
class LearningJob:
    domain: str
    trials: int
    episodes: int
    seed: int
    learner: TDSettings
    tile_coding: TileCoderSpec
    domain_options: dict = field(default_factory=dict)
    heuristic: HeuristicSpec = HeuristicSpec()
    schedule: HeuristicSchedule = field(default_factory=HeuristicSchedule)
    build_cases: tuple[CaseBuildSpec, ...] = ()
    label: str = ""
    transfer: ValueTransferSpec = field(default_factory=ValueTransferSpec)
    # the experiment's index of this job's trial 0: a shard of trials k..k+trials-1 has k, and
    # its learners and domain draw and move as those trials do in the whole job
    first_trial: int = 0
    # what the learner's return is after a restart inside an episode (``runner``): ``episode``
    # (it goes on: bootstrap into the new start) | ``attempt`` (the restart ends it)
    restart_return: str = "episode"

    @classmethod
    def from_dict(cls, data: dict) -> LearningJob:
        data = dict(data)
        try:
            tiles = dict(data.pop("tile_coding"))
            learner = data.pop("learner")
            domain, trials, episodes = data.pop("domain"), int(data.pop("trials")), int(data.pop("episodes"))
        except KeyError as exc:
            raise ValueError(f"learning job is missing {exc}") from None
        heuristic = dict(data.pop("heuristic", None) or {})
        for key in ("projections",):
            if heuristic.get(key) is not None:
                heuristic[key] = tuple(tuple(int(v) for v in row) for row in heuristic[key])
        for key in ("action_projection", "mapping"):
            if heuristic.get(key) is not None:
                heuristic[key] = tuple(int(v) for v in heuristic[key])
        build = data.pop("build_cases", None) or []
        if isinstance(build, dict):
            build = [build]
        job = cls(
            domain=domain,
            trials=trials,
            episodes=episodes,
            seed=int(data.pop("seed", 0)),
            learner=_build(TDSettings, learner, "learner", {"lambda": "lam"}),
            tile_coding=_build(TileCoderSpec, tiles, "tile_coding"),
            domain_options=dict(data.pop("domain_options", None) or {}),
            heuristic=_build(HeuristicSpec, heuristic, "heuristic"),
            schedule=_build(HeuristicSchedule, data.pop("schedule", None), "schedule"),
            build_cases=tuple(_build(CaseBuildSpec, b, "build_cases") for b in build),
            label=str(data.pop("label", "")),
            transfer=_value_transfer(data.pop("transfer", None)),
            first_trial=int(data.pop("first_trial", 0)),
            restart_return=str(data.pop("restart_return", "episode")),
        )
        if data:
            raise ValueError(f"learning job: unknown key(s) {sorted(data)}")
        if job.trials < 1 or job.episodes < 1:
            raise ValueError("trials and episodes must be >= 1")
        if job.first_trial < 0:
            raise ValueError(f"first_trial must be >= 0, got {job.first_trial}")
        if job.restart_return not in RESTART_RETURNS:
            raise ValueError(f"restart_return must be one of {RESTART_RETURNS}, got {job.restart_return!r}")
        return job


def _value_transfer(data: dict | None) -> ValueTransferSpec:
    data = dict(data or {})
    for key in ("projections", "action_maps"):
        if key in data:
            data[key] = tuple(tuple(int(v) for v in row) for row in data[key])
    if "weights" in data:
        data["weights"] = tuple(tuple(float(v) for v in row) for row in data["weights"])
    if "source_weights" in data:
        data["source_weights"] = tuple(float(v) for v in data["source_weights"])
    if data.get("source_tile_coding") is not None:
        data["source_tile_coding"] = _build(TileCoderSpec, data["source_tile_coding"], "transfer.source_tile_coding")
    return _build(ValueTransferSpec, data, "transfer")


def _plain(value):
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def job_to_dict(job: LearningJob) -> dict:
    """The inverse of ``LearningJob.from_dict`` (plain lists and dicts, YAML-safe)."""
    return _plain(asdict(job))


@dataclass
class JobResult:
    curves: LearningCurves
    agent: TDAgent
    # per build_cases entry: (spec, sampled states, Q(s, .) of the chosen trial)
    case_samples: list[tuple[CaseBuildSpec, np.ndarray, np.ndarray]] = field(default_factory=list)


# a draw of sampled states is the build's ``samples`` states; at most this many draws are made
# while looking for states whose actions do not all tie
MAX_SAMPLE_DRAWS = 100


def informative_samples(
    low: np.ndarray, high: np.ndarray, count: int, seed: int, values_of: Callable[[np.ndarray], np.ndarray]
) -> tuple[np.ndarray, np.ndarray, int]:
    """``count`` states uniform over [low, high] (the authors' case sampling) whose values
    ``values_of(states)`` (M, A) do not all tie, in sampling order, with their values and the
    number of states drawn.

    A state whose actions all tie (a cell the source learner never visited: Q = 0 for every
    action) has no best and no worst action, so it carries no knowledge for a case. States are
    drawn from one stream (``default_rng(seed).uniform``), ``count`` at a time, until
    ``count`` informative ones are kept; after ``MAX_SAMPLE_DRAWS`` draws it raises ValueError.
    """
    rng = np.random.default_rng(seed)
    low, high = np.asarray(low), np.asarray(high)
    kept_states, kept_values, kept, drawn = [], [], 0, 0
    while kept < count:
        if drawn >= MAX_SAMPLE_DRAWS * count:
            raise ValueError(f"only {kept} of {drawn} sampled states have actions that do not all tie (the source "
                             f"learner left the rest of its state box unvisited); {count} are needed")  # fmt: skip
        states = rng.uniform(low, high, (count, len(low)))
        values = np.asarray(values_of(states))
        drawn += count
        untied = values.max(axis=1) > values.min(axis=1)
        kept_states.append(states[untied])
        kept_values.append(values[untied])
        kept += int(untied.sum())
    return np.concatenate(kept_states)[:count], np.concatenate(kept_values)[:count], drawn


def make_heuristic(job: LearningJob, retriever: Retriever | None, mapping: np.ndarray | None):
    spec = job.heuristic
    if spec.type == "none":
        return None
    if spec.type == "hand_coded":
        return StateRuleHeuristic(HAND_CODED_RULES[spec.rules](), job.tile_coding.num_actions, spec.resolved_kind)
    if retriever is None or mapping is None:
        raise ValueError("a cases heuristic needs a case retriever and an action mapping")
    return CaseHeuristic(
        retriever,
        np.asarray(mapping),
        None if spec.action_projection is None else np.asarray(spec.action_projection),
        spec.resolved_kind,
        None if spec.projections is None else np.asarray(spec.projections),
        every_case_threshold(spec.similarity) if spec.seeds_values and spec.value_reach == "nearest" else None,
    )


def execute(
    job: LearningJob,
    env,
    *,
    retriever: Retriever | None = None,
    mapping: np.ndarray | None = None,
    on_episodes: Callable[[EpisodeBatch], None] | None = None,
    should_stop: Callable[[], bool] | None = None,
    on_step: Callable | None = None,
) -> JobResult:
    """Run ``job`` on ``env`` (N = job.trials lockstep instances of job.domain); ``on_step(env)``
    after every tick (``runner.run_learning``).

    For each ``job.build_cases`` entry, also returns ``entry.samples`` states sampled uniformly
    over the env's bounds whose actions do not all tie (``informative_samples``) with Q(s, .)
    of the chosen trial, for the case-base build.
    """
    check_case_box(job, env)
    agent = make_agent(job)
    heuristic = make_heuristic(job, retriever, mapping)
    advice = None
    if job.heuristic.seeds_values:  # the cases seed Q (Phi); with use: values the choice has no H
        spec = job.heuristic
        cases = heuristic
        if not spec.steers_choice:
            heuristic = None

        def advice(states: np.ndarray, rows: np.ndarray) -> np.ndarray:
            return cases.values(states, spec.value_scale, spec.value_margin, spec.value_projections == "sum", rows)

    curves = run_learning(env, agent, job.episodes, heuristic, job.schedule, on_episodes, should_stop, on_step,
                          job.restart_return, advice)  # fmt: skip
    return JobResult(curves, agent, case_samples(job, env, agent))


def make_agent(job: LearningJob) -> TDAgent:
    """The job's learners; with value transfer every Q adds the source prior
    (``l3_agent.core.value_transfer``), with case-seeded values the retrieved cases' Phi
    (``td.given_prior``)."""
    prior = value_prior(job.transfer, job.tile_coding, len(job.tile_coding.tile_widths))
    if job.heuristic.seeds_values:
        if prior is not None:
            raise ValueError("a learner takes value transfer or case-seeded values, not both")
        prior = given_prior(job.tile_coding)
    return TDAgent(job.tile_coding, job.learner, job.trials, job.seed, prior, job.first_trial)


def check_case_box(job: LearningJob, env) -> None:
    """Raise ValueError before any learning when the job builds cases from states sampled over
    ``env``'s state box and that box is unbounded (a gymnasium observation space may be). A
    remote environment knows its bounds after its first reset: then ``case_samples`` checks."""
    if not job.build_cases or not hasattr(env, "state_low"):
        return
    low, high = np.asarray(env.state_low, dtype=np.float64), np.asarray(env.state_high, dtype=np.float64)
    unbounded = [n for n, lo, hi in zip(env.state_names, low, high, strict=True) if not np.isfinite([lo, hi]).all()]
    if unbounded:
        raise ValueError(f"cases are sampled over {job.domain}'s state box, but {unbounded} is unbounded: set the "
                         "source's domain_options state_low and state_high")  # fmt: skip


def case_samples(job: LearningJob, env, agent: TDAgent) -> list[tuple[CaseBuildSpec, np.ndarray, np.ndarray]]:
    """For each ``job.build_cases`` entry: sampled states and Q(s, .) of the chosen trial."""
    out = []
    check_case_box(job, env)
    low, high = np.asarray(env.state_low, dtype=np.float64), np.asarray(env.state_high, dtype=np.float64)
    for build in job.build_cases:
        if build.samples < 1:
            raise ValueError(f"build_cases {build.name!r}: samples must be >= 1")
        trial = build.trial if build.trial >= 0 else job.trials + build.trial
        states, values, _ = informative_samples(low, high, build.samples, build.seed,
                                                lambda s, t=trial: agent.q_values(s, t))  # fmt: skip
        out.append((build, states, values))
    return out
