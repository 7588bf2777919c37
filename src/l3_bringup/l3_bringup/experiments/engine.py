"""The batch engine: a whole learning job (physics, CB-HARL choice, case retrieval, TD update)
in one compiled loop per trial, the trials spread over the machine's cores.

It composes the njit pieces of the package cores -- ``l3_sim.core.physics.physics_step`` (Eq. 9
of the mountain cars, the Acrobot), ``l3_casebase.core.index.best_case`` (Eqs. 8, 11, 14),
``l3_agent.core.heuristics`` masks (Eqs. 12, 13), ``l3_agent.core.schedule`` (xi, eta, cutoff,
kill switch, per-case credit) and
``l3_agent.core.td.start_trial``/``observe_trial``/``update_trial`` (Eqs. 1-4) -- in the order the lockstep runner
(``l3_agent.core.runner.run_learning``) calls them through Python, so the episodes are the same
bit for bit (tests/test_engine.py). Trials are independent (own weights, traces, random
streams and start states), so running each to its end in a thread of its own changes nothing.

Domains with a ``kernel(episodes)`` method (``l3_sim.core.domain.DomainKernel``) run here; the
others (the PyBullet humanoid) and the node graph use the lockstep runner.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait
from typing import NamedTuple

import numpy as np
from numba import njit

from l3_agent.core.heuristics import CaseHeuristic, StateRuleHeuristic, case_mask_row, case_value_row, rule_mask_row
from l3_agent.core.job import JobResult, LearningJob, case_samples, make_agent, make_heuristic
from l3_agent.core.runner import EpisodeBatch, LearningCurves
from l3_agent.core.schedule import ScheduleState, credit_step, end_episode, first_choice, heuristic_on, note_case
from l3_agent.core.td import HEURISTIC_KINDS, TDAgent, observe_trial, start_trial, trial_rows, update_trial
from l3_casebase.core import CaseBase
from l3_casebase.core.index import (
    METRICS,
    NO_GRID,
    STACK_SIZE,
    best_case,
    best_case_and_sum,
    build_tree,
    threshold_cost,
)
from l3_casebase.core.retrieval import check_query, retrieve
from l3_sim.core.domain import DomainKernel
from l3_sim.core.physics import COMPILED_PHYSICS, physics_step

NO_HEURISTIC, STATE_RULES, CASES = 0, 1, 2
EPISODES_PER_CALL = 25  # between progress reports and stop checks


class HeuristicKernel(NamedTuple):
    """A heuristic source as arrays: state rules (Eq. 13) or cases (Eq. 12) with their index."""

    type: int
    kind: int  # index into td.HEURISTIC_KINDS
    rule_index: np.ndarray
    rule_sign: np.ndarray
    rule_bound: np.ndarray
    rule_action: np.ndarray
    tree: object  # l3_casebase.core.index.CaseTree
    grid: object  # l3_casebase.core.index.CaseGrid
    case_actions: np.ndarray  # source action of each case
    projections: np.ndarray  # (P, d) Eq. 11 read-outs
    metric: int
    bound: float  # the largest accepted cost (index.threshold_cost)
    target_to_source: np.ndarray
    action_projection: np.ndarray
    advice: bool  # the cases seed the values (case_value_row into the prior row), no H in the choice
    case_returns: np.ndarray  # R of each case (advice)
    value_scale: float
    value_margin: float
    value_sum: bool  # advice: R is the sum over the projections' nearest cases (else the matched case's)
    value_bound: float  # advice: the largest cost of the level's queries (``bound``, or every case: nearest)
    value_reach: bool  # advice: a state whose case favours nothing gets the level (else 0: value_reach scope)


class EpisodeArrays(NamedTuple):
    """Per-trial progress through the job, and the learning curves being filled."""

    state: np.ndarray  # (N, d) current state
    env_steps: np.ndarray  # (N,) steps into the episode
    episode: np.ndarray  # (N,) episodes finished
    total: np.ndarray  # (N,) return so far
    returns: np.ndarray  # (N, E)
    steps: np.ndarray  # (N, E)
    xi: np.ndarray  # (N, E)
    heuristic_fraction: np.ndarray  # (N, E)
    point: np.ndarray  # (N, case dimension) retrieval scratch
    stack: np.ndarray  # (N, index.STACK_SIZE) retrieval scratch


_EMPTY_I = np.zeros(0, dtype=np.int64)
_EMPTY_F = np.zeros(0)


def heuristic_kernel(job: LearningJob, case_base: CaseBase | None, mapping: np.ndarray | None) -> HeuristicKernel:
    """The job's heuristic (``l3_agent.core.job.make_heuristic``) in the engine's form."""
    spec = job.heuristic
    retriever = None
    if case_base is not None:

        def retriever(states: np.ndarray, projections=spec.projections, threshold: float = spec.threshold):
            return retrieve(case_base, states, similarity=spec.similarity, threshold=threshold, projections=projections)

    source = make_heuristic(job, retriever, mapping)
    dummy = build_tree(np.zeros((1, 1)), np.ones((1, 1)))
    base = dict(
        type=NO_HEURISTIC,
        kind=0,
        rule_index=_EMPTY_I,
        rule_sign=_EMPTY_F,
        rule_bound=_EMPTY_F,
        rule_action=_EMPTY_I,
        tree=dummy,
        grid=NO_GRID,
        case_actions=_EMPTY_I,
        projections=np.zeros((1, 1), dtype=np.int64),
        metric=0,
        bound=0.0,
        target_to_source=_EMPTY_I,
        action_projection=_EMPTY_I,
        advice=False,
        case_returns=_EMPTY_F,
        value_scale=0.0,
        value_margin=0.0,
        value_sum=False,
        value_bound=0.0,
        value_reach=False,
    )
    if source is None:
        return HeuristicKernel(**base)
    base["kind"] = HEURISTIC_KINDS.index(source.kind)
    if isinstance(source, StateRuleHeuristic):
        index, sign, bound, action = source.arrays()
        return HeuristicKernel(**{**base, "type": STATE_RULES, "rule_index": index, "rule_sign": sign,
                                  "rule_bound": bound, "rule_action": action})  # fmt: skip
    assert isinstance(source, CaseHeuristic) and case_base is not None
    width = len(job.tile_coding.tile_widths)
    probe = np.zeros((1, width))
    _, projections = check_query(case_base, probe, spec.similarity, spec.threshold, spec.projections)
    metric = METRICS[spec.similarity]
    bound = float(threshold_cost(metric, float(spec.threshold)))
    reach = source.value_threshold is not None
    return HeuristicKernel(
        **{
            **base,
            "type": CASES if spec.steers_choice else NO_HEURISTIC,
            "advice": spec.seeds_values,
            "case_returns": np.ascontiguousarray(case_base.expected_returns, dtype=np.float64),
            "value_scale": float(spec.value_scale),
            "value_margin": float(spec.value_margin),
            "value_sum": spec.value_projections == "sum",
            "value_bound": float(threshold_cost(metric, source.value_threshold)) if reach else bound,
            "value_reach": reach,
            "tree": case_base.tree(),
            "grid": case_base.grid(spec.similarity),
            "case_actions": case_base.actions,
            "projections": projections,
            "metric": metric,
            "bound": bound,
            "target_to_source": source.target_to_source,
            "action_projection": source.projection_table,
        }
    )


@njit(cache=True, inline="always")
def _case_mask(state, hk, mask_row, point, stack):
    """Eq. 12 at ``state`` from the retrieved case; returns the case behind the mask (-1: none)."""
    case, _, projection = best_case(hk.tree, hk.grid, state, hk.projections, hk.metric, hk.bound, point, stack)
    return _mask_of_case(case, projection, hk, mask_row)


@njit(cache=True, inline="always")
def _mask_of_case(case, projection, hk, mask_row):
    """Eq. 12 from case ``case`` (-1: none) matched on ``projection``; the case behind the mask."""
    action = hk.case_actions[case] if case >= 0 else -1
    case_mask_row(case >= 0, action, projection, hk.target_to_source, hk.action_projection, mask_row)
    for a in range(mask_row.shape[0]):
        if mask_row[a]:
            return case
    return -1


@njit(cache=True, inline="always")
def _mask_for(i, state, hk, sched, srule, mask_row, prior_row, point, stack):
    """Trial i's favoured actions at ``state`` (none once its schedule switched H off) into its
    row of the mask, and the case behind them into its schedule (``note_case``); with advice,
    the case-seeded values Phi(state, .) into its prior row. ``point`` and ``stack`` are its
    retrieval scratch rows."""
    favoured = -1
    if hk.advice:  # one query per projection, reaching value_bound, gives the projections' sum and
        # Eq. 11's case (the nearest over them; in the retrieval's scope when its cost is within bound)
        near, cost, projection, total = best_case_and_sum(hk.tree, hk.grid, state, hk.projections, hk.metric,
                                                          hk.value_bound, point, stack, hk.case_returns)  # fmt: skip
        favoured = _mask_of_case(near if cost <= hk.bound else -1, projection, hk, mask_row)
        if hk.value_reach:
            value = 0.0 if near < 0 else (total if hk.value_sum else hk.case_returns[near])
        else:
            value = 0.0 if favoured < 0 else (total if hk.value_sum else hk.case_returns[favoured])
        case_value_row(mask_row, value, hk.value_scale, hk.value_margin, prior_row)
    case = -1
    if hk.type == NO_HEURISTIC or not heuristic_on(i, sched, srule):
        mask_row.fill(False)
    elif hk.type == STATE_RULES:
        rule_mask_row(state, hk.rule_index, hk.rule_sign, hk.rule_bound, hk.rule_action, mask_row)
    elif hk.advice:  # (use: both) the advice's query left Eq. 12's mask in mask_row and its case
        case = favoured
    else:
        case = _case_mask(state, hk, mask_row, point, stack)
    note_case(i, case, sched, srule)


@njit(cache=True, inline="always")
def _favoured_q(mask_row, q_row):
    """Q of the first favoured action (0 when none is favoured)."""
    for a in range(mask_row.shape[0]):
        if mask_row[a]:
            return q_row[a]
    return 0.0


@njit(cache=True, inline="always")
def _noted_choice(i, mask_row, q_row, lr, sched):
    """``first_choice`` for the action trial i just chose at an episode's start."""
    a = lr.actions[i]
    first_choice(i, mask_row[a], lr.deviated[i], _favoured_q(mask_row, q_row), q_row[a], sched)


