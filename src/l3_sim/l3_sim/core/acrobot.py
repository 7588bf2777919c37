"""Acrobot (Sutton & Barto 1998, Sec. 11.3): the source task of the paper's Experiment 2.

Two links hanging from a fixed pivot; the torque acts at the joint between them. State
``(theta1, theta2, dtheta1, dtheta2)`` in rad and rad/s, theta = 0 hanging straight down,
theta2 relative to link 1. Dynamics (the book's equations, ``domain-specs.md`` Sec. 3.1; not
RL-Library's φ1 with the θ̇1θ̇2 term's sign flipped)::

    d1 = m1 lc1² + m2 (l1² + lc2² + 2 l1 lc2 cos θ2) + I1 + I2
    d2 = m2 (lc2² + l1 lc2 cos θ2) + I2
    φ2 = m2 lc2 g cos(θ1 + θ2 − π/2)
    φ1 = −m2 l1 lc2 θ̇2² sin θ2 − 2 m2 l1 lc2 θ̇2 θ̇1 sin θ2 + (m1 lc1 + m2 l1) g cos(θ1 − π/2) + φ2
    θ̈2 = (τ + d2/d1 φ1 − m2 l1 lc2 θ̇1² sin θ2 − φ2) / (m2 lc2² + I2 − d2²/d1)
    θ̈1 = −(d2 θ̈2 + φ1) / d1

with m1 = m2 = 1 kg, l1 = l2 = 1 m, lc1 = lc2 = 0.5 m, I1 = I2 = 1 kg m², g = 9.8 m/s². Actions
``torque-``, ``torque0``, ``torque+`` (indices 0, 1, 2) apply τ = −1, 0, +1 N m for one 0.2 s
decision. The goal is the tip one link length above the pivot, −cos θ1 − cos(θ1 + θ2) > 1
(l1 = l2 = 1); reward −1 every step (the terminal one included, as the mountain cars); episodes
are truncated after ``max_steps`` decisions (the paper: 20 000).

The book does not say how it integrates; two named readings (``AcrobotSettings.integrator``):

* ``euler4`` -- the book's implementations (RL-Library's Java Acrobot): 4 sub-steps of 0.05 s
  of semi-implicit Euler (θ̇ += θ̈ dt, then θ += θ̇ dt with the new velocity), ending early
  when a sub-step reaches the goal; then θ̇1, θ̇2 are clipped to ±4π, ±9π and an angle beyond
  ±π is clamped to ±π with its joint's velocity set to 0;
* ``rk4`` -- gymnasium Acrobot-v1: one RK4 step over 0.2 s, then θ1, θ2 wrapped into [−π, π]
  and the velocities clipped to ±4π, ±9π.

Starts (``start``): ``rest`` (0, 0, 0, 0), the paper's and the book's; ``uniform``, each state
variable ~ U[−0.1, 0.1] (gymnasium's reset), from each trial's own stream.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields, replace

import numpy as np
from numba import njit

from l3_sim.core.domain import DomainKernel, ResetResult, StepResult, trial_streams, validate_actions

KERNEL_ID = 1  # l3_sim.core.domain.DomainKernel.kind of the Acrobot
INTEGRATORS = ("euler4", "rk4")
START_MODES = ("rest", "uniform")
TORQUES = np.array([[-1.0], [0.0], [1.0]])  # per action, N m (the kernels' ``push`` table)


@dataclass(frozen=True)
class AcrobotSettings:
    """Physical constants (SI units) and episode settings of the Acrobot."""

    link_mass_1: float = 1.0
    link_mass_2: float = 1.0
    link_length_1: float = 1.0
    link_length_2: float = 1.0
    link_com_1: float = 0.5  # lc1, pivot to link 1's centre of mass
    link_com_2: float = 0.5
    link_moi_1: float = 1.0
    link_moi_2: float = 1.0
    gravity: float = 9.8
    decision_s: float = 0.2  # one action every 0.2 s (the book: 4 steps of 0.05 s)
    max_velocity_1: float = 4 * np.pi
    max_velocity_2: float = 9 * np.pi
    integrator: str = "euler4"  # euler4 (the book's implementations) | rk4 (gymnasium Acrobot-v1)
    start: str = "rest"  # rest (the paper) | uniform (U[-0.1, 0.1], gymnasium)
    max_steps: int = 20_000  # the paper's episode cap

    def __post_init__(self) -> None:
        if self.integrator not in INTEGRATORS:
            raise ValueError(f"unknown integrator {self.integrator!r}; expected one of {INTEGRATORS}")
        if self.start not in START_MODES:
            raise ValueError(f"unknown start mode {self.start!r}; expected one of {START_MODES}")
        if self.max_steps < 1:
            raise ValueError("max_steps must be >= 1")
        values = [getattr(self, f.name) for f in fields(self) if f.type == "float"]
        if not all(np.isfinite(v) and v > 0 for v in values):
            raise ValueError("the Acrobot's masses, lengths, inertias, gravity, time and velocity bounds must be > 0")

    def kernel_params(self) -> np.ndarray:
        """The settings as the float vector ``acrobot_step`` reads."""
        return np.array(
            [
                self.link_mass_1,
                self.link_mass_2,
                self.link_length_1,
                self.link_length_2,
                self.link_com_1,
                self.link_com_2,
                self.link_moi_1,
                self.link_moi_2,
                self.gravity,
                self.decision_s,
                self.max_velocity_1,
                self.max_velocity_2,
                float(INTEGRATORS.index(self.integrator)),
            ]
        )

    @classmethod
    def from_options(cls, options: dict | None) -> AcrobotSettings:
        """Defaults with the keys of ``options`` replaced; unknown keys raise ValueError."""
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(options or {}) - known)
        if unknown:
            raise ValueError(f"unknown acrobot setting(s) {unknown}; known: {sorted(known)}")
        return replace(cls(), **(options or {}))


@njit(cache=True, inline="always")
def _accelerations(t1, t2, d1_, d2_, torque, p):
    """(θ̈1, θ̈2) of the book's equations at state (t1, t2, d1_, d2_) under ``torque``."""
    m1, m2, l1, lc1, lc2, i1, i2, g = p[0], p[1], p[2], p[4], p[5], p[6], p[7], p[8]
    d1 = m1 * lc1 * lc1 + m2 * (l1 * l1 + lc2 * lc2 + 2.0 * l1 * lc2 * np.cos(t2)) + i1 + i2
    d2 = m2 * (lc2 * lc2 + l1 * lc2 * np.cos(t2)) + i2
    phi2 = m2 * lc2 * g * np.cos(t1 + t2 - np.pi / 2.0)
    phi1 = (
        -m2 * l1 * lc2 * d2_ * d2_ * np.sin(t2)
        - 2.0 * m2 * l1 * lc2 * d2_ * d1_ * np.sin(t2)
        + (m1 * lc1 + m2 * l1) * g * np.cos(t1 - np.pi / 2.0)
        + phi2
    )
    dd2 = (torque + d2 / d1 * phi1 - m2 * l1 * lc2 * d1_ * d1_ * np.sin(t2) - phi2) / (
        m2 * lc2 * lc2 + i2 - d2 * d2 / d1
    )
    dd1 = -(d2 * dd2 + phi1) / d1
    return dd1, dd2


