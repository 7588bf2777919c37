"""Heuristic functions H for HARL action choice (paper Eqs. 4, 12, 13, 15).

A heuristic source turns a batch of states into a boolean mask of favoured actions; its
``kind`` tells the learner how to value them (see ``l3_agent.core.td``):

* ``CaseHeuristic`` -- CB-HARL / L3 (Eq. 12): the retrieved case's source action ``a_c``
  favours the target actions ``a`` with ``map(a) = a_c``; with Eq. 11's two projections only
  the actions acting on the matched projection qualify, and only the first of them (the
  authors' learn3D: west before east, south before north). A case whose source action is
  mapped to by no qualifying action gives no heuristic. ``CaseHeuristic.values`` turns the
  same retrieval into case-seeded values (static advice, ``case_value_row``) instead.
* ``StateRuleHeuristic`` -- hand-coded rules on one state variable each: Eq. 13 for
  HA-SARSA(lambda) on the 3D mountain car ("if x_dot < 0 favour west; if y_dot < 0 favour
  south", kind ``constant``), Eq. 15 for HAQL on the humanoid (kind ``advantage``). Sec. 5.2
  states Eq. 15's rule in words, "if the Nao is leaning forward, move the HIP angle -0.5 deg,
  if it is leaning backward, move the HIP angle +0.5 deg": ``humanoid_lean`` (the default)
  tests the body's lean, the torso pitch; ``humanoid_hip_joint`` (a variant) reads the
  equation's "HipPitch > 0" as the hip joint's own angle.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numba import njit

from l3_common.retrieval import RetrievalArrays


class Retrieval(Protocol):
    """What a batched case query returns (l3_casebase.core.Retrieval or a service reply)."""

    found: np.ndarray  # (n,) bool
    case_index: np.ndarray  # (n,) retrieved case, -1 when not found
    action: np.ndarray  # (n,) source action, -1 when not found
    expected_return: np.ndarray  # (n,) the case's R (the source's return), NaN or 0 when not found
    projection_index: np.ndarray  # (n,) projection that matched


# ``retriever(states)`` reads each state through the job's Eq. 11 projections;
# ``retriever(states, projections)`` through the (P, width) ones given
Retriever = Callable[..., Retrieval]


class HeuristicSource(Protocol):
    kind: str
    num_actions: int

    def select(self, states: np.ndarray, rows: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(favoured-action mask (n, A), case behind it (n,), -1 for none or a rule) at
        ``states``, the states of the job's trials ``rows`` (None: trials 0..n-1)."""
        ...


@njit(cache=True, inline="always")
def case_mask_row(found, source_action, projection, target_to_source, action_projection, out):
    """Eq. 12 for one state: favour the first target action mapped to the case's action.

    With ``action_projection`` (non-empty) the action must also act on the matched projection.
    """
    out.fill(False)
    if not found:
        return
    for a in range(target_to_source.shape[0]):
        if target_to_source[a] != source_action:
            continue
        if action_projection.shape[0] and action_projection[a] != projection:
            continue
        out[a] = True
        return


@njit(cache=True, inline="always")
def case_value_row(mask_row, value, scale, margin, out):
    """Case-seeded values (static advice) for one state, from Eq. 12's mask of the retrieved case:

        Phi(s, a_c) = scale R,   Phi(s, a) = scale R - margin  (a != a_c),

    with ``a_c`` the favoured target action and ``R`` = ``value``, the cases' expected return
    (the source's return, its reward units: both built-in pairs pay -1 a step); where no action
    is favoured (no case in the retrieval's scope, or one no qualifying action maps to)
    ``Phi(s, .) = scale R`` for every action, with ``R`` the nearest cases' return
    (``value_reach: nearest``) or 0 (``scope``: the caller passes 0). Added to Q, a fixed Phi is
    what initialising Q with Phi is (Wiewiora, Cottrell & Elkan 2003): the case action is greedy
    until the learner's own values disagree, at the case's return, not above it."""
    favoured = -1
    for a in range(mask_row.shape[0]):
        if mask_row[a]:
            favoured = a
            break
    level = scale * value
    for a in range(out.shape[0]):
        out[a] = level - margin if favoured >= 0 and a != favoured else level


