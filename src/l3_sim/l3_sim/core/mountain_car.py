"""Mountain car on a curve (2D, one axis) and on a separable surface (3D, two axes).

Dynamics (paper Eq. 9, per axis q with position ``q`` and velocity ``q_dot``; unit time step,
velocity first, gravity uses the *old* position)::

    q_dot' = clip(q_dot + thrust * u_q - gravity * cos(3 q), -v_max, v_max)
    q'     = clip(q + q_dot', position_min, position_max)

with ``u_q in {-1, 0, +1}`` the action's push on that axis. Walls are inelastic: at
``position_min`` a negative velocity is zeroed (and, with ``inelastic_walls="both"``, a positive
one at ``position_max``). The episode terminates when every axis reaches ``goal_position``;
reward is -1 every step (the terminal step included). Episodes are truncated after
``max_steps`` steps.

State order (fixed): 2D ``(x, x_dot)``; 3D ``(x, x_dot, y, y_dot)``. Actions: 2D
``left, neutral, right`` (indices 0, 1, 2, thrust ``a - 1``); 3D ``neutral, west, east, south,
north`` (west/east push x, south/north push y).

Where the paper and the authors' code differ, the setting is named and defaults to the code
(see ``MountainCarSettings`` and README "Paper vs. code settings"): thrust 0.001 (paper text
0.0007), ``position_max`` 0.6 (Eq. 9 writes 0.5), fixed start (-0.5, 0[, -0.5, 0]).
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields, replace

import numpy as np

from l3_sim.core.domain import ResetResult, StepResult, trial_streams, validate_actions

START_MODES = ("fixed", "uniform", "gym")


@dataclass(frozen=True)
class MountainCarSettings:
    """Physical and episode settings of a mountain car (units: position, position/step)."""

    thrust: float = 0.001  # paper text: 0.0007; every public implementation: 0.001
    gravity: float = 0.0025
    velocity_max: float = 0.07
    position_min: float = -1.2
    position_max: float = 0.6  # paper Eq. 9: 0.5 (inconsistent with its range text)
    goal_position: float = 0.5
    max_steps: int = 10_000  # 2D source (paper Sec. 5.1); the 3D default is 5000 (learn3D.cpp)
    start: str = "fixed"  # fixed | uniform (S&B 1998: whole ranges) | gym (x ~ U[-0.6,-0.4])
    start_position: float = -0.5  # Sutton's MCarInit / the authors' mcar3D.cpp
    # left | both (Partalas's intent) | none: the authors' mcar3D.cpp keeps the state in float32
    # and compares it with the double bounds (x == 0.6), which never holds, so no wall there
    # ever zeroes a velocity (the car stays pinned while its velocity pushes into the wall)
    inelastic_walls: str = "left"

    def __post_init__(self) -> None:
        if self.start not in START_MODES:
            raise ValueError(f"unknown start mode {self.start!r}; expected one of {START_MODES}")
        if self.inelastic_walls not in ("left", "both", "none"):
            raise ValueError("inelastic_walls must be 'left', 'both' or 'none'")
        if self.max_steps < 1:
            raise ValueError("max_steps must be >= 1")

    @classmethod
    def from_options(cls, base: MountainCarSettings, options: dict | None) -> MountainCarSettings:
        """``base`` with the keys of ``options`` replaced; unknown keys raise ValueError."""
        if not options:
            return base
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(options) - known)
        if unknown:
            raise ValueError(f"unknown mountain-car setting(s) {unknown}; known: {sorted(known)}")
        return replace(base, **options)


@dataclass
class MountainCar:
    """``num_trials`` mountain cars with ``len(push)`` axes, stepped in lockstep."""

    name: str
    state_names: tuple[str, ...]
    action_names: tuple[str, ...]
    push: np.ndarray  # (num_actions, num_axes) in {-1, 0, 1}
    num_trials: int
    settings: MountainCarSettings
    seed: int | None = None
    _pos: np.ndarray = field(init=False, repr=False)
    _vel: np.ndarray = field(init=False, repr=False)
    _steps: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if self.num_trials < 1:
            raise ValueError("num_trials must be >= 1")
        s = self.settings
        axes = self.push.shape[1]
        self.state_low = np.tile([s.position_min, -s.velocity_max], axes).astype(np.float64)
        self.state_high = np.tile([s.position_max, s.velocity_max], axes).astype(np.float64)
        self.reset(self.seed)

    @property
    def num_axes(self) -> int:
        return int(self.push.shape[1])

    def reset(self, seed: int | None = None) -> ResetResult:
        if seed is not None:
            self.seed = seed
        self._streams = trial_streams(self.seed, self.num_trials)
        shape = (self.num_trials, self.num_axes)
        self._pos = np.empty(shape)
        self._vel = np.empty(shape)
        self._steps = np.zeros(self.num_trials, dtype=np.int64)
        self._start(np.ones(self.num_trials, dtype=bool))
        return ResetResult(states=self.states())

    def states(self) -> np.ndarray:
        """Current states, shape (N, 2 * axes), order (q, q_dot) per axis."""
        out = np.empty((self.num_trials, 2 * self.num_axes))
        out[:, 0::2] = self._pos
        out[:, 1::2] = self._vel
        return out

    def _start(self, which: np.ndarray) -> None:
        s = self.settings
        for i in np.flatnonzero(which):
            rng = self._streams[i]
            if s.start == "fixed":
                self._pos[i] = s.start_position
                self._vel[i] = 0.0
            elif s.start == "uniform":
                self._pos[i] = rng.uniform(s.position_min, s.position_max, self.num_axes)
                self._vel[i] = rng.uniform(-s.velocity_max, s.velocity_max, self.num_axes)
            else:  # gym
                self._pos[i] = rng.uniform(-0.6, -0.4, self.num_axes)
                self._vel[i] = 0.0
        self._steps[which] = 0

    def step(self, actions: np.ndarray) -> StepResult:
        s = self.settings
        acts = validate_actions(actions, self.num_trials, len(self.action_names))
        moving = acts >= 0
        push = self.push[np.where(moving, acts, 0)]
        pos, vel = self._pos, self._vel
        new_vel = np.clip(vel + s.thrust * push - s.gravity * np.cos(3.0 * pos), -s.velocity_max, s.velocity_max)
        new_pos = np.clip(pos + new_vel, s.position_min, s.position_max)
        if s.inelastic_walls != "none":
            new_vel[(new_pos == s.position_min) & (new_vel < 0.0)] = 0.0
        if s.inelastic_walls == "both":
            new_vel[(new_pos == s.position_max) & (new_vel > 0.0)] = 0.0
        pos[moving] = new_pos[moving]
        vel[moving] = new_vel[moving]
        self._steps[moving] += 1
        final = self.states()
        terminated = moving & np.all(pos >= s.goal_position, axis=1)
        truncated = moving & ~terminated & (self._steps >= s.max_steps)
        rewards = np.where(moving, -1.0, 0.0)
        ended = terminated | truncated
        if ended.any():
            self._start(ended)
        return StepResult(self.states(), final, rewards, terminated, truncated)


MC2D_DEFAULTS = MountainCarSettings()
MC3D_DEFAULTS = MountainCarSettings(max_steps=5000, inelastic_walls="both")


def mountain_car_2d(num_trials: int = 1, seed: int | None = None, **options) -> MountainCar:
    """Sutton & Barto's mountain car: state (x, x_dot), actions left/neutral/right."""
    return MountainCar(
        name="mountain_car_2d",
        state_names=("x", "x_dot"),
        action_names=("left", "neutral", "right"),
        push=np.array([[-1.0], [0.0], [1.0]]),
        num_trials=num_trials,
        settings=MountainCarSettings.from_options(MC2D_DEFAULTS, options),
        seed=seed,
    )


def mountain_car_3d(num_trials: int = 1, seed: int | None = None, **options) -> MountainCar:
    """Taylor's 3D mountain car, separable surface (Partalas / the authors' mcar3D.cpp)."""
    return MountainCar(
        name="mountain_car_3d",
        state_names=("x", "x_dot", "y", "y_dot"),
        action_names=("neutral", "west", "east", "south", "north"),
        push=np.array([[0.0, 0.0], [-1.0, 0.0], [1.0, 0.0], [0.0, -1.0], [0.0, 1.0]]),
        num_trials=num_trials,
        settings=MountainCarSettings.from_options(MC3D_DEFAULTS, options),
        seed=seed,
    )
