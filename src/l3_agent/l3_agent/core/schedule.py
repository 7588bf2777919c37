"""Per-trial schedule of the heuristic's influence (paper Sec. 3 and Fig. 7), and per-case credit.

The paper's three schedules: ``xi`` (Eq. 3) and ``eta`` (Eq. 4) are multiplied by their decay
factors at the end of every episode, and the heuristic is switched off for a trial from
``cutoff_episode`` on (Fig. 7c). With ``kill_switch_bad_episodes`` set it is also switched off
once that many of the trial's episodes returned ``<= bad_return`` (the authors' learn3D
safeguard: 100 episodes at <= -4990, absent from the paper).

``credit: deviation`` is an adaptive rule that withdraws each case where following it does
worse than the agent's own choice, with no kill switch. Where a retrieved case ``k`` favours an
action ``a_c`` (Eq. 12), the learner passes it over with probability ``deviation`` for its own
best unfavoured action ``b`` (``td._choose``). The step then tests the case: its TD target
``y_b = r + gamma Q(s', a')`` (Eq. 2; it does not depend on the optimistic initial Q(s, b)) is
what ``b`` gave, ``Q(s, a_c)`` what the learner expects of following the case. The case's
credit is an exponential average of their difference, with rate ``beta = credit_rate``::

    c_k <- c_k + beta ((Q(s, a_c) - y_b) - c_k)

and its weight in the action choice (Eq. 3 with a ``xi`` per case)::

    xi_k = xi w_k,   w_k = clip(1 + c_k / kappa, 0, 1)     (kappa = credit_tolerance)

full weight while following the case is expected to do at least as well as the deviation did
(``c_k >= 0``), none once the deviations did ``kappa`` better on average (reward units; the
mountain cars' reward is -1 per step). A misleading case (argmin: the worst action) loses the
comparison and fades on its own. The deviations are not free: they are the learner's own,
untrained choices, and with good (argmax) cases they cost part of the jumpstart
(``l3 reproduce trust`` measures both).

``reuse`` is probabilistic policy reuse (pi-reuse; Fernandez & Veloso 2006) with the case
policy as the past policy: at a decision where a case answers, the trial follows it (the HARL
choice of Eq. 3 with ``xi``: with xi = eta = 1 the case's action wins) with probability psi,
and otherwise acts on its own Q alone (xi = 0 for that choice; its epsilon-greedy policy).
psi starts at ``reuse`` and is multiplied by ``reuse_decay`` at the end of every episode::

    psi_e = reuse * reuse_decay ** e

The draws come from one stream per trial (``rng.seed_streams`` of the job's seed, a stream
of its own), so a trial draws the same in the batch engine, the lockstep runner, the graph
and a shard. The learner's update is its own (``TDSettings.algorithm``): with Q-learning the
target ``max_b Q(s', b)`` does not depend on which policy acted (off-policy), with SARSA(lambda)
the case's moves are on-policy samples until psi has decayed.

Per trial and case the state also keeps the statistics a run reports (``CaseStatistics``:
``metrics.json`` and the cases plot): uses (decisions that followed the case), episodes that
used it and the sum of their returns (the return after use), and the credit. Those per-trial
rows (``CaseTallies``) are what a run of part of the trials (a shard) hands on: the rows of all
shards, stacked in trial order, give the whole run's statistics to the bit.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit

from l3_agent.core.rng import next_uniform, seed_streams

CREDIT_RULES = ("none", "deviation")
REUSE_STREAM = 0x5E05E  # pi-reuse's streams: the job's seed with this word, apart from the learners'


@dataclass(frozen=True)
class HeuristicSchedule:
    xi: float = 1.0
    xi_decay: float = 0.999999  # code; paper's "decay of 1e-4" read as 0.9999
    eta: float = 1.0
    eta_decay: float = 1.0
    cutoff_episode: int | None = None
    kill_switch_bad_episodes: int | None = 100
    bad_return: float = -4990.0
    credit: str = "none"  # none | deviation (the adaptive per-case rule of the module docstring)
    credit_rate: float = 0.01  # beta
    credit_tolerance: float = 1.0  # kappa, reward units
    credit_margin: float = 0.0  # mu, reward units
    deviation: float = 0.0  # probability of passing over a favoured action (td._choose)
    reuse: float = 0.0  # pi-reuse's psi at episode 0 (module docstring); 0: every choice is Eq. 3's
    reuse_decay: float = 1.0  # psi's factor at the end of every episode

    def __post_init__(self) -> None:
        if self.credit not in CREDIT_RULES:
            raise ValueError(f"unknown credit rule {self.credit!r}; expected one of {CREDIT_RULES}")
        if not 0.0 < self.credit_rate <= 1.0:
            raise ValueError("credit_rate must lie in (0, 1]")
        if self.credit_tolerance <= 0.0:
            raise ValueError("credit_tolerance must be positive")
        if not 0.0 <= self.deviation < 1.0:
            raise ValueError("deviation must lie in [0, 1)")
        if not (0.0 <= self.reuse <= 1.0 and 0.0 <= self.reuse_decay <= 1.0):
            raise ValueError("reuse and reuse_decay must lie in [0, 1]")

    def rule(self) -> ScheduleRule:
        return ScheduleRule(
            float(self.xi_decay),
            float(self.eta_decay),
            -1 if self.cutoff_episode is None else int(self.cutoff_episode),
            -1 if self.kill_switch_bad_episodes is None else int(self.kill_switch_bad_episodes),
            float(self.bad_return),
            CREDIT_RULES.index(self.credit),
            float(self.credit_rate),
            float(self.credit_tolerance),
            float(self.credit_margin),
            float(self.deviation),
            float(self.reuse),
            float(self.reuse_decay),
        )


class ScheduleRule(NamedTuple):
    """``HeuristicSchedule`` for the kernels (-1: no cutoff, no kill switch; credit: index)."""

    xi_decay: float
    eta_decay: float
    cutoff: int
    kill: int
    bad_return: float
    credit: int
    credit_rate: float
    credit_tolerance: float
    credit_margin: float
    deviation: float
    reuse: float
    reuse_decay: float


class ScheduleArrays(NamedTuple):
    """Per-trial schedule state; the (N, K) arrays are per trial and case."""

    xi: np.ndarray  # (N,) xi of the schedule
    eta: np.ndarray
    bad_episodes: np.ndarray
    episodes: np.ndarray
    xi_now: np.ndarray  # (N,) xi in force for the next choice (xi times the case's weight)
    case_now: np.ndarray  # (N,) case retrieved at the current state, -1 none
    case_taken: np.ndarray  # (N,) case whose favoured action the current action is, -1 none
    case_passed: np.ndarray  # (N,) case whose favoured action the current action passed over, -1 none
    q_favoured: np.ndarray  # (N,) then: Q(s, favoured action)
    q_taken: np.ndarray  # (N,) then: Q(s, action taken)
    credit: np.ndarray  # (N, K) c_k
    uses: np.ndarray  # (N, K) decisions that followed the case
    used_now: np.ndarray  # (N, K) bool: the case was followed in the running episode
    episodes_used: np.ndarray  # (N, K) episodes in which the case was followed
    return_sum: np.ndarray  # (N, K) sum of those episodes' returns
    psi: np.ndarray  # (N,) pi-reuse's probability of following a case this episode
    reuse_rng: np.ndarray  # (N,) uint64: each trial's stream of pi-reuse draws


@njit(cache=True, inline="always")
def heuristic_on(i, st, rule):
    """Whether trial i still uses its heuristic (cutoff and kill switch not reached)."""
    if rule.cutoff >= 0 and st.episodes[i] >= rule.cutoff:
        return False
    return not (rule.kill >= 0 and st.bad_episodes[i] >= rule.kill)


@njit(cache=True, inline="always")
def case_weight(i, k, st, rule):
    """w_k of the module docstring (1 without credit or without a case)."""
    if rule.credit == 0 or k < 0:
        return 1.0
    return max(0.0, min(1.0, 1.0 + (st.credit[i, k] + rule.credit_margin) / rule.credit_tolerance))


@njit(cache=True, inline="always")
def note_case(i, k, st, rule):
    """The heuristic at trial i's current state comes from case k (-1: none): set xi_now."""
    st.case_now[i] = k
    st.xi_now[i] = st.xi[i] * case_weight(i, k, st, rule)
    if rule.reuse > 0.0 and k >= 0 and next_uniform(st.reuse_rng, i) >= st.psi[i]:
        st.xi_now[i] = 0.0  # pi-reuse: this choice is the learner's own


