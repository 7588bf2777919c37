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

The heuristic ``H`` arrives as a boolean mask of favoured actions per trial and a kind:
``advantage`` (Eq. 4 / 12 / 15: ``H = max_b Q - Q(a) + eta`` on favoured actions) or
``constant`` (Eq. 13: ``H = eta``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from l3_agent.core.rng import next_uniform, seed_streams
from l3_agent.core.tile_coding import TileCoderSpec, active_tiles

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


@njit(cache=True)
def _remove(i, loc, nz, val, inv, nnz):
    """Drop the trace at list position ``loc`` (the last one moves into the hole)."""
    inv[i, nz[i, loc]] = -1
    nnz[i] -= 1
    last = nnz[i]
    if loc != last:
        nz[i, loc] = nz[i, last]
        val[i, loc] = val[i, last]
        inv[i, nz[i, loc]] = loc


@njit(cache=True)
def _clear_all(i, nz, inv, nnz):
    for loc in range(nnz[i]):
        inv[i, nz[i, loc]] = -1
    nnz[i] = 0


@njit(cache=True)
def _set_trace(i, f, value, nz, val, inv, nnz, floor, max_traces):
    loc = inv[i, f]
    if loc >= 0:
        val[i, loc] = value
        return
    while nnz[i] >= max_traces:  # full: raise the floor by 10 % and cull (Sutton)
        floor[i] *= 1.1
        k = nnz[i] - 1
        while k >= 0:
            if val[i, k] < floor[i]:
                _remove(i, k, nz, val, inv, nnz)
            k -= 1
    loc = nnz[i]
    nz[i, loc] = f
    val[i, loc] = value
    inv[i, f] = loc
    nnz[i] += 1


@njit(cache=True)
def _update_and_decay(i, step, rate, theta, nz, val, inv, nnz, floor):
    """theta += step e over the nonzero traces, then e <- rate e (dropping those < floor).

    Fusing the decay of the next step into this pass is exact: nothing reads the traces
    between this update and the next step's decay, and a new episode clears them anyway.
    """
    loc = nnz[i] - 1
    while loc >= 0:
        theta[i, nz[i, loc]] += step * val[i, loc]
        val[i, loc] *= rate
        if val[i, loc] < floor[i]:
            _remove(i, loc, nz, val, inv, nnz)
        loc -= 1


@njit(cache=True)
def _q_row(i, theta, feats, q):
    for a in range(feats.shape[1]):
        total = 0.0
        for j in range(feats.shape[2]):
            total += theta[i, feats[i, a, j]]
        q[i, a] = total


@njit(cache=True)
def _qmax(i, q):
    best = q[i, 0]
    for a in range(1, q.shape[1]):
        if q[i, a] > best:
            best = q[i, a]
    return best


@njit(cache=True)
def _choose(i, q, mask, kind, eta, xi, epsilon, rng, overrides):
    """HARL action choice (Eq. 3) for trial i; counts decisions the heuristic overrode."""
    num_actions = q.shape[1]
    qmax = _qmax(i, q)
    if epsilon > 0.0 and next_uniform(rng, i) < epsilon:
        return int(next_uniform(rng, i) * num_actions)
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
        overrides[i] += 1
    return best


@njit(cache=True)
def _start_kernel(
    which,
    states,
    mask,
    kind,
    eta,
    xi,
    epsilon,
    order,
    inv_w,
    n_til,
    mem,
    table,
    theta,
    feats,
    q,
    actions,
    nz,
    inv,
    nnz,
    rng,
    overrides,
):
    for i in range(which.shape[0]):
        if not which[i]:
            continue
        _clear_all(i, nz, inv, nnz)
        active_tiles(states[i], order, inv_w, n_til, mem, feats.shape[1], table, feats[i])
        _q_row(i, theta, feats, q)
        actions[i] = _choose(i, q, mask, kind, eta, xi, epsilon, rng, overrides)


@njit(cache=True)
def _step_kernel(
    active,
    rewards,
    terminated,
    next_states,
    mask,
    kind,
    eta,
    xi,
    epsilon,
    alpha_per_tile,
    gamma,
    lam,
    bootstrap,
    watkins,
    clear_others,
    max_traces,
    order,
    inv_w,
    n_til,
    mem,
    table,
    theta,
    feats,
    q,
    actions,
    nz,
    val,
    inv,
    nnz,
    floor,
    rng,
    overrides,
):
    num_actions = feats.shape[1]
    for i in range(active.shape[0]):
        if not active[i]:
            continue
        a = actions[i]
        # (the decay by gamma*lambda of this step was applied by the previous update)
        if clear_others:
            for b in range(num_actions):
                if b != a:
                    for j in range(n_til):
                        loc = inv[i, feats[i, b, j]]
                        if loc >= 0:
                            _remove(i, loc, nz, val, inv, nnz)
        for j in range(n_til):
            _set_trace(i, feats[i, a, j], 1.0, nz, val, inv, nnz, floor, max_traces)
        delta = rewards[i] - q[i, a]
        active_tiles(next_states[i], order, inv_w, n_til, mem, num_actions, table, feats[i])
        _q_row(i, theta, feats, q)
        greedy = True
        nxt = a
        if not terminated[i]:
            nxt = _choose(i, q, mask, kind, eta, xi, epsilon, rng, overrides)
            qmax = _qmax(i, q)
            greedy = q[i, nxt] == qmax
            delta += gamma * (q[i, nxt] if bootstrap == 0 else qmax)
        _update_and_decay(i, alpha_per_tile * delta, gamma * lam, theta, nz, val, inv, nnz, floor)
        if watkins and not greedy:
            _clear_all(i, nz, inv, nnz)
        _q_row(i, theta, feats, q)
        actions[i] = nxt


@njit(cache=True)
def _q_many(states, order, inv_w, n_til, mem, num_actions, table, weights, out):
    feats = np.empty((num_actions, n_til), dtype=np.int64)
    for k in range(states.shape[0]):
        active_tiles(states[k], order, inv_w, n_til, mem, num_actions, table, feats)
        for a in range(num_actions):
            total = 0.0
            for j in range(n_til):
                total += weights[feats[a, j]]
            out[k, a] = total


class TDAgent:
    """N independent linear TD learners sharing one tile coder, stepped in lockstep."""

    def __init__(self, spec: TileCoderSpec, settings: TDSettings, num_trials: int, seed: int | None):
        if num_trials < 1:
            raise ValueError("num_trials must be >= 1")
        self.spec, self.settings, self.num_trials = spec, settings, num_trials
        self._table = spec.hash_table()
        self._inv_w = spec.inverse_widths()
        self._order = spec.order
        n, m, a, t = num_trials, spec.memory_size, spec.num_actions, spec.num_tilings
        noise = settings.initial_weight_noise
        rng = np.random.default_rng(seed)
        theta = rng.uniform(-noise, noise, (n, m)) if noise > 0 else np.zeros((n, m))
        self.theta = theta.astype(settings.weight_dtype)
        self.feats = np.zeros((n, a, t), dtype=np.int64)
        self.q = np.zeros((n, a), dtype=settings.weight_dtype)
        self.actions = np.zeros(n, dtype=np.int64)
        self._nz = np.zeros((n, settings.max_traces), dtype=np.int64)  # traced tiles
        self._val = np.zeros((n, settings.max_traces))  # their trace values
        self._inv = np.full((n, m), -1, dtype=np.int64)  # tile -> position in _nz, or -1
        self._nnz = np.zeros(n, dtype=np.int64)
        self._floor = np.full(n, settings.trace_floor)
        self._rng = seed_streams(seed, n)
        self.overrides = np.zeros(n, dtype=np.int64)

    def _check(self, states: np.ndarray, mask: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        states = np.ascontiguousarray(states, dtype=np.float64)
        if states.shape != (self.num_trials, len(self.spec.tile_widths)):
            raise ValueError(
                f"expected states of shape {(self.num_trials, len(self.spec.tile_widths))}, got {states.shape}"
            )
        if not np.isfinite(states).all():
            raise ValueError("states contain NaN or infinity")
        if mask is None:
            mask = np.zeros((self.num_trials, self.spec.num_actions), dtype=np.bool_)
        return states, np.ascontiguousarray(mask, dtype=np.bool_)

    def start(
        self, which: np.ndarray, states: np.ndarray, mask: np.ndarray | None, kind: str, xi: np.ndarray, eta: np.ndarray
    ) -> np.ndarray:
        """Begin an episode in the trials ``which``: clear traces, pick the first action."""
        states, mask = self._check(states, mask)
        _start_kernel(
            np.asarray(which, dtype=np.bool_),
            states,
            mask,
            HEURISTIC_KINDS.index(kind),
            eta,
            xi,
            self.settings.epsilon,
            self._order,
            self._inv_w,
            self.spec.num_tilings,
            self.spec.memory_size,
            self._table,
            self.theta,
            self.feats,
            self.q,
            self.actions,
            self._nz,
            self._inv,
            self._nnz,
            self._rng,
            self.overrides,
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
    ) -> np.ndarray:
        """Learn from one transition per active trial and return the next actions."""
        s = self.settings
        next_states, mask = self._check(next_states, mask)
        _step_kernel(
            np.asarray(active, dtype=np.bool_),
            np.asarray(rewards, dtype=np.float64),
            np.asarray(terminated, dtype=np.bool_),
            next_states,
            mask,
            HEURISTIC_KINDS.index(kind),
            eta,
            xi,
            s.epsilon,
            s.alpha / self.spec.num_tilings,
            s.gamma,
            s.effective_lambda,
            s.bootstrap,
            s.algorithm == "q_lambda",
            s.clear_other_traces,
            s.max_traces,
            self._order,
            self._inv_w,
            self.spec.num_tilings,
            self.spec.memory_size,
            self._table,
            self.theta,
            self.feats,
            self.q,
            self.actions,
            self._nz,
            self._val,
            self._inv,
            self._nnz,
            self._floor,
            self._rng,
            self.overrides,
        )
        return self.actions.copy()

    def q_values(self, states: np.ndarray, trial: int) -> np.ndarray:
        """Q(s, .) of one trial's learned weights at many states: shape (len(states), A)."""
        states = np.atleast_2d(np.asarray(states, dtype=np.float64))
        if not 0 <= trial < self.num_trials:
            raise ValueError(f"trial {trial} out of range 0..{self.num_trials - 1}")
        out = np.empty((len(states), self.spec.num_actions))
        _q_many(
            np.ascontiguousarray(states),
            self._order,
            self._inv_w,
            self.spec.num_tilings,
            self.spec.memory_size,
            self.spec.num_actions,
            self._table,
            self.theta[trial],
            out,
        )
        return out