@njit(cache=True)
def _case_values(masks, case_return, scale, margin, out):
    for i in range(out.shape[0]):
        case_value_row(masks[i], case_return[i], scale, margin, out[i])


@njit(cache=True, inline="always")
def rule_mask_row(state, state_index, sign, bound, action, out):
    """Eqs. 13, 15 for one state: ``out[action[k]]`` when ``sign[k] state[state_index[k]] < bound[k]``
    (``sign`` +1: the variable below its threshold; -1: above it, ``bound`` = sign x threshold)."""
    out.fill(False)
    for k in range(state_index.shape[0]):
        if sign[k] * state[state_index[k]] < bound[k]:
            out[action[k]] = True


@njit(cache=True)
def _case_masks(found, source_action, projection, target_to_source, action_projection, out):
    for i in range(out.shape[0]):
        case_mask_row(found[i], source_action[i], projection[i], target_to_source, action_projection, out[i])


@njit(cache=True)
def _rule_masks(states, state_index, sign, bound, action, out):
    for i in range(out.shape[0]):
        rule_mask_row(states[i], state_index, sign, bound, action, out[i])


@dataclass
class CaseHeuristic:
    """Eq. 12 from retrieved cases; ``retriever`` is in-process or a casebase service client,
    one for every trial or a sequence of one per trial (each trial's own case base, in the job's
    row order: ``LearningJob.heuristic.per_trial``)."""

    retriever: Retriever | Sequence[Retriever]
    target_to_source: np.ndarray  # (A_target,) source action index per target action
    action_projection: np.ndarray | None = None  # (A_target,) projection an action acts on, -1 none
    kind: str = "advantage"
    projections: np.ndarray | None = None  # (P, width) the retriever's Eq. 11 read-outs (values' sum)
    # values: the threshold of the level's queries (``every_case_threshold``: the nearest case
    # however far, ``value_reach: nearest``); None: the retriever's own (``scope``)
    value_threshold: float | None = None

    def __post_init__(self) -> None:
        self.target_to_source = np.asarray(self.target_to_source, dtype=np.int64)
        if self.action_projection is not None:
            self.action_projection = np.asarray(self.action_projection, dtype=np.int64)
            if self.action_projection.shape != self.target_to_source.shape:
                raise ValueError("action_projection needs one entry per target action")

    @property
    def projection_table(self) -> np.ndarray:
        """``action_projection``, or an empty vector when actions are not tied to projections."""
        return np.zeros(0, dtype=np.int64) if self.action_projection is None else self.action_projection

    @property
    def num_actions(self) -> int:
        return len(self.target_to_source)

    def _retrieve(self, states: np.ndarray, rows: np.ndarray | None, *projections,
                  threshold: float | None = None) -> Retrieval:  # fmt: skip
        """The retriever's answer at ``states`` (trials ``rows``; None: 0..n-1), through its own
        projections or the ``projections`` given, at its own threshold or ``threshold``; per
        trial, each row asks its trial's own."""
        options = {} if threshold is None else {"threshold": threshold}
        if callable(self.retriever):
            return self.retriever(states, *projections, **options)
        rows = np.arange(len(states)) if rows is None else np.asarray(rows, dtype=np.int64)
        if len(rows) != len(states):
            raise ValueError(f"{len(states)} states for {len(rows)} trial rows")
        parts = [self.retriever[t](states[k : k + 1], *projections, **options) for k, t in enumerate(rows)]
        if not parts:
            return RetrievalArrays(*(np.zeros(0, dtype=t) for t in (bool, np.int64, np.int64, float, float, np.int64)))
        return RetrievalArrays(*(np.concatenate([np.asarray(getattr(p, name)) for p in parts])
                              for name in RetrievalArrays.__dataclass_fields__))  # fmt: skip

    def _masks(self, states: np.ndarray, rows: np.ndarray | None = None) -> tuple[np.ndarray, Retrieval]:
        found = self._retrieve(states, rows)
        out = np.zeros((len(states), self.num_actions), dtype=np.bool_)
        _case_masks(
            np.asarray(found.found, dtype=np.bool_),
            np.asarray(found.action, dtype=np.int64),
            np.asarray(found.projection_index, dtype=np.int64),
            self.target_to_source,
            self.projection_table,
            out,
        )
        return out, found

    def select(self, states: np.ndarray, rows: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        out, found = self._masks(states, rows)
        cases = np.where(out.any(axis=1), np.asarray(found.case_index, dtype=np.int64), -1)
        return out, cases

    def values(self, states: np.ndarray, scale: float, margin: float, summed: bool = True,
               rows: np.ndarray | None = None) -> np.ndarray:  # fmt: skip
        """Case-seeded values Phi(s, .) at ``states`` of the trials ``rows`` (``case_value_row``):
        shape (n, A). ``R`` is the sum over the projections of each one's nearest case's return
        (``summed``; 0 for a projection no case answers) or the return of the case Eq. 11
        matches. With ``value_threshold`` (``value_reach: nearest``) those queries reach every
        case, so every state has its level; without it (``scope``) they are the retrieval's
        own and a state whose case favours nothing gets 0."""
        masks, found = self._masks(states, rows)
        reach = self.value_threshold
        if summed and self.projections is not None and len(self.projections) > 1:
            total = np.zeros(len(states))
            for row in np.asarray(self.projections, dtype=np.int64):
                near = self._retrieve(states, rows, row[None, :], threshold=reach)
                total += np.where(np.asarray(near.found, dtype=bool), np.asarray(near.expected_return), 0.0)
        else:
            near = found if reach is None else self._retrieve(states, rows, threshold=reach)
            total = np.where(np.asarray(near.found, dtype=bool), np.asarray(near.expected_return, dtype=float), 0.0)
        if reach is None:
            total = np.where(masks.any(axis=1), total, 0.0)
        out = np.zeros((len(states), self.num_actions))
        _case_values(masks, total, float(scale), float(margin), out)
        return out


@dataclass(frozen=True)
class StateRule:
    """Favour ``action`` when ``state[state_index]`` is below (or, ``above=True``, above) ``threshold``."""

    state_index: int
    threshold: float
    action: int
    above: bool = False


@dataclass
class StateRuleHeuristic:
    rules: Sequence[StateRule]
    num_actions: int
    kind: str = "constant"

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(state_index, sign, bound, action) of the rules, as ``rule_mask_row`` reads them."""
        sign = np.array([-1.0 if r.above else 1.0 for r in self.rules])
        return (
            np.array([r.state_index for r in self.rules], dtype=np.int64),
            sign,
            sign * np.array([r.threshold for r in self.rules], dtype=np.float64),
            np.array([r.action for r in self.rules], dtype=np.int64),
        )

    def select(self, states: np.ndarray, rows: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Rules read the state alone: ``rows`` (the trials, ``HeuristicSource.select``) is unused."""
        out = np.zeros((len(states), self.num_actions), dtype=np.bool_)
        _rule_masks(np.ascontiguousarray(states, dtype=np.float64), *self.arrays(), out)
        return out, np.full(len(states), -1, dtype=np.int64)


def mountain_car_3d_velocity_rules() -> list[StateRule]:
    """Eq. 13: favour west when x_dot < 0 and south when y_dot < 0 (state x, x_dot, y, y_dot)."""
    return [StateRule(state_index=1, threshold=0.0, action=1), StateRule(state_index=3, threshold=0.0, action=3)]


def humanoid_lean_rules() -> list[StateRule]:
    """Eq. 15 as Sec. 5.2 words it: favour hip- (action 1) while the body leans forward (torso
    pitch > 0) and hip+ (action 0) while it leans backward (humanoid state ankle, knee, hip,
    torso_pitch, ...: the torso pitch is index 3; actions hip+, hip-, ...)."""
    return [StateRule(state_index=3, threshold=0.0, action=1, above=True), StateRule(3, 0.0, action=0)]


def humanoid_hip_joint_rules() -> list[StateRule]:
    """Eq. 15 read on the hip joint's angle (a variant): favour hip- when the hip angle (index 2)
    is > 0 and hip+ when it is < 0, i.e. drive the hip back to straight."""
    return [StateRule(state_index=2, threshold=0.0, action=1, above=True), StateRule(2, 0.0, action=0)]


HAND_CODED_RULES: dict[str, Callable[[], list[StateRule]]] = {
    "mountain_car_3d_velocity": mountain_car_3d_velocity_rules,
    "humanoid_lean": humanoid_lean_rules,
    "humanoid_hip_joint": humanoid_hip_joint_rules,
}