@njit(cache=True, inline="always")
def credit_step(i, delta, follows, deviated, q_favoured, q_taken, st, rule):
    """After a transition whose TD error is ``delta``: count a use of the case its action
    followed, or update the credit of the case it passed over (``Q(s, a_c) - y_b`` with
    ``y_b = delta + Q(s, b)``); then note the case the next action follows or passes over,
    with Q of the favoured and of the taken action."""
    k = st.case_taken[i]
    if k >= 0:
        st.uses[i, k] += 1
        st.used_now[i, k] = True
    k = st.case_passed[i]
    if k >= 0 and rule.credit != 0:
        sample = st.q_favoured[i] - (delta + st.q_taken[i])
        st.credit[i, k] += rule.credit_rate * (sample - st.credit[i, k])
    first_choice(i, follows, deviated, q_favoured, q_taken, st)


@njit(cache=True, inline="always")
def first_choice(i, follows, deviated, q_favoured, q_taken, st):
    """An action was chosen at trial i's current state: note whether it follows or passes over
    the retrieved case."""
    st.case_taken[i] = st.case_now[i] if follows else -1
    st.case_passed[i] = st.case_now[i] if deviated else -1
    st.q_favoured[i] = q_favoured
    st.q_taken[i] = q_taken


@njit(cache=True, inline="always")
def end_episode(i, episode_return, st, rule):
    """Decay xi and eta of trial i, count a bad episode, advance its episode count, and add the
    return to the statistics of the cases followed in the episode."""
    st.xi[i] *= rule.xi_decay
    st.eta[i] *= rule.eta_decay
    st.psi[i] *= rule.reuse_decay
    st.xi_now[i] = st.xi[i]
    if episode_return <= rule.bad_return:
        st.bad_episodes[i] += 1
    st.episodes[i] += 1
    st.case_taken[i] = -1
    st.case_passed[i] = -1
    for k in range(st.used_now.shape[1]):
        if st.used_now[i, k]:
            st.used_now[i, k] = False
            st.episodes_used[i, k] += 1
            st.return_sum[i, k] += episode_return