@njit(cache=True, inline="always")
def _tip_above(t1, t2, p):
    """The goal: the tip above the pivot by more than one link length (l1 = l2 = 1)."""
    return -p[2] * np.cos(t1) - p[3] * np.cos(t1 + t2) > 1.0


@njit(cache=True, inline="always")
def _wrap(x):
    """Into [-π, π] as gymnasium's ``wrap`` does (shifts by 2π until inside)."""
    while x > np.pi:
        x -= 2.0 * np.pi
    while x < -np.pi:
        x += 2.0 * np.pi
    return x


@njit(cache=True, inline="always")
def acrobot_step(state, push, action, params):
    """Advance one Acrobot by one 0.2 s decision in place; return (reward, terminated).

    ``state`` is (θ1, θ2, θ̇1, θ̇2), ``push[action, 0]`` the torque in N m, ``params``
    ``AcrobotSettings.kernel_params()``. The batch engine and ``Acrobot`` both call this.
    """
    torque = push[action, 0]
    t1, t2, w1, w2 = state[0], state[1], state[2], state[3]
    dt, v1, v2 = params[9], params[10], params[11]
    if params[12] == 0.0:  # euler4: 4 semi-implicit Euler sub-steps, early stop at the goal
        h = dt / 4.0
        for _ in range(4):
            a1, a2 = _accelerations(t1, t2, w1, w2, torque, params)
            w1 += a1 * h
            w2 += a2 * h
            t1 += w1 * h
            t2 += w2 * h
            if _tip_above(t1, t2, params):
                break
        w1 = min(max(w1, -v1), v1)
        w2 = min(max(w2, -v2), v2)
        if t1 > np.pi or t1 < -np.pi:
            t1 = min(max(t1, -np.pi), np.pi)
            w1 = 0.0
        if t2 > np.pi or t2 < -np.pi:
            t2 = min(max(t2, -np.pi), np.pi)
            w2 = 0.0
    else:  # rk4: one classical Runge-Kutta step over dt (gymnasium's rk4 with t = [0, dt])
        k1a, k1b = _accelerations(t1, t2, w1, w2, torque, params)
        h2 = dt / 2.0
        k2a, k2b = _accelerations(t1 + h2 * w1, t2 + h2 * w2, w1 + h2 * k1a, w2 + h2 * k1b, torque, params)
        q1, q2, u1, u2 = w1 + h2 * k1a, w2 + h2 * k1b, w1 + h2 * k2a, w2 + h2 * k2b
        k3a, k3b = _accelerations(t1 + h2 * q1, t2 + h2 * q2, u1, u2, torque, params)
        r1, r2 = w1 + dt * k3a, w2 + dt * k3b
        k4a, k4b = _accelerations(t1 + dt * u1, t2 + dt * u2, r1, r2, torque, params)
        t1 = t1 + dt / 6.0 * (w1 + 2.0 * q1 + 2.0 * u1 + r1)
        t2 = t2 + dt / 6.0 * (w2 + 2.0 * q2 + 2.0 * u2 + r2)
        w1 = w1 + dt / 6.0 * (k1a + 2.0 * k2a + 2.0 * k3a + k4a)
        w2 = w2 + dt / 6.0 * (k1b + 2.0 * k2b + 2.0 * k3b + k4b)
        t1, t2 = _wrap(t1), _wrap(t2)
        w1 = min(max(w1, -v1), v1)
        w2 = min(max(w2, -v2), v2)
    state[0], state[1], state[2], state[3] = t1, t2, w1, w2
    return -1.0, _tip_above(t1, t2, params)


