"""Unsupervised Hebbian action mapping target -> source (paper Algorithm 4, Eqs. 5-7).

Training (Algorithm 4): every iteration executes a uniformly random source action ``j`` and
a uniformly random target action ``i``, measures their consequences (Eq. 10: the change of
velocity since the previous iteration, gravity included) and, taking in each domain the
consequence on the dimension with the largest magnitude, strengthens the link of the pair:

    Delta w_ij = alpha x_i y_j                                            (Eq. 5)

Iterations run ``parallel`` cars per batch; the weight update does not depend on the
weights, so a batch of K cars for T/K steps is the same estimator as T sequential steps.

Read-out: target action ``i`` is presented as a bipolar one-hot vector (+1 at ``i``, -1
elsewhere); ``sum_j = beta_0 + sum_k w_kj x_k`` (Eq. 6), ``y_j = +1`` if ``sum_j >= 0``
(Eq. 7, ``activation="paper"``) or ``> 0`` (authors' code, ``"code"``), else -1. A target
action with a +1 output maps to the +1 source action of largest sum; one with none is
"neutral", inferred as the source action no other target action maps to (the one with the
smallest total weight magnitude if several are unmapped).

Defaults are the authors' code (bias -0.01, 500 000 iterations, ``>``); the paper's text says
bias 0.01 and 100 000 iterations (see README, "Paper vs. code settings").
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from l3_common.limits import MAX_MAPPING_ITERATIONS, MAX_TRIALS

ACTIVATIONS = ("paper", "code")


@dataclass(frozen=True)
class HebbianSettings:
    learning_rate: float = 0.9
    bias: float = -0.01  # paper: 0.01
    iterations: int = 500_000  # paper: 100 000
    activation: str = "code"  # code: y = +1 iff sum > 0; paper (Eq. 7): sum >= 0
    parallel: int = 1000

    def __post_init__(self) -> None:
        if self.activation not in ACTIVATIONS:
            raise ValueError(f"unknown activation {self.activation!r}; expected one of {ACTIVATIONS}")
        if not 1 <= self.iterations <= MAX_MAPPING_ITERATIONS:
            raise ValueError(f"iterations must lie in 1..{MAX_MAPPING_ITERATIONS}, got {self.iterations}")
        if not 1 <= self.parallel <= MAX_TRIALS:
            raise ValueError(f"parallel must lie in 1..{MAX_TRIALS} (the simulators' trial limit), got {self.parallel}")
        if not np.isfinite(self.learning_rate) or not np.isfinite(self.bias):
            raise ValueError("learning_rate and bias must be finite")


class ConsequenceProbe(Protocol):
    """Executes one action per car and reports its consequences, shape (K, dims)."""

    action_names: tuple[str, ...]

    def consequences(self, actions: np.ndarray) -> np.ndarray: ...


AFTER_RESET = ("pre_reset", "start")


class VelocityChangeProbe:
    """Eq. 10 on any lockstep domain: the change of the chosen state variables per step.

    ``domain`` follows ``l3_sim.core.domain`` (``reset()``, ``step()`` returning ``states`` and
    ``final_states``): an in-process core or a client of the sim node's services.

    ``after_reset`` names what the step after a car's reset is measured against (the paper is
    silent): ``"pre_reset"`` (the authors' map2Dto3D.cpp stores the previous velocity before it
    resets a car at the goal, so the first change after a reset is start velocity minus the
    velocity that reached the goal) or ``"start"`` (the change from the restarted car's start
    state).
    """

    def __init__(self, domain, velocity_indices: list[int], after_reset: str = "pre_reset"):
        if after_reset not in AFTER_RESET:
            raise ValueError(f"unknown after_reset {after_reset!r}; expected one of {AFTER_RESET}")
        self.domain = domain
        self.indices = np.asarray(velocity_indices, dtype=np.int64)
        self.after_reset = after_reset
        self._previous = np.asarray(domain.reset().states)[:, self.indices]
        self.action_names = tuple(domain.action_names)

    def consequences(self, actions: np.ndarray) -> np.ndarray:
        result = self.domain.step(actions)
        final = np.asarray(result.final_states)[:, self.indices]
        change = final - self._previous
        self._previous = final if self.after_reset == "pre_reset" else np.asarray(result.states)[:, self.indices]
        return change


@dataclass(frozen=True)
class ActionMapping:
    source_actions: tuple[str, ...]
    target_actions: tuple[str, ...]
    target_to_source: np.ndarray  # (A_target,) int
    weights: np.ndarray  # (A_target, A_source)
    bias: float
    iterations: int

    def table(self) -> dict[str, str]:
        return {t: self.source_actions[s] for t, s in zip(self.target_actions, self.target_to_source, strict=True)}

    def map(self, target_action: str | int) -> int:
        if isinstance(target_action, str):
            if target_action not in self.target_actions:
                raise ValueError(f"unknown target action {target_action!r}; known: {list(self.target_actions)}")
            target_action = self.target_actions.index(target_action)
        if not 0 <= int(target_action) < len(self.target_actions):
            raise ValueError(f"target action index {target_action} out of range 0..{len(self.target_actions) - 1}")
        return int(self.target_to_source[int(target_action)])


def _dominant(consequences: np.ndarray) -> np.ndarray:
    """Per row, the consequence on the dimension of largest magnitude (first on ties)."""
    pick = np.abs(consequences).argmax(axis=1)
    return consequences[np.arange(len(consequences)), pick]


def read_out(weights: np.ndarray, bias: float, activation: str = "code") -> np.ndarray:
    """Target->source indices from trained weights (Eqs. 6-7 and neutral inference)."""
    n_target, n_source = weights.shape
    inputs = np.where(np.eye(n_target, dtype=bool), 1.0, -1.0)  # bipolar one-hot rows
    sums = bias + inputs @ weights
    fires = sums >= 0 if activation == "paper" else sums > 0
    mapping = np.where(fires.any(axis=1), np.where(fires, sums, -np.inf).argmax(axis=1), -1)
    unmapped_targets = mapping < 0
    if unmapped_targets.any():
        free = np.setdiff1d(np.arange(n_source), mapping[~unmapped_targets])
        candidates = free if len(free) else np.arange(n_source)
        magnitude = np.abs(weights).sum(axis=0)[candidates]
        mapping[unmapped_targets] = candidates[magnitude.argmin()]
    return mapping.astype(np.int64)


def learn_mapping(
    source: ConsequenceProbe,
    target: ConsequenceProbe,
    settings: HebbianSettings,
    seed: int | None = None,
    progress=None,
) -> ActionMapping:
    """Train the Hebbian network by random play in both domains (Algorithm 4)."""
    rng = np.random.default_rng(seed)
    n_source, n_target = len(source.action_names), len(target.action_names)
    weights = np.zeros((n_target, n_source))
    done = 0
    while done < settings.iterations:
        k = min(settings.parallel, settings.iterations - done)
        a_source = np.full(settings.parallel, -1, dtype=np.int64)
        a_target = np.full(settings.parallel, -1, dtype=np.int64)
        a_source[:k] = rng.integers(0, n_source, k)
        a_target[:k] = rng.integers(0, n_target, k)
        y = _dominant(source.consequences(a_source)[:k])
        x = _dominant(target.consequences(a_target)[:k])
        np.add.at(weights, (a_target[:k], a_source[:k]), settings.learning_rate * x * y)
        done += k
        if progress is not None:
            progress(done, settings.iterations)
    return ActionMapping(
        tuple(source.action_names),
        tuple(target.action_names),
        read_out(weights, settings.bias, settings.activation),
        weights,
        settings.bias,
        settings.iterations,
    )