@njit(cache=True)
def _begin(starts, ep, hk, sched, srule, rule, coder, vp, lr, mask):
    for i in range(ep.state.shape[0]):
        ep.state[i, :] = starts[i, 0]
        _mask_for(i, ep.state[i], hk, sched, srule, mask[i], lr.prior[i], ep.point[i], ep.stack[i])
        start_trial(i, ep.state[i], mask, hk.kind, sched.eta, sched.xi_now, srule.deviation, rule.epsilon, coder, vp,
                    lr, trial_rows(lr, i))  # fmt: skip
        _noted_choice(i, mask[i], lr.q[i], lr, sched)


@njit(cache=True, _nrt=False)
def _run_trial(i, kind, params, push, max_steps, starts, stop, ep, hk, sched, srule, rule, coder, vp, lr, mask):
    """Advance trial i until it has finished ``stop`` episodes (or all of its own).

    Compiled without numba's reference counting (``_nrt=False``; nothing here allocates): in a
    loop with this many branches numba cannot prune the counts it adds around every array
    passed to an inlined helper, and those atomic updates were a large share of each step
    (numba issue #2350 shows the same effect and the same remedy). Every row view is taken
    before the loop as well (see ``td.TrialRows``); slices are filled with ``fill`` or a loop,
    which need no runtime."""
    episodes = starts.shape[1]
    last = min(stop, episodes)
    state, mask_row, point, stack = ep.state[i], mask[i], ep.point[i], ep.stack[i]
    rows = trial_rows(lr, i)
    while ep.episode[i] < last:
        reward, terminated = physics_step(kind, state, push, lr.actions[i], params)
        ep.env_steps[i] += 1
        truncated = not terminated and ep.env_steps[i] >= max_steps
        ep.total[i] += reward
        if hk.type != NO_HEURISTIC or hk.advice:  # (without either the mask stays all False)
            if terminated:
                mask_row.fill(False)
                if hk.advice:  # (a given prior at the end is never read: 0, as the lockstep runner's)
                    rows.prior.fill(0.0)
                note_case(i, -1, sched, srule)
            else:
                _mask_for(i, state, hk, sched, srule, mask_row, rows.prior, point, stack)
        delta, cut = observe_trial(i, reward, terminated, state, mask, hk.kind, sched.eta, sched.xi_now,
                                   srule.deviation, rule, coder, vp, lr, rows)  # fmt: skip
        if terminated:
            credit_step(i, delta, False, False, 0.0, 0.0, sched, srule)
        else:
            credit_step(i, delta, mask_row[lr.actions[i]], lr.deviated[i], _favoured_q(mask_row, rows.q),
                        rows.q[lr.actions[i]], sched, srule)  # fmt: skip
        update_trial(i, delta, cut, rule, lr, rows)
        if not (terminated or truncated):
            continue
        e = ep.episode[i]
        length = ep.env_steps[i]
        ep.returns[i, e] = ep.total[i]
        ep.steps[i, e] = length
        ep.xi[i, e] = sched.xi[i]
        ep.heuristic_fraction[i, e] = lr.overrides[i] / max(length, 1)
        end_episode(i, ep.total[i], sched, srule)
        ep.episode[i] += 1
        ep.total[i] = 0.0
        ep.env_steps[i] = 0
        lr.overrides[i] = 0
        if ep.episode[i] < episodes:
            for k in range(state.shape[0]):
                state[k] = starts[i, ep.episode[i], k]
            _mask_for(i, state, hk, sched, srule, mask_row, rows.prior, point, stack)
            start_trial(i, state, mask, hk.kind, sched.eta, sched.xi_now, srule.deviation, rule.epsilon, coder, vp,
                        lr, rows)  # fmt: skip
            _noted_choice(i, mask_row, rows.q, lr, sched)