@njit(cache=True)
def _step_all(states, actions, push, params, steps, max_steps, rewards, terminated, truncated):
    for i in range(states.shape[0]):
        if actions[i] < 0:
            rewards[i], terminated[i], truncated[i] = 0.0, False, False
            continue
        rewards[i], terminated[i] = acrobot_step(states[i], push, actions[i], params)
        steps[i] += 1
        truncated[i] = not terminated[i] and steps[i] >= max_steps


@dataclass
class Acrobot:
    """``num_trials`` Acrobots stepped in lockstep (the ``l3_sim.core.domain`` protocol)."""

    num_trials: int
    settings: AcrobotSettings = field(default_factory=AcrobotSettings)
    seed: int | None = None
    name: str = "acrobot"
    state_names: tuple[str, ...] = ("theta1", "theta2", "dtheta1", "dtheta2")
    action_names: tuple[str, ...] = ("torque-", "torque0", "torque+")

    def __post_init__(self) -> None:
        if self.num_trials < 1:
            raise ValueError("num_trials must be >= 1")
        s = self.settings
        self.state_low = np.array([-np.pi, -np.pi, -s.max_velocity_1, -s.max_velocity_2])
        self.state_high = -self.state_low
        self._params = s.kernel_params()
        self.reset(self.seed)

    def reset(self, seed: int | None = None) -> ResetResult:
        if seed is not None:
            self.seed = seed
        self._streams = trial_streams(self.seed, self.num_trials)
        self._state = np.empty((self.num_trials, 4))
        self._steps = np.zeros(self.num_trials, dtype=np.int64)
        self._start(np.arange(self.num_trials))
        return ResetResult(states=self._state.copy())

    def _draw_starts(self, streams, trials: np.ndarray) -> np.ndarray:
        """Start states of ``trials``: at rest, or one U[-0.1, 0.1]^4 draw from each one's stream."""
        out = np.zeros((len(trials), 4))
        if self.settings.start == "uniform":
            for row, i in enumerate(trials):
                out[row] = streams[i].uniform(-0.1, 0.1, 4)
        return out

    def _start(self, trials: np.ndarray) -> None:
        self._state[trials] = self._draw_starts(self._streams, trials)
        self._steps[trials] = 0

    def kernel(self, episodes: int) -> DomainKernel:
        """This domain for the batch engine; starts drawn as ``reset`` + ``episodes`` episodes would."""
        streams = trial_streams(self.seed, self.num_trials)
        every_trial = np.arange(self.num_trials)
        starts = np.stack([self._draw_starts(streams, every_trial) for _ in range(episodes)], axis=1)
        return DomainKernel(KERNEL_ID, self._params, TORQUES, self.settings.max_steps, starts)

    def step(self, actions: np.ndarray) -> StepResult:
        acts = validate_actions(actions, self.num_trials, len(self.action_names))
        n = self.num_trials
        rewards, terminated, truncated = np.zeros(n), np.zeros(n, dtype=bool), np.zeros(n, dtype=bool)
        _step_all(self._state, acts, TORQUES, self._params, self._steps, self.settings.max_steps, rewards,
                  terminated, truncated)  # fmt: skip
        final = self._state.copy()
        ended = np.flatnonzero(terminated | truncated)
        if len(ended):
            self._start(ended)
        return StepResult(self._state.copy(), final, rewards, terminated, truncated)


def acrobot(num_trials: int = 1, seed: int | None = None, **options) -> Acrobot:
    """The book's Acrobot: state (theta1, theta2, dtheta1, dtheta2), actions torque-/torque0/torque+."""
    return Acrobot(num_trials=num_trials, settings=AcrobotSettings.from_options(options), seed=seed)
