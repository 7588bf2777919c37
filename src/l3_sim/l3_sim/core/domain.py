"""The interface every simulated domain implements (gymnasium-style, vectorised).

A domain holds ``num_trials`` independent instances that step in lockstep. Actions are
integers, one per trial; ``-1`` holds a trial (it is not stepped, its reward is 0). A trial
whose episode ends (goal reached, or the step cap) is reset inside the same ``step`` call:
``final_states`` carries the state the step reached and ``states`` the state the next decision
sees. Each trial draws its random start from its own stream, so trials are independent of how
many others run beside them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np


@dataclass(frozen=True)
class DomainKernel:
    """A domain as the batch engine runs it (``l3_bringup.engine``): compiled physics, no Python.

    ``kind`` selects the njit step function (``l3_sim.core.mountain_car.KERNEL_ID``: 0,
    ``l3_sim.core.acrobot.KERNEL_ID``: 1), which reads ``params``; ``push`` (A, k) is the action
    table (per-axis pushes, or the Acrobot's torque); ``starts`` (N, E, d) holds every
    episode's start state, drawn from the trials' own streams. Domains without compiled physics
    (the PyBullet humanoid) have no ``kernel`` method and run through the lockstep runner.
    """

    kind: int
    params: np.ndarray
    push: np.ndarray
    max_steps: int
    starts: np.ndarray


@dataclass(frozen=True)
class ResetResult:
    states: np.ndarray  # (N, d) float64


@dataclass(frozen=True)
class StepResult:
    states: np.ndarray  # (N, d) after resetting the trials that ended
    final_states: np.ndarray  # (N, d) reached by this step
    rewards: np.ndarray  # (N,) float64
    terminated: np.ndarray  # (N,) bool, goal reached
    truncated: np.ndarray  # (N,) bool, step cap hit (and not terminated)


class Domain(Protocol):
    name: str
    state_names: tuple[str, ...]
    action_names: tuple[str, ...]
    state_low: np.ndarray
    state_high: np.ndarray
    num_trials: int

    def reset(self, seed: int | None = None) -> ResetResult: ...

    def step(self, actions: np.ndarray) -> StepResult: ...


def validate_actions(actions: object, num_trials: int, num_actions: int) -> np.ndarray:
    """Return ``actions`` as an int64 vector, or raise ValueError naming what is wrong."""
    arr = np.asarray(actions)
    if arr.shape != (num_trials,):
        raise ValueError(f"expected {num_trials} actions (one per trial), got shape {arr.shape}")
    if arr.dtype.kind not in "iu":
        raise ValueError(f"actions must be integers, got dtype {arr.dtype}")
    arr = arr.astype(np.int64)
    bad = (arr < -1) | (arr >= num_actions)
    if bad.any():
        raise ValueError(f"action {int(arr[bad][0])} out of range: valid are 0..{num_actions - 1} or -1 (hold)")
    return arr


class TrialStreams:
    """One independent numpy Generator per trial, derived from ``seed``, made on first use.

    Stream ``i`` is child ``i`` of ``SeedSequence(seed).spawn(num_trials)`` (same spawn key),
    so creating only the streams a domain draws from (none for fixed starts) changes no number;
    a 1000-car mapping batch no longer pays for 1000 generators it never uses.
    """

    def __init__(self, seed: int | None, num_trials: int):
        self._root = np.random.SeedSequence(seed)
        self._streams: dict[int, np.random.Generator] = {}
        self.num_trials = num_trials

    def __len__(self) -> int:
        return self.num_trials

    def __getitem__(self, i: int) -> np.random.Generator:
        if not 0 <= i < self.num_trials:
            raise IndexError(f"trial {i} out of range 0..{self.num_trials - 1}")
        if i not in self._streams:
            root = self._root
            child = np.random.SeedSequence(root.entropy, spawn_key=(*root.spawn_key, i), pool_size=root.pool_size)
            self._streams[i] = np.random.default_rng(child)
        return self._streams[i]

    def __iter__(self):
        return (self[i] for i in range(self.num_trials))


def trial_streams(seed: int | None, num_trials: int) -> TrialStreams:
    """One independent numpy Generator per trial, derived from ``seed``."""
    return TrialStreams(seed, num_trials)