@njit(cache=True, nogil=True, _nrt=False)
def _run(kind, params, push, max_steps, starts, stop, ep, hk, sched, srule, rule, coder, vp, lr, mask):
    """``_run_trial`` on one trial's own rows (trial 0 of these arrays) without the GIL, so one
    Python thread per core runs trials side by side."""
    _run_trial(0, kind, params, push, max_steps, starts, stop, ep, hk, sched, srule, rule, coder, vp, lr, mask)


_OWN_ROW_BYTES = 4096  # per-trial rows smaller than this get cache lines of their own


class OwnRows(NamedTuple):
    """One trial's rows of the shared arrays, and the private copies to hand back."""

    rows: tuple  # the shared tuple's shape, each array replaced by trial i's (1, ...) row
    copies: list  # (private row, shared array) pairs; the other rows are views


def _own_row(a: np.ndarray, i: int, copies: list) -> np.ndarray:
    """Row i of ``a`` as a (1, ...) array: a view when the row is large, else a copy on cache lines
    no other trial's row shares (threads writing neighbouring rows would make the line bounce
    between cores on every step), noted in ``copies``."""
    row = a[i : i + 1]
    if row.nbytes >= _OWN_ROW_BYTES:
        return row
    line = 64
    buffer = np.empty(row.nbytes + 2 * line, dtype=np.uint8)
    start = -buffer.ctypes.data % line
    out = buffer[start : start + row.nbytes].view(a.dtype).reshape(row.shape)
    out[...] = row
    copies.append((out, a))
    return out


