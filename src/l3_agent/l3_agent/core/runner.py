"""The lockstep learning loop shared by the in-process batch runner and the agent node.

``run_learning`` needs only an environment (``reset()``/``step(actions)`` as in
``l3_sim.core.domain``) and optionally a heuristic source; the node passes service clients, a
batch run passes the cores themselves, so both produce identical episodes for one seed.
Trials reset on their own; a trial that has finished its episodes is held (action -1). A trial
the domain restarts inside a continuing episode (``final_states`` != ``states`` without an end:
the humanoid after reaching equilibrium or falling) goes on as ``restart_return`` says:

* ``episode`` (the default): the learner's return is the episode's, which goes on across the
  restart, as the curve counts it (Fig. 8: goals per 120 s episode). The transition into the
  restart is an ordinary one whose next state is the new start: the TD target is
  ``r + gamma Q(s_restart, a')`` (``max_b Q(s_restart, b)`` for Q-learning; Eqs. 1-2) and the
  traces go on.
* ``attempt``: the restart ends the learner's attempt (a terminal transition ``delta = r -
  Q(s, a)``, traces cleared, a first action at the new state) while the episode's return and
  length go on. With -1 a step, a quick fall is then worth more to the learner than a slow goal.

``advice(states, rows)`` (the case-seeded values, ``CaseHeuristic.values``) gives P(s, .) of
every state the learner reads (``rows``: their trials), for an agent built with a given prior
(``td.given_prior``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from l3_agent.core.heuristics import CaseHeuristic, HeuristicSource
from l3_agent.core.schedule import CaseStatistics, CaseTallies, HeuristicSchedule, ScheduleState
from l3_agent.core.td import TDAgent


class Environment(Protocol):
    """``l3_sim.core.domain``'s reset/step. A remote environment may also offer
    ``step_async(actions)``: send the step and return a callable that waits for its result."""

    def reset(self, seed: int | None = None): ...

    def step(self, actions: np.ndarray): ...


def _stepper(env: Environment, meanwhile: Callable[[], None]) -> Callable[[np.ndarray], object]:
    """``env.step``; for a remote environment (``step_async``), a step during which ``meanwhile`` runs."""
    begin = getattr(env, "step_async", None)
    if begin is None:
        return env.step

    def step(actions: np.ndarray):
        finish = begin(actions)
        meanwhile()
        return finish()

    return step


CURVE_KEYS = ("returns", "steps", "xi", "heuristic_fraction")
RESTART_RETURNS = ("episode", "attempt")


@dataclass
class LearningCurves:
    """Per trial and episode: return, steps, xi in force, share of heuristic overrides; and, for
    a case heuristic, the per-case statistics of the run (``schedule.CaseStatistics``) and,
    where the run was in this process, the per-trial rows they come from (``CaseTallies``:
    ``stack`` joins the curves of runs of consecutive trials into one)."""

    returns: np.ndarray  # (N, E)
    steps: np.ndarray  # (N, E)
    xi: np.ndarray  # (N, E)
    heuristic_fraction: np.ndarray  # (N, E)
    cases: CaseStatistics | None = None
    case_tallies: CaseTallies | None = None

    @classmethod
    def stack(cls, parts: list[LearningCurves]) -> LearningCurves:
        """The curves of runs of consecutive trials (shards, in trial order) as one run's:
        their rows in order, the case statistics recomputed from the stacked tallies."""
        if not parts:
            raise ValueError("no curves to stack")
        with_cases = [p.cases is not None for p in parts]
        if any(with_cases) and not all(p.case_tallies is not None for p in parts):
            raise ValueError("curves with case statistics stack only with their per-trial tallies")
        tallies = CaseTallies.stack([p.case_tallies for p in parts]) if any(with_cases) else None
        return cls(*(np.concatenate([getattr(p, k) for p in parts]) for k in CURVE_KEYS),
                   cases=None if tallies is None else tallies.statistics(), case_tallies=tallies)  # fmt: skip

    def to_dict(self) -> dict:
        out = {k: getattr(self, k).tolist() for k in CURVE_KEYS}
        if self.cases is not None:
            out["cases"] = self.cases.to_dict()
        return out

    @classmethod
    def from_dict(cls, data: dict) -> LearningCurves:
        cases = CaseStatistics.from_dict(data["cases"]) if data.get("cases") else None
        return cls(**{k: np.asarray(data[k]) for k in CURVE_KEYS}, cases=cases)


@dataclass(frozen=True)
class EpisodeBatch:
    """Episodes that ended in one tick (for progress and the episode_stats topic)."""

    trials: np.ndarray
    episodes: np.ndarray
    returns: np.ndarray
    steps: np.ndarray
    xi: np.ndarray
    heuristic_fraction: np.ndarray


def run_learning(
    env: Environment,
    agent: TDAgent,
    episodes: int,
    heuristic: HeuristicSource | None = None,
    schedule: HeuristicSchedule | None = None,
    on_episodes: Callable[[EpisodeBatch], None] | None = None,
    should_stop: Callable[[], bool] | None = None,
    on_step: Callable[[Environment], None] | None = None,
    restart_return: str = "episode",
    advice: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
) -> LearningCurves:
    """Learn ``episodes`` episodes in every trial of ``env`` (the module docstring, also for
    ``restart_return`` and ``advice``); ``on_episodes`` gets the episodes each tick ended,
    ``on_step`` the environment after each tick (an observer: a live view draws it)."""
    if episodes < 1:
        raise ValueError("episodes must be >= 1")
    if restart_return not in RESTART_RETURNS:
        raise ValueError(f"unknown restart_return {restart_return!r}; expected one of {RESTART_RETURNS}")
    attempts = restart_return == "attempt"
    n = agent.num_trials
    sched = ScheduleState(schedule or HeuristicSchedule(), n, seed=agent.seed, first_trial=agent.first_trial)
    kind = heuristic.kind if heuristic is not None else "advantage"
    curves = LearningCurves(
        np.zeros((n, episodes)),
        np.zeros((n, episodes), dtype=np.int64),
        np.zeros((n, episodes)),
        np.zeros((n, episodes)),
    )

    def mask_for(states: np.ndarray, rows: np.ndarray) -> np.ndarray | None:
        """The favoured actions at ``states`` of the trials ``rows`` (their ``xi_now`` set from
        the case behind them; the other trials' masks are empty)."""
        if heuristic is None:
            return None
        out = np.zeros((n, agent.spec.num_actions), dtype=bool)
        cases = np.full(n, -1, dtype=np.int64)
        on = rows & sched.enabled
        if on.any():
            out[on], cases[on] = heuristic.select(states[on], np.flatnonzero(on))
        sched.note_cases(rows, cases)
        return out

    trials = np.arange(n)

    def prior_at(states: np.ndarray, rows: np.ndarray) -> np.ndarray | None:
        """The advice's P(s, .) at ``states`` in the trials ``rows`` (0 in the others)."""
        if advice is None:
            return None
        out = np.zeros((n, agent.spec.num_actions))
        if rows.any():
            out[rows] = advice(states[rows], np.flatnonzero(rows))
        return out

    def choices(mask: np.ndarray | None) -> tuple:
        """Per trial, of the action just chosen: (follows the favoured action, passed over it,
        Q of the first favoured action, Q of the action)."""
        if mask is None:
            none = np.zeros(n, dtype=bool)
            return none, none, np.zeros(n), np.zeros(n)
        q = agent.current_q
        first = np.argmax(mask, axis=1)
        q_favoured = np.where(mask.any(axis=1), q[trials, first], 0.0)
        return mask[trials, agent.actions], agent.deviated.copy(), q_favoured, q[trials, agent.actions].copy()

    def start(rows: np.ndarray, at: np.ndarray) -> None:
        mask = mask_for(at, rows)
        agent.start(rows, at, mask, kind, sched.xi_now, sched.eta, deviation=sched.rule.deviation,
                    prior=prior_at(at, rows))  # fmt: skip
        sched.first_choices(rows, *choices(mask))

    states = np.asarray(env.reset().states)
    # the weight updates of the last transitions (deferred below) overlap a remote step
    step = _stepper(env, agent.apply_updates)
    everyone = np.ones(n, dtype=bool)
    agent.overrides[:] = 0
    start(everyone, states)
    episode = np.zeros(n, dtype=np.int64)
    total = np.zeros(n)
    length = np.zeros(n, dtype=np.int64)
    while True:
        active = episode < episodes
        if not active.any() or (should_stop is not None and should_stop()):
            break
        result = step(np.where(active, agent.actions, -1))
        if on_step is not None:
            on_step(env)
        final = np.asarray(result.final_states)
        terminated = np.asarray(result.terminated, dtype=bool)
        ended = active & (terminated | np.asarray(result.truncated, dtype=bool))
        # a trial the domain restarted inside a continuing episode (the humanoid after a goal or
        # a fall): with ``episode`` its transition leads into the new start (bootstrapped there);
        # with ``attempt`` the attempt ends (no bootstrap) and it starts afresh from the new state.
        # Either way the episode's return and length go on
        states = np.asarray(result.states)
        restarted = active & ~ended & (final != states).any(axis=1)
        stops = terminated | restarted if attempts else terminated
        following = final if attempts else np.where(restarted[:, None], states, final)
        total += np.where(active, result.rewards, 0.0)
        length += active
        going = active & ~stops
        mask = mask_for(following, going)
        sched.note_cases(active & stops, np.full(n, -1, dtype=np.int64))
        agent.step(active, result.rewards, stops, following, mask, kind, sched.xi_now, sched.eta,
                   deviation=sched.rule.deviation, defer_update=True, prior=prior_at(following, going))  # fmt: skip
        follows, deviated, q_favoured, q_taken = choices(mask)
        sched.credit(active, agent.deltas, going & follows, going & deviated, q_favoured, q_taken)
        if attempts and restarted.any():
            start(restarted, states)
        if not ended.any():
            continue
        rows = np.flatnonzero(ended)
        cols = episode[rows]
        frac = agent.overrides[rows] / np.maximum(length[rows], 1)
        curves.returns[rows, cols] = total[rows]
        curves.steps[rows, cols] = length[rows]
        curves.xi[rows, cols] = sched.xi[rows]
        curves.heuristic_fraction[rows, cols] = frac
        if on_episodes is not None:
            on_episodes(EpisodeBatch(rows, cols, total[rows].copy(), length[rows].copy(), sched.xi[rows].copy(), frac))
        sched.end_episodes(ended, total)
        episode[rows] += 1
        total[rows] = 0.0
        length[rows] = 0
        agent.overrides[rows] = 0
        restart = ended & (episode < episodes)
        if restart.any():
            start(restart, states)
    if isinstance(heuristic, CaseHeuristic):
        curves.case_tallies = sched.tallies()
        curves.cases = curves.case_tallies.statistics()
    return curves