@njit(cache=True)
def _enabled_all(st, rule, out):
    for i in range(out.shape[0]):
        out[i] = heuristic_on(i, st, rule)


@njit(cache=True)
def _end_all(ended, returns, st, rule):
    for i in range(ended.shape[0]):
        if ended[i]:
            end_episode(i, returns[i], st, rule)


@njit(cache=True)
def _note_all(which, cases, st, rule):
    for i in range(which.shape[0]):
        if which[i]:
            note_case(i, cases[i], st, rule)


@njit(cache=True)
def _credit_all(which, deltas, follows, deviated, q_favoured, q_taken, st, rule):
    for i in range(which.shape[0]):
        if which[i]:
            credit_step(i, deltas[i], follows[i], deviated[i], q_favoured[i], q_taken[i], st, rule)


@njit(cache=True)
def _weights_all(st, rule, out):
    for i in range(out.shape[0]):
        for k in range(out.shape[1]):
            out[i, k] = case_weight(i, k, st, rule)


@njit(cache=True)
def _first_all(which, follows, deviated, q_favoured, q_taken, st):
    for i in range(which.shape[0]):
        if which[i]:
            first_choice(i, follows[i], deviated[i], q_favoured[i], q_taken[i], st)


@dataclass(frozen=True)
class CaseTallies:
    """Per trial and case (N, K): what ``CaseStatistics`` sums or averages over the trials."""

    uses: np.ndarray  # (N, K) int: decisions that followed the case
    episodes_used: np.ndarray  # (N, K) int: episodes in which the case was followed
    return_sum: np.ndarray  # (N, K) sum of those episodes' returns
    credit: np.ndarray  # (N, K) c_k
    weight: np.ndarray  # (N, K) w_k

    def statistics(self) -> CaseStatistics:
        """Per case over the trials: summed uses and episodes, the return after use, and the
        credit and weight averaged over the trials that followed or tested the case."""
        used = (self.uses > 0) | (self.credit != 0.0)  # followed or tested
        count = used.sum(axis=0)
        with np.errstate(invalid="ignore", divide="ignore"):
            return CaseStatistics(
                self.uses.sum(axis=0),
                self.episodes_used.sum(axis=0),
                self.return_sum.sum(axis=0) / self.episodes_used.sum(axis=0),
                np.where(count > 0, (self.credit * used).sum(axis=0) / count, np.nan),
                np.where(count > 0, (self.weight * used).sum(axis=0) / count, np.nan),
            )

    @classmethod
    def stack(cls, parts: list[CaseTallies]) -> CaseTallies:
        """The rows of ``parts`` (runs of consecutive trials) in order, each widened to the
        most cases any part saw (a case a part never reached: no uses, no credit)."""
        if not parts:
            raise ValueError("no case tallies to stack")
        k = max(p.uses.shape[1] for p in parts)

        def rows(name: str) -> np.ndarray:
            return np.concatenate([np.pad(getattr(p, name), ((0, 0), (0, k - p.uses.shape[1]))) for p in parts])

        return cls(*(rows(f) for f in ("uses", "episodes_used", "return_sum", "credit", "weight")))


