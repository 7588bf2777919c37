"""Linear TD control with CMAC features and sparse replacing traces, over N trials at once.

One decision step of trial ``i`` (Sutton's MountainCar order; paper Eqs. 1-3):

1. traces decay ``e <- gamma lambda e``; traces below ``trace_floor`` are zeroed; with
   ``clear_other_traces`` the traces of the other actions' active tiles are cleared; the
   taken action's active tiles get ``e = 1`` (replacing traces). At most ``max_traces``
   traces are kept: when full, the floor is raised by 10 % until one is freed.
2. ``delta = r - Q(s, a)``; features and ``Q(s', .)`` are computed; the next action is chosen
   by the HARL rule (Eq. 3) ``a' = argmax_b [Q(s', b) + xi H(s', b)]`` (ties broken uniformly
   at random), or uniformly at random with probability ``epsilon`` (``epsilon`` is the
   probability of a *random* action, as in all code; the paper's Eq. 3 writes the complement).
3. unless ``s'`` is terminal, ``delta += gamma Q(s', a')`` (SARSA(lambda), SARSA; Eq. 2) or
   ``delta += gamma max_b Q(s', b)`` (Q-learning, Watkins Q(lambda); Eq. 1). The heuristic
   only steers the choice, never the target.
4. ``theta += (alpha / num_tilings) delta e``; Watkins Q(lambda) then cuts all traces if
   ``a'`` was not greedy in ``Q``. Truncated episodes (step cap) bootstrap like any other step.

``observe_trial`` runs steps 1-3, ``update_trial`` step 4. a' depends
only on the weights before step 4, so the lockstep runner sends a' to a remote simulator
first and updates while the simulator computes (``TDAgent.step(..., defer_update=True)``).

With a value prior (``ValuePrior``; ``l3_agent.core.value_transfer``) every Q above is
``theta . phi(s, a) + P(s, a)``: the source values read through mappings are added at every
step, and the weights learn what the prior misses. A *given* prior (``given_prior``: the
case-seeded values of ``l3_agent.core.heuristics.case_value_row``) is the same sum with
``P(s, .)`` written by the caller into the trial's prior row before the kernel reads ``s``
(``TDAgent.start``/``step``'s ``prior``; the batch engine writes it after its retrieval).

The heuristic ``H`` arrives as a boolean mask of favoured actions per trial and a kind:
``advantage`` (Eq. 4 / 12 / 15: ``H = max_b Q - Q(a) + eta`` on favoured actions) or
``constant`` (Eq. 13: ``H = eta``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit

from l3_agent.core.rng import next_uniform, seed_streams
from l3_agent.core.tile_coding import Coder, TileCoderSpec, active_tiles, make_coder

ALGORITHMS = ("sarsa_lambda", "sarsa", "q_learning", "q_lambda")
HEURISTIC_KINDS = ("advantage", "constant")
_BOOTSTRAP_SARSA, _BOOTSTRAP_MAX = 0, 1


@dataclass(frozen=True)
class TDSettings:
    algorithm: str = "sarsa_lambda"
    alpha: float = 0.2  # applied as alpha / num_tilings (Sutton's convention)
    lam: float = 0.95
    gamma: float = 1.0
    epsilon: float = 0.0  # probability of a random action
    trace_floor: float = 0.01
    max_traces: int = 1000
    clear_other_traces: bool = True
    initial_weight_noise: float = 0.0  # paper: "randomly initiated"; authors' code: theta = 0
    weight_dtype: str = "float64"  # authors' C code keeps theta and Q in float32

    def __post_init__(self) -> None:
        if self.algorithm not in ALGORITHMS:
            raise ValueError(f"unknown algorithm {self.algorithm!r}; expected one of {ALGORITHMS}")
        if not 0.0 <= self.epsilon <= 1.0:
            raise ValueError("epsilon must lie in [0, 1]")
        if not 0.0 <= self.gamma <= 1.0 or not 0.0 <= self.lam <= 1.0:
            raise ValueError("gamma and lambda must lie in [0, 1]")
        if self.weight_dtype not in ("float64", "float32"):
            raise ValueError("weight_dtype must be 'float64' or 'float32'")
        if self.alpha <= 0 or self.max_traces < 1 or self.trace_floor <= 0:
            raise ValueError("alpha, max_traces and trace_floor must be positive")

    @property
    def effective_lambda(self) -> float:
        return 0.0 if self.algorithm in ("sarsa", "q_learning") else self.lam

    @property
    def bootstrap(self) -> int:
        return _BOOTSTRAP_SARSA if self.algorithm in ("sarsa_lambda", "sarsa") else _BOOTSTRAP_MAX


# The trace helpers work on one trial's rows (1-D views) and keep the trace count in a local
# that they return, so numba can hold it in a register.


@njit(cache=True, inline="always")
def _drop(loc, count, nz, val, inv):
    """Remove the trace at list position ``loc`` (the last one moves into the hole)."""
    inv[nz[loc]] = -1
    count -= 1
    if loc != count:
        moved = nz[count]
        nz[loc] = moved
        val[loc] = val[count]
        inv[moved] = loc
    return count


@njit(cache=True, inline="always")
def _clear(count, nz, inv):
    for loc in range(count):
        inv[nz[loc]] = -1
    return 0


@njit(cache=True)
def _cull(count, floor, max_traces, nz, val, inv):
    """The list is full: raise the floor by 10 % and drop the traces below it, until one is
    free (Sutton). Rare, so not inlined into the step."""
    while count >= max_traces:
        floor *= 1.1
        k = count - 1
        while k >= 0:
            if val[k] < floor:
                count = _drop(k, count, nz, val, inv)
            k -= 1
    return count, floor


@njit(cache=True)
def _update_and_decay(step, rate, floor, count, theta, nz, val, inv):
    """theta += step e over the nonzero traces, then e <- rate e (dropping those < floor).

    Fusing the decay of the next step into this pass is exact: nothing reads the traces
    between this update and the next step's decay, and a new episode clears them anyway.
    The list is walked from its end so that a dropped trace's hole is filled by one already
    done (O(1) per drop; compacting instead would rewrite the index of every survivor).
    The list's order never changes a result: each tile appears once, culls remove by value.
    Returns the new count. (Not marked inline: inlined it measured no faster.)
    """
    loc = count - 1
    while loc >= 0:
        f = nz[loc]
        e = val[loc]
        theta[f] += step * e
        e *= rate
        if e < floor:
            count = _drop(loc, count, nz, val, inv)
        else:
            val[loc] = e
        loc -= 1
    return count


@njit(cache=True, inline="always")
def _q_action(theta, feats, a):
    """Q(s, a) = sum of action a's active tiles' weights (one trial's rows)."""
    total = 0.0
    for j in range(feats.shape[1]):
        total += theta[feats[a, j]]
    return total


@njit(cache=True, inline="always")
def _q_of(theta, feats, q):
    """Q(s, .) for every action."""
    for a in range(feats.shape[0]):
        q[a] = _q_action(theta, feats, a)


class ValuePrior(NamedTuple):
    """``P(s, a) = sum_m weights[m, a] Q_src(s[projections[m]], action_maps[m, a])`` with the
    source learner's ``theta`` and ``coder`` (``l3_agent.core.value_transfer``); M = 0: none,
    unless ``given``: then P(s, .) is the trial's prior row as the caller wrote it."""

    projections: np.ndarray  # (M, d_source) int64
    action_maps: np.ndarray  # (M, A) int64
    weights: np.ndarray  # (M, A)
    theta: np.ndarray  # (source memory,)
    coder: Coder
    given: bool = False


@njit(cache=True, inline="always")
def _prior_row(state, vp, point, src_feats, out):
    """P(state, .) into ``out`` (``point``, ``src_feats``: scratch rows)."""
    for a in range(out.shape[0]):
        out[a] = 0.0
    for m in range(vp.projections.shape[0]):
        for k in range(vp.projections.shape[1]):
            point[k] = state[vp.projections[m, k]]
        active_tiles(point, vp.coder, src_feats)
        for a in range(out.shape[0]):
            out[a] += vp.weights[m, a] * _q_action(vp.theta, src_feats, vp.action_maps[m, a])


@njit(cache=True, inline="always")
def _q_state(state, coder, vp, rows):
    """Features of ``state`` and Q(state, .) (the prior added, if any) into the trial's rows."""
    active_tiles(state, coder, rows.feats)
    _q_of(rows.theta, rows.feats, rows.q)
    if vp.projections.shape[0] > 0:
        _prior_row(state, vp, rows.point, rows.src_feats, rows.prior)
    if vp.projections.shape[0] > 0 or vp.given:
        for a in range(rows.q.shape[0]):
            rows.q[a] += rows.prior[a]


@njit(cache=True, inline="always")
def _qmax(i, q):
    best = q[i, 0]
    for a in range(1, q.shape[1]):
        if q[i, a] > best:
            best = q[i, a]
    return best


@njit(cache=True, inline="always")
def _deviate(i, q, mask):
    """The best action by Q alone among those the heuristic does not favour (-1: none)."""
    best = -1
    for a in range(q.shape[1]):
        if not mask[i, a] and (best < 0 or q[i, a] > q[i, best]):
            best = a
    return best


@njit(cache=True, inline="always")
def _choose(i, q, mask, kind, eta, xi, deviation, epsilon, rng, lr):
    """HARL action choice (Eq. 3) for trial i; counts decisions the heuristic overrode.

    With ``deviation`` > 0, where the heuristic favours an action it is passed over with that
    probability for the best unfavoured action by Q (``lr.deviated[i]`` says so): the schedule's
    credit rule compares what such a step gave with the favoured action's estimate."""
    num_actions = q.shape[1]
    qmax = _qmax(i, q)
    lr.deviated[i] = False
    if epsilon > 0.0 and next_uniform(rng, i) < epsilon:
        return int(next_uniform(rng, i) * num_actions)
    if deviation > 0.0:
        favoured = False
        for a in range(num_actions):
            favoured = favoured or mask[i, a]
        if favoured and next_uniform(rng, i) < deviation:
            other = _deviate(i, q, mask)
            if other >= 0:
                lr.deviated[i] = True
                return other
    best = -1
    best_score = 0.0
    ties = 0
    for a in range(num_actions):
        score = q[i, a]
        if mask[i, a]:
            h = eta[i] if kind == 1 else qmax - q[i, a] + eta[i]
            score += xi[i] * h
        if best < 0 or score > best_score:
            best, best_score, ties = a, score, 1
        elif score == best_score:
            ties += 1
            if next_uniform(rng, i) * ties < 1.0:
                best = a
    if mask[i, best] and q[i, best] < qmax:
        lr.overrides[i] += 1
    return best


class Rule(NamedTuple):
    """The update rule's constants (``TDSettings`` resolved for the kernels)."""

    epsilon: float
    alpha_per_tile: float
    gamma: float
    lam: float
    bootstrap: int
    watkins: bool
    clear_others: bool
    max_traces: int


class Learners(NamedTuple):
    """Per-trial learner state, row i for trial i: weights, features, Q, sparse traces, RNG."""

    theta: np.ndarray  # (N, memory) weights
    feats: np.ndarray  # (N, A, tilings) active tiles of the current state
    q: np.ndarray  # (N, A) Q of the current state (after a step, only the chosen action's is current)
    actions: np.ndarray  # (N,) action chosen for the current state
    nz: np.ndarray  # (N, max_traces) traced tiles
    val: np.ndarray  # (N, max_traces) their trace values
    inv: np.ndarray  # (N, memory) tile -> position in nz, or -1 (int16 while max_traces fits: half the memory)
    nnz: np.ndarray  # (N,) number of traces
    floor: np.ndarray  # (N,) trace floor (raised when the list is full)
    rng: np.ndarray  # (N,) xorshift streams
    overrides: np.ndarray  # (N,) decisions the heuristic overrode this episode
    deviated: np.ndarray  # (N,) bool: the current action passed over the favoured one (``_choose``)
    prior: np.ndarray  # (N, A) P(s, .) of the current state (0 without a value prior)
    point: np.ndarray  # (N, d_source) scratch: a projected state
    src_feats: np.ndarray  # (N, A_source, source tilings) scratch: its source tiles


class TrialRows(NamedTuple):
    """Trial i's rows of the ``Learners`` arrays. Callers stepping one trial many times take
    them once (``trial_rows``) before their loop: a row view taken inside a loop with branches
    costs two atomic reference-count updates per step, which numba does not prune there."""

    theta: np.ndarray
    feats: np.ndarray
    q: np.ndarray
    nz: np.ndarray
    val: np.ndarray
    inv: np.ndarray
    prior: np.ndarray
    point: np.ndarray
    src_feats: np.ndarray


@njit(cache=True, inline="always")
def trial_rows(lr, i):
    return TrialRows(lr.theta[i], lr.feats[i], lr.q[i], lr.nz[i], lr.val[i], lr.inv[i], lr.prior[i], lr.point[i],
                     lr.src_feats[i])  # fmt: skip


@njit(cache=True, inline="always")
def start_trial(i, state, mask, kind, eta, xi, deviation, epsilon, coder, vp, lr, rows):
    """Begin an episode of trial i (``rows = trial_rows(lr, i)``) at ``state``: clear traces,
    choose the first action (``vp``: the ``ValuePrior``)."""
    lr.nnz[i] = _clear(lr.nnz[i], rows.nz, rows.inv)
    _q_state(state, coder, vp, rows)
    lr.actions[i] = _choose(i, lr.q, mask, kind, eta, xi, deviation, epsilon, lr.rng, lr)


@njit(cache=True, inline="always")
def observe_trial(i, reward, terminated, next_state, mask, kind, eta, xi, deviation, rule, coder, vp, lr, rows):
    """Steps 1-3 of one transition of trial i (``rows = trial_rows(lr, i)``): traces, delta,
    Q(s', .) and the next action (set in ``lr.actions``). Returns ``(delta, cut)`` for
    ``update_trial``; the weights are not touched, so a' is known before the update runs."""
    fe, q, nz, val, inv = rows.feats, rows.q, rows.nz, rows.val, rows.inv
    count, floor = lr.nnz[i], lr.floor[i]
    num_actions, n_til = fe.shape[0], coder.num_tilings
    a = lr.actions[i]
    # (the decay by gamma*lambda of this step was applied by the previous update)
    if rule.clear_others:
        for b in range(num_actions):
            if b != a:
                for j in range(n_til):
                    loc = inv[fe[b, j]]
                    if loc >= 0:
                        count = _drop(loc, count, nz, val, inv)
    for j in range(n_til):  # replacing traces: e = 1 on the taken action's tiles
        f = fe[a, j]
        loc = inv[f]
        if loc >= 0:
            val[loc] = 1.0
            continue
        if count >= rule.max_traces:
            count, floor = _cull(count, floor, rule.max_traces, nz, val, inv)
        nz[count] = f
        val[count] = 1.0
        inv[f] = count
        count += 1
    delta = reward - q[a]
    _q_state(next_state, coder, vp, rows)
    greedy = True
    nxt = a
    if not terminated:
        nxt = _choose(i, lr.q, mask, kind, eta, xi, deviation, rule.epsilon, lr.rng, lr)
        qmax = _qmax(i, lr.q)
        greedy = q[nxt] == qmax
        delta += rule.gamma * (q[nxt] if rule.bootstrap == 0 else qmax)
    lr.nnz[i], lr.floor[i], lr.actions[i] = count, floor, nxt
    return delta, rule.watkins and not greedy


@njit(cache=True, inline="always")
def update_trial(i, delta, cut, rule, lr, rows):
    """Step 4 of trial i's transition (``observe_trial`` gave ``delta`` and ``cut``): the weight
    update with the next step's trace decay, the Watkins cut, and Q(s', a') re-read."""
    theta, fe, q = rows.theta, rows.feats, rows.q
    count = _update_and_decay(rule.alpha_per_tile * delta, rule.gamma * rule.lam, lr.floor[i], lr.nnz[i], theta,
                              rows.nz, rows.val, rows.inv)  # fmt: skip
    if cut:
        count = _clear(count, rows.nz, rows.inv)
    # the next step reads Q(s', a') alone (its delta); the other actions' values are recomputed
    # at s'' before anything reads them
    nxt = lr.actions[i]
    q[nxt] = _q_action(theta, fe, nxt) + rows.prior[nxt]
    lr.nnz[i] = count


class Deferred(NamedTuple):
    """Per trial: a transition observed whose update (step 4) has not run yet."""

    pending: np.ndarray  # (N,) bool
    delta: np.ndarray  # (N,) TD error of the trial's last transition (kept after the update)
    cut: np.ndarray  # (N,) bool: Watkins cut due


@njit(cache=True, inline="always")
def _settle(i, rule, lr, rows, later):
    """Run trial i's deferred update, if any (before anything reads its weights or traces)."""
    if later.pending[i]:
        update_trial(i, later.delta[i], later.cut[i], rule, lr, rows)
        later.pending[i] = False


# The lockstep kernels run without reference counting like the engine's trial loop
# (l3_bringup.experiments.engine._run_trial explains why); they allocate nothing.


@njit(cache=True, _nrt=False)
def _start_kernel(which, states, mask, kind, eta, xi, deviation, rule, coder, vp, lr, later):
    for i in range(which.shape[0]):
        if which[i]:
            rows = trial_rows(lr, i)
            _settle(i, rule, lr, rows, later)
            start_trial(i, states[i], mask, kind, eta, xi, deviation, rule.epsilon, coder, vp, lr, rows)


@njit(cache=True, _nrt=False)
def _step_kernel(active, rewards, terminated, next_states, mask, kind, eta, xi, deviation, rule, coder, vp, lr,
                 later, defer):  # fmt: skip
    for i in range(active.shape[0]):
        if active[i]:
            rows = trial_rows(lr, i)
            _settle(i, rule, lr, rows, later)
            delta, cut = observe_trial(i, rewards[i], terminated[i], next_states[i], mask, kind, eta, xi, deviation,
                                       rule, coder, vp, lr, rows)  # fmt: skip
            later.delta[i] = delta
            if defer:
                later.pending[i], later.cut[i] = True, cut
            else:
                update_trial(i, delta, cut, rule, lr, rows)


@njit(cache=True, _nrt=False)
def _settle_kernel(rule, lr, later):
    for i in range(later.pending.shape[0]):
        _settle(i, rule, lr, trial_rows(lr, i), later)


@njit(cache=True)
def _q_many(states, coder, num_actions, weights, out):
    feats = np.empty((num_actions, coder.num_tilings), dtype=np.int64)
    for k in range(states.shape[0]):
        active_tiles(states[k], coder, feats)
        _q_of(weights, feats, out[k])


@njit(cache=True)
def _prior_many(states, vp, out):
    point = np.empty(vp.projections.shape[1])
    src_feats = np.empty((vp.coder.action_terms.shape[0], vp.coder.num_tilings), dtype=np.int64)
    for k in range(states.shape[0]):
        _prior_row(states[k], vp, point, src_feats, out[k])


def no_prior(coder: Coder, given: bool = False) -> ValuePrior:
    """The ``ValuePrior`` of a learner without value transfer (M = 0; ``coder`` fixes the type);
    ``given``: P(s, .) is written by the caller (``given_prior``)."""
    return ValuePrior(np.zeros((0, 1), dtype=np.int64), np.zeros((0, 1), dtype=np.int64), np.zeros((0, 1)),
                      np.zeros(1), coder, given)  # fmt: skip


def given_prior(spec: TileCoderSpec) -> ValuePrior:
    """The prior of a learner whose P(s, .) its caller computes (the case-seeded values)."""
    return no_prior(make_coder(spec), given=True)


class TDAgent:
    """N independent linear TD learners sharing one tile coder, stepped in lockstep.

    ``value_prior``: the source values every Q adds (value transfer, ``l3_agent.core.
    value_transfer``); None: Q is the weights' alone. ``first_trial``: the experiment's index
    of learner 0: learners k..k+N-1 of an experiment (a shard) start with the random streams
    and initial weights those learners have in the whole experiment's agent."""

    def __init__(
        self,
        spec: TileCoderSpec,
        settings: TDSettings,
        num_trials: int,
        seed: int | None,
        value_prior: ValuePrior | None = None,
        first_trial: int = 0,
    ):
        if num_trials < 1:
            raise ValueError("num_trials must be >= 1")
        if isinstance(first_trial, bool) or int(first_trial) != first_trial or first_trial < 0:
            raise ValueError(f"first_trial must be a whole number >= 0, got {first_trial!r}")
        self.spec, self.settings, self.num_trials = spec, settings, num_trials
        self.seed, self.first_trial = seed, int(first_trial)
        n, m, a, t = num_trials, spec.memory_size, spec.num_actions, spec.num_tilings
        self.coder = make_coder(spec)
        self.rule = Rule(
            float(settings.epsilon),
            settings.alpha / t,
            float(settings.gamma),
            float(settings.effective_lambda),
            settings.bootstrap,
            settings.algorithm == "q_lambda",
            bool(settings.clear_other_traces),
            int(settings.max_traces),
        )
        noise = settings.initial_weight_noise
        # zeros in the weights' own type: the pages no tile ever touches are never allocated
        theta = np.zeros((n, m), dtype=settings.weight_dtype)
        if noise > 0:  # the rows first_trial.. of one (first_trial + n, m) uniform draw
            rng = np.random.default_rng(seed)
            rng.bit_generator.advance(first_trial * m)  # one 64-bit draw per double
            theta = rng.uniform(-noise, noise, (n, m)).astype(settings.weight_dtype)
        self.value_prior = no_prior(self.coder) if value_prior is None else value_prior
        vp = self.value_prior
        if vp.action_maps.shape[0] and vp.action_maps.shape[1] != a:
            raise ValueError(f"the value prior maps {vp.action_maps.shape[1]} actions, the learner has {a}")
        self._learners = Learners(
            theta=theta,
            feats=np.zeros((n, a, t), dtype=np.uint32),  # unsigned: no negative-index wraparound
            q=np.zeros((n, a), dtype=settings.weight_dtype),
            actions=np.zeros(n, dtype=np.int64),
            nz=np.zeros((n, settings.max_traces), dtype=np.uint32),
            val=np.zeros((n, settings.max_traces)),
            inv=np.full((n, m), -1, dtype=np.int16 if settings.max_traces <= np.iinfo(np.int16).max else np.int32),
            nnz=np.zeros(n, dtype=np.int64),
            floor=np.full(n, settings.trace_floor),
            rng=seed_streams(seed, first_trial + n)[first_trial:],
            overrides=np.zeros(n, dtype=np.int64),
            deviated=np.zeros(n, dtype=np.bool_),
            prior=np.zeros((n, a), dtype=settings.weight_dtype),
            point=np.zeros((n, vp.projections.shape[1])),
            src_feats=np.zeros((n, vp.coder.action_terms.shape[0], vp.coder.num_tilings), dtype=np.uint32),
        )
        self._no_mask = np.zeros((n, a), dtype=np.bool_)  # (the kernels only read masks)
        self._later = Deferred(np.zeros(n, dtype=np.bool_), np.zeros(n), np.zeros(n, dtype=np.bool_))

    @property
    def learners(self) -> Learners:
        """The learner arrays, every deferred update applied."""
        self.apply_updates()
        return self._learners

    @property
    def theta(self) -> np.ndarray:
        return self.learners.theta

    @property
    def actions(self) -> np.ndarray:
        """The action each trial takes next (known before a deferred update runs)."""
        return self._learners.actions

    @property
    def current_q(self) -> np.ndarray:
        """Q(s, .) each trial's current action was chosen on (before that transition's update)."""
        return self._learners.q

    @property
    def deviated(self) -> np.ndarray:
        """Per trial: its current action passed over the heuristic's favoured one."""
        return self._learners.deviated

    @property
    def deltas(self) -> np.ndarray:
        """Per trial, the TD error (Eq. 2's delta) of its last ``step`` transition."""
        return self._later.delta

    @property
    def overrides(self) -> np.ndarray:
        return self._learners.overrides

    def apply_updates(self) -> None:
        """Run the weight updates that ``step(..., defer_update=True)`` left pending."""
        if self._later.pending.any():
            _settle_kernel(self.rule, self._learners, self._later)

    def check_states(self, states: np.ndarray) -> np.ndarray:
        states = np.ascontiguousarray(states, dtype=np.float64)
        if states.shape != (self.num_trials, len(self.spec.tile_widths)):
            raise ValueError(
                f"expected states of shape {(self.num_trials, len(self.spec.tile_widths))}, got {states.shape}"
            )
        if not np.isfinite(states).all():
            raise ValueError("states contain NaN or infinity")
        return states

    def _mask(self, mask: np.ndarray | None) -> np.ndarray:
        if mask is None:
            return self._no_mask
        return np.ascontiguousarray(mask, dtype=np.bool_)

    def _give_prior(self, rows: np.ndarray, prior: np.ndarray | None) -> None:
        """Write a given prior P(s, .) of the states about to be read into the trials ``rows``
        (after the pending updates, which still read the previous state's)."""
        given = self.value_prior.given
        if prior is None:
            if given:
                raise ValueError("this learner's value prior is given: start and step need prior=")
            return
        if not given:
            raise ValueError("prior= is for a learner built with a given prior (td.given_prior)")
        prior = np.asarray(prior, dtype=np.float64)
        if prior.shape != (self.num_trials, self.spec.num_actions):
            raise ValueError(f"expected a prior of shape {(self.num_trials, self.spec.num_actions)}, got {prior.shape}")
        if not np.isfinite(prior[rows]).all():
            raise ValueError("the prior contains NaN or infinity")
        self.apply_updates()
        self._learners.prior[rows] = prior[rows]

    def start(
        self,
        which: np.ndarray,
        states: np.ndarray,
        mask: np.ndarray | None,
        kind: str,
        xi: np.ndarray,
        eta: np.ndarray,
        *,
        deviation: float = 0.0,
        prior: np.ndarray | None = None,
    ) -> np.ndarray:
        """Begin an episode in the trials ``which``: clear traces, pick the first action
        (``deviation``: ``_choose``'s probability of passing over a favoured action; ``prior``:
        a given prior's P(state, .), (N, A), read in the trials ``which``)."""
        which = np.asarray(which, dtype=np.bool_)
        self._give_prior(which, prior)
        _start_kernel(
            which,
            self.check_states(states),
            self._mask(mask),
            HEURISTIC_KINDS.index(kind),
            eta,
            xi,
            float(deviation),
            self.rule,
            self.coder,
            self.value_prior,
            self._learners,
            self._later,
        )
        return self.actions.copy()

    def step(
        self,
        active: np.ndarray,
        rewards: np.ndarray,
        terminated: np.ndarray,
        next_states: np.ndarray,
        mask: np.ndarray | None,
        kind: str,
        xi: np.ndarray,
        eta: np.ndarray,
        *,
        deviation: float = 0.0,
        defer_update: bool = False,
        prior: np.ndarray | None = None,
    ) -> np.ndarray:
        """Learn from one transition per active trial and return the next actions.

        The next actions depend on the weights before this transition's update (step 4), so
        with ``defer_update`` that update waits: for ``apply_updates()``, or the trial's next
        ``step``/``start``, or any read of the weights. A caller runs it while the environment
        computes the step it just asked for; every result is the same as without. ``prior``: a
        given prior's P(next_state, .), (N, A), read in the active trials.
        """
        active = np.asarray(active, dtype=np.bool_)
        self._give_prior(active, prior)
        _step_kernel(
            active,
            np.asarray(rewards, dtype=np.float64),
            np.asarray(terminated, dtype=np.bool_),
            self.check_states(next_states),
            self._mask(mask),
            HEURISTIC_KINDS.index(kind),
            eta,
            xi,
            float(deviation),
            self.rule,
            self.coder,
            self.value_prior,
            self._learners,
            self._later,
            defer_update,
        )
        return self.actions.copy()

    def q_values(self, states: np.ndarray, trial: int) -> np.ndarray:
        """Q(s, .) of one trial's learned weights (the value prior added, if any; a given prior is
        its caller's, so not) at many states: shape (len(states), A)."""
        if not 0 <= trial < self.num_trials:
            raise ValueError(f"trial {trial} out of range 0..{self.num_trials - 1}")
        states = np.ascontiguousarray(np.atleast_2d(np.asarray(states, dtype=np.float64)))
        out = np.empty((len(states), self.spec.num_actions))
        _q_many(states, self.coder, self.spec.num_actions, self.theta[trial], out)
        if len(self.value_prior.projections):
            prior = np.empty_like(out)
            _prior_many(states, self.value_prior, prior)
            out += prior
        return out