def _own_rows(shared: tuple, i: int) -> OwnRows:
    """Trial i's rows of ``shared`` (named tuples of arrays, or arrays)."""
    copies: list = []
    rows = tuple(_own_row(t, i, copies) if isinstance(t, np.ndarray) else type(t)(*(_own_row(a, i, copies) for a in t))
                 for t in shared)  # fmt: skip
    return OwnRows(rows, copies)


def _give_back(own: OwnRows, i: int) -> None:
    """Copy trial i's private rows back into the shared arrays."""
    for mine, theirs in own.copies:
        theirs[i : i + 1] = mine


def run_batch(
    kernel: DomainKernel,
    agent: TDAgent,
    hk: HeuristicKernel | Sequence[HeuristicKernel],
    schedule: ScheduleState,
    on_episodes: Callable[[EpisodeBatch], None] | None = None,
    should_stop: Callable[[], bool] | None = None,
    *,
    threads: int | None = None,
) -> LearningCurves:
    """``run_learning`` for a compiled domain: same arguments in array form, same curves; ``hk``
    is every trial's heuristic or a sequence of one per trial (each trial's own case base)."""
    n, episodes, d = kernel.starts.shape
    hks = [hk] * n if isinstance(hk, HeuristicKernel) else list(hk)
    if len(hks) != n:
        raise ValueError(f"{len(hks)} heuristics for {n} trials")
    hk = hks[0]
    if kernel.kind not in COMPILED_PHYSICS:
        raise ValueError(f"no compiled physics for domain kind {kernel.kind}; known: {COMPILED_PHYSICS}")
    if n != agent.num_trials:
        raise ValueError(f"the domain has {n} trials, the agent {agent.num_trials}")
    ep = EpisodeArrays(
        np.zeros((n, d)),
        np.zeros(n, dtype=np.int64),
        np.zeros(n, dtype=np.int64),
        np.zeros(n),
        np.zeros((n, episodes)),
        np.zeros((n, episodes), dtype=np.int64),
        np.zeros((n, episodes)),
        np.zeros((n, episodes)),
        np.zeros((n, hk.projections.shape[1])),
        np.zeros((n, STACK_SIZE), dtype=np.int64),
    )
    mask = np.zeros((n, agent.spec.num_actions), dtype=np.bool_)
    sched, srule = schedule.arrays, schedule.rule
    lr, push = agent.learners, np.ascontiguousarray(kernel.push, dtype=np.float64)
    starts = np.ascontiguousarray(kernel.starts, dtype=np.float64)
    lr.overrides[:] = 0
    shared = (ep, sched, lr, mask)  # each thread steps a trial on its own rows of these
    own = [_own_rows(shared, i) for i in range(n)]
    for i in range(n):
        ep_i, sched_i, lr_i, mask_i = own[i].rows
        _begin(starts[i : i + 1], ep_i, hks[i], sched_i, srule, agent.rule, agent.coder, agent.value_prior, lr_i,
               mask_i)  # fmt: skip
        _give_back(own[i], i)
    stops = [min(stop, episodes) for stop in range(EPISODES_PER_CALL, episodes + EPISODES_PER_CALL, EPISODES_PER_CALL)]

    def advance(i: int, k: int) -> tuple[int, int]:
        """Run trial i to ``stops[k]`` episodes."""
        ep_i, sched_i, lr_i, mask_i = own[i].rows
        _run(kernel.kind, kernel.params, push, kernel.max_steps, starts[i : i + 1], stops[k], ep_i, hks[i], sched_i,
             srule, agent.rule, agent.coder, agent.value_prior, lr_i, mask_i)  # fmt: skip
        _give_back(own[i], i)
        return i, k

    def report(k: int) -> None:
        first = stops[k - 1] if k else 0
        rows, cols = np.repeat(np.arange(n), stops[k] - first), np.tile(np.arange(first, stops[k]), n)
        on_episodes(EpisodeBatch(rows, cols, ep.returns[rows, cols], ep.steps[rows, cols], ep.xi[rows, cols],
                                 ep.heuristic_fraction[rows, cols]))  # fmt: skip

    # Each trial's next stretch starts as soon as its last one ends (no waiting for the slowest
    # trial); stretches are reported in order once every trial has finished them. Asked to
    # stop, every trial still runs to the furthest stop any has begun, so all end level.
    last = 0 if should_stop is not None and should_stop() else len(stops)
    finished, reported, begun = [0] * len(stops), 0, 0
    with ThreadPoolExecutor(max(1, min(threads or os.cpu_count() or 1, n))) as pool:
        pending = {pool.submit(advance, i, 0) for i in range(n)} if last else set()
        while pending:
            complete, pending = wait(pending, return_when=FIRST_COMPLETED)
            for future in complete:
                i, k = future.result()
                finished[k] += 1
                if last == len(stops) and should_stop is not None and should_stop():
                    last = begun + 1
                if k + 1 < last:
                    pending.add(pool.submit(advance, i, k + 1))
                    begun = max(begun, k + 1)
            while reported < last and finished[reported] == n:
                if on_episodes is not None:
                    report(reported)
                reported += 1
    tallies = schedule.tallies() if hk.type == CASES else None
    cases = None if tallies is None else tallies.statistics()
    return LearningCurves(ep.returns, ep.steps, ep.xi, ep.heuristic_fraction, cases, tallies)