@dataclass(frozen=True)
class CaseStatistics:
    """Per case, summed (uses, episodes) or averaged (credit) over the trials."""

    uses: np.ndarray  # (K,) decisions that followed the case
    episodes_used: np.ndarray  # (K,)
    mean_return_after_use: np.ndarray  # (K,) NaN where never used
    credit: np.ndarray  # (K,) mean over the trials that followed or tested it; NaN where none did
    weight: np.ndarray  # (K,) mean w_k over those trials; NaN where none did

    def to_dict(self) -> dict:
        def plain(a):
            return [None if not np.isfinite(v) else float(v) for v in a]

        return {"uses": self.uses.tolist(), "episodes_used": self.episodes_used.tolist(),
                "mean_return_after_use": plain(self.mean_return_after_use), "credit": plain(self.credit),
                "weight": plain(self.weight)}  # fmt: skip

    @classmethod
    def from_dict(cls, data: dict) -> CaseStatistics:
        def arr(key, dtype=float):
            return np.array([np.nan if v is None else v for v in data[key]], dtype=dtype)

        return cls(np.asarray(data["uses"], dtype=np.int64), np.asarray(data["episodes_used"], dtype=np.int64),
                   arr("mean_return_after_use"), arr("credit"), arr("weight"))  # fmt: skip


