"""The state mapping learned from experience: which target variables a case is compared with,
and which target actions take cases (the paper's future work, §5.2 and §7), numpy only.

L3 learns its *action* mapping (the Hebbian stage); which target variables are read as the
source state (Eq. 11's projections) and which target actions may follow a retrieved case are
given by hand. ``learn_state_mapping`` chooses both by **regression scoring** (the scoring of
MASTER, Taylor, Kuhlmann & Stone, AAMAS 2008, in ``regression``):

1. one-step transitions of each task along episodes of uniformly random actions from the
   domain's own starts (``rollout_transitions``: any lockstep domain, in process or a
   simulator node through its services, gymnasium's included);
2. the source's one-step model ``s' ~ C f(s) + g_b`` by least squares (``TransitionModel``),
   and ``E[m, a, b]``, its error on the projected target transitions of every candidate
   projection ``m``, target action ``a`` and source action ``b`` (``mapping_errors``);
3. the projections: MASTER's selection (``master_mapping``: disjoint, least mean error first);
4. the actions, matched by their *effects*: the target's own one-step model of the same form
   gives every target action an offset ``g_a``, the source's every source action one ``g_b``;
   an offset is known only up to a shift common to a task's actions (the constant holds the
   drift), so each is taken from the actions' median per variable (``action_effects``: a
   variable most actions leave alone, or push both ways alike, has its no-push at 0; the
   state term's misfit cancels) and, on each projection, divided by the
   largest effect of that task's actions there (two tasks push with different strengths: the
   directions are compared), ``ê_a`` and ``ê_b``; target action ``a`` maps on projection ``m``
   to ``b*(m, a) = argmin_b |ê_a[P_m] - ê_b|^2``. (The absolute errors ``E`` choose the
   projections well and the actions badly: an action's push is small beside the bias of a
   model fitted on the other task, which then decides ``argmin_b E``.)
5. each target action's projection (``action_projection``): ``a`` *moves* projection ``m``
   when ``|ê_a[P_m]| >= STILL`` (at least half the strongest target action's effect there:
   the 3D car's west and east on (x, ẋ), not its neutral, south or north), takes the cases of
   the projection it moves most, and none (``-1``) when it moves none.

On the 3D car this reads (x, ẋ) and (y, ẏ) as the projections, west/east on the first,
south/north on the second and neutral on none: the hand mapping of ``mountain_car.yaml``.
The cost is the target transitions used (``StateMapping.target_transitions``), experience
the curves do not count.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from l3_mapper.core.regression import (
    TransitionModel,
    Transitions,
    candidate_projections,
    mapping_errors,
    master_mapping,
)

STILL = 0.5  # a target action moving a projection less than this share of the strongest one does not move it


@dataclass(frozen=True)
class StateMapping:
    """A learned state mapping (module docstring)."""

    projections: list[tuple[int, ...]]  # target variables read as the source state, per projection
    action_projection: list[int]  # per target action: the projection whose cases it takes, -1 none
    action_maps: np.ndarray  # (P, A_target): b*(m, a), the least-error source action per projection
    scores: list[float]  # each projection's mean over target actions of min_b E
    target_transitions: int  # target experience used (not in the learning curves)
    source_transitions: int

    def to_dict(self) -> dict:
        return {
            "method": "regression",
            "projections": [list(p) for p in self.projections],
            "action_projection": list(self.action_projection),
            "action_maps": self.action_maps.tolist(),
            "scores": list(self.scores),
            "target_transitions": self.target_transitions,
            "source_transitions": self.source_transitions,
        }


def rollout_transitions(domain, count: int, seed: int, progress=None) -> Transitions:
    """``count`` transitions of a lockstep ``domain`` (``reset``/``step`` over N copies, in
    process or a simulator node's client) along episodes of uniformly random actions from its
    own starts: (state, action, the state the step reached), the reached state before any
    restart. ``progress(n)`` is told each step's ``n`` new transitions."""
    if count < 1:
        raise ValueError("count must be >= 1")
    rng = np.random.default_rng(seed)
    states = np.asarray(domain.reset(seed).states, dtype=np.float64)
    n, k = domain.num_trials, len(domain.action_names)  # (a node's client knows its actions after a reset)
    parts: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
    got = 0
    while got < count:
        actions = rng.integers(0, k, n)
        result = domain.step(actions)
        parts.append((states, actions, np.asarray(result.final_states, dtype=np.float64)))
        states = np.asarray(result.states, dtype=np.float64)
        got += n
        if progress is not None:
            progress(n)
    s, a, s2 = (np.concatenate(x)[:count] for x in zip(*parts, strict=True))
    return Transitions(s, a.astype(np.int64), s2)


def action_effects(model: TransitionModel) -> np.ndarray:
    """Each action's offset from the median of its task's actions, per variable, (A, d) (step 4)."""
    return model.action_offsets - np.median(model.action_offsets, axis=0, keepdims=True)


def directions(effects: np.ndarray, projection: tuple[int, ...], scale: np.ndarray) -> np.ndarray:
    """``effects`` (A, d) read on ``projection`` in units of ``scale``, divided by the largest
    action's norm there (step 4): (A, len(projection)), the strongest action's norm 1."""
    p = list(projection)
    e = effects[:, p] / scale[p]
    return e / max(float(np.sqrt((e**2).sum(axis=1)).max()), 1e-300)


def learned_actions(target_effects: np.ndarray, source_effects: np.ndarray, projections: list[tuple[int, ...]],
                    target_scale: np.ndarray, source_scale: np.ndarray) -> tuple[np.ndarray, list[int]]:  # fmt: skip
    """Steps 4 and 5: ``b*`` per projection and target action (P, A_target), and each target
    action's projection (-1: none)."""
    source = directions(source_effects, tuple(range(source_effects.shape[1])), source_scale)
    maps, strength = [], []
    for p in projections:
        target = directions(target_effects, p, target_scale)
        maps.append((((target[:, None, :] - source[None, :, :]) ** 2).sum(axis=2)).argmin(axis=1))
        strength.append(np.sqrt((target**2).sum(axis=1)))
    strength_ = np.stack(strength)  # (P, A_target)
    moved = [int(strength_[:, a].argmax()) if strength_[:, a].max() >= STILL else -1
             for a in range(strength_.shape[1])]  # fmt: skip
    return np.stack(maps), moved


def _scale(domain, data: Transitions) -> np.ndarray:
    """Each variable's range: the domain's bounds, or where one is unbounded the range observed."""
    scale = np.asarray(domain.state_high, dtype=np.float64) - np.asarray(domain.state_low, dtype=np.float64)
    spread = np.maximum(data.states.max(axis=0) - data.states.min(axis=0), 1e-9)
    return np.where(np.isfinite(scale) & (scale > 0), scale, spread)


def learn_state_mapping(source, target, count: int = 10_000, degree: int = 5, seed: int = 0,
                        progress=None) -> StateMapping:  # fmt: skip
    """The state mapping target -> source by regression scoring (module docstring): ``source``
    and ``target`` are lockstep domains, ``count`` transitions of each, the models of polynomial
    ``degree``; deterministic in ``seed``; ``progress(done, total)`` after each step of either
    task (its transitions of both). (``count``: with 2000 the 3D car's actions were read
    on the wrong axis on most seeds, a push of 0.001 in a velocity range of 0.14 lost in the
    estimate of the offsets; with 10 000 and 40 000 on none of 10.)"""
    done = [0]

    def stepped(n: int) -> None:
        done[0] += n
        if progress is not None:
            progress(min(done[0], 2 * count), 2 * count)

    src = rollout_transitions(source, count, seed, stepped)
    done[0] = count  # (a last step's copies beyond count are not kept)
    tgt = rollout_transitions(target, count, seed + 1, stepped)
    model = TransitionModel.fit(src, len(source.action_names), degree)
    candidates = candidate_projections(len(target.state_names), len(source.state_names))
    scale = _scale(target, tgt)
    errors = mapping_errors(model, tgt, candidates, len(target.action_names), scale)
    learned = master_mapping(errors, candidates)
    own = TransitionModel.fit(tgt, len(target.action_names), degree)
    maps, moved = learned_actions(action_effects(own), action_effects(model), learned.projections, scale,
                                  _scale(source, src))  # fmt: skip
    return StateMapping(
        projections=learned.projections,
        action_projection=moved,
        action_maps=maps,
        scores=learned.scores,
        target_transitions=len(tgt.actions),
        source_transitions=len(src.actions),
    )