def supports(env) -> bool:
    """Whether ``env`` has compiled physics the engine can run."""
    return callable(getattr(env, "kernel", None))


def execute_batch(
    job: LearningJob,
    env,
    *,
    case_base: CaseBase | Sequence[CaseBase] | None = None,
    mapping: np.ndarray | None = None,
    on_episodes: Callable[[EpisodeBatch], None] | None = None,
    should_stop: Callable[[], bool] | None = None,
    threads: int | None = None,
) -> JobResult:
    """``l3_agent.core.job.execute`` on the engine: the case base is queried in the kernel;
    ``case_base`` is every trial's or a sequence of one per trial (``heuristic.per_trial``)."""
    agent = make_agent(job)
    if isinstance(case_base, (list, tuple)):
        hk = [heuristic_kernel(job, cb, mapping) for cb in case_base]
        cases = max(len(h.case_actions) for h in hk)  # (the per-case tallies index any trial's cases)
    else:
        hk = heuristic_kernel(job, case_base, mapping)
        cases = len(hk.case_actions)
    schedule = ScheduleState(job.schedule, job.trials, cases, seed=job.seed, first_trial=job.first_trial)
    curves = run_batch(env.kernel(job.episodes), agent, hk, schedule, on_episodes, should_stop, threads=threads)
    return JobResult(curves, agent, case_samples(job, env, agent))