class ScheduleState:
    """The schedule arrays of N trials; the per-case arrays grow with the largest case seen."""

    def __init__(self, schedule: HeuristicSchedule, num_trials: int, num_cases: int = 0, *,
                 seed: int | None = None, first_trial: int = 0):  # fmt: skip
        """``seed`` and ``first_trial``: the job's, for pi-reuse's per-trial streams."""
        self.schedule = schedule
        self.rule = schedule.rule()
        n = num_trials
        entropy = None if seed is None else [int(seed), REUSE_STREAM]
        self.arrays = ScheduleArrays(
            np.full(n, float(schedule.xi)),
            np.full(n, float(schedule.eta)),
            np.zeros(n, dtype=np.int64),
            np.zeros(n, dtype=np.int64),
            np.full(n, float(schedule.xi)),
            np.full(n, -1, dtype=np.int64),
            np.full(n, -1, dtype=np.int64),
            np.full(n, -1, dtype=np.int64),
            np.zeros(n),
            np.zeros(n),
            *self._case_arrays(n, num_cases),
            np.full(n, float(schedule.reuse)),
            seed_streams(entropy, first_trial + n)[first_trial:],
        )

    @staticmethod
    def _case_arrays(n: int, k: int) -> tuple:
        return (np.zeros((n, k)), np.zeros((n, k), dtype=np.int64), np.zeros((n, k), dtype=np.bool_),
                np.zeros((n, k), dtype=np.int64), np.zeros((n, k)))  # fmt: skip

    @property
    def num_cases(self) -> int:
        return self.arrays.credit.shape[1]

    def ensure_cases(self, num_cases: int) -> None:
        """Grow the per-case arrays to ``num_cases`` (a case base that grew, a remote one)."""
        k = self.num_cases
        if num_cases <= k:
            return
        fresh = self._case_arrays(len(self.arrays.xi), num_cases - k)
        old = self.arrays._asdict()
        names = ("credit", "uses", "used_now", "episodes_used", "return_sum")
        grown = {name: np.concatenate([old[name], add], axis=1) for name, add in zip(names, fresh, strict=True)}
        self.arrays = self.arrays._replace(**grown)

    @property
    def xi(self) -> np.ndarray:
        return self.arrays.xi

    @property
    def xi_now(self) -> np.ndarray:
        return self.arrays.xi_now

    @property
    def eta(self) -> np.ndarray:
        return self.arrays.eta

    @property
    def enabled(self) -> np.ndarray:
        out = np.empty(len(self.arrays.xi), dtype=np.bool_)
        _enabled_all(self.arrays, self.rule, out)
        return out

    def note_cases(self, which: np.ndarray, cases: np.ndarray) -> None:
        """``note_case`` for the trials ``which`` (cases: -1 where none)."""
        cases = np.asarray(cases, dtype=np.int64)
        if len(cases) and cases.max(initial=-1) >= self.num_cases:
            self.ensure_cases(int(cases.max()) + 1)
        _note_all(np.asarray(which, dtype=np.bool_), cases, self.arrays, self.rule)

    def credit(self, which, deltas, follows, deviated, q_favoured, q_taken) -> None:
        """``credit_step`` for the trials ``which`` (per-trial arrays)."""
        _credit_all(np.asarray(which, dtype=np.bool_), np.asarray(deltas, dtype=np.float64),
                    np.asarray(follows, dtype=np.bool_), np.asarray(deviated, dtype=np.bool_),
                    np.asarray(q_favoured, dtype=np.float64), np.asarray(q_taken, dtype=np.float64), self.arrays,
                    self.rule)  # fmt: skip

    def first_choices(self, which, follows, deviated, q_favoured, q_taken) -> None:
        _first_all(np.asarray(which, dtype=np.bool_), np.asarray(follows, dtype=np.bool_),
                   np.asarray(deviated, dtype=np.bool_), np.asarray(q_favoured, dtype=np.float64),
                   np.asarray(q_taken, dtype=np.float64), self.arrays)  # fmt: skip

    def end_episodes(self, ended: np.ndarray, returns: np.ndarray) -> None:
        _end_all(np.asarray(ended, dtype=np.bool_), np.asarray(returns, dtype=np.float64), self.arrays, self.rule)

    def tallies(self) -> CaseTallies:
        """The per-trial case rows (copies)."""
        st = self.arrays
        weight = np.empty_like(st.credit)
        _weights_all(st, self.rule, weight)
        return CaseTallies(st.uses.copy(), st.episodes_used.copy(), st.return_sum.copy(), st.credit.copy(), weight)

    def statistics(self) -> CaseStatistics:
        return self.tallies().statistics()
