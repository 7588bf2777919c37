"""Heuristic functions H for HARL action choice (paper Eqs. 4, 12, 13, 15).

A heuristic source turns a batch of states into a boolean mask of favoured actions; its
``kind`` tells the learner how to value them (see ``l3_agent.core.td``):

* ``CaseHeuristic`` -- CB-HARL / L3 (Eq. 12): the retrieved case's source action ``a_c``
  favours the target actions ``a`` with ``map(a) = a_c``; with Eq. 11's two projections only
  the actions acting on the matched projection qualify, and only the first of them (the
  authors' learn3D: west before east, south before north). A case whose source action is
  mapped to by no qualifying action gives no heuristic.
* ``StateRuleHeuristic`` -- hand-coded HA-SARSA(lambda) rules such as Eq. 13 ("if x_dot < 0
  favour west; if y_dot < 0 favour south"), of kind ``constant``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numba import njit


class Retrieval(Protocol):
    """What a batched case query returns (l3_casebase.core.Retrieval or a service reply)."""

    found: np.ndarray  # (n,) bool
    action: np.ndarray  # (n,) source action, -1 when not found
    projection_index: np.ndarray  # (n,) projection that matched


Retriever = Callable[[np.ndarray], Retrieval]


class HeuristicSource(Protocol):
    kind: str
    num_actions: int

    def mask(self, states: np.ndarray) -> np.ndarray: ...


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
def rule_mask_row(state, state_index, below, action, out):
    """Eq. 13 for one state: ``out[action[k]]`` when ``state[state_index[k]] < below[k]``."""
    out.fill(False)
    for k in range(state_index.shape[0]):
        if state[state_index[k]] < below[k]:
            out[action[k]] = True


@njit(cache=True)
def _case_masks(found, source_action, projection, target_to_source, action_projection, out):
    for i in range(out.shape[0]):
        case_mask_row(found[i], source_action[i], projection[i], target_to_source, action_projection, out[i])


@njit(cache=True)
def _rule_masks(states, state_index, below, action, out):
    for i in range(out.shape[0]):
        rule_mask_row(states[i], state_index, below, action, out[i])


@dataclass
class CaseHeuristic:
    """Eq. 12 from retrieved cases; ``retriever`` is in-process or a casebase service client."""

    retriever: Retriever
    target_to_source: np.ndarray  # (A_target,) source action index per target action
    action_projection: np.ndarray | None = None  # (A_target,) projection an action acts on, -1 none
    kind: str = "advantage"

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

    def mask(self, states: np.ndarray) -> np.ndarray:
        found = self.retriever(states)
        out = np.zeros((len(states), self.num_actions), dtype=np.bool_)
        _case_masks(
            np.asarray(found.found, dtype=np.bool_),
            np.asarray(found.action, dtype=np.int64),
            np.asarray(found.projection_index, dtype=np.int64),
            self.target_to_source,
            self.projection_table,
            out,
        )
        return out


@dataclass(frozen=True)
class StateRule:
    state_index: int
    below: float  # the rule fires when state[state_index] < below
    action: int


@dataclass
class StateRuleHeuristic:
    rules: Sequence[StateRule]
    num_actions: int
    kind: str = "constant"

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(state_index, below, action) of the rules, as ``rule_mask_row`` reads them."""
        return (
            np.array([r.state_index for r in self.rules], dtype=np.int64),
            np.array([r.below for r in self.rules], dtype=np.float64),
            np.array([r.action for r in self.rules], dtype=np.int64),
        )

    def mask(self, states: np.ndarray) -> np.ndarray:
        out = np.zeros((len(states), self.num_actions), dtype=np.bool_)
        _rule_masks(np.ascontiguousarray(states, dtype=np.float64), *self.arrays(), out)
        return out


def mountain_car_3d_velocity_rules() -> list[StateRule]:
    """Eq. 13: favour west when x_dot < 0 and south when y_dot < 0 (state x, x_dot, y, y_dot)."""
    return [StateRule(state_index=1, below=0.0, action=1), StateRule(state_index=3, below=0.0, action=3)]


HAND_CODED_RULES: dict[str, Callable[[], list[StateRule]]] = {
    "mountain_car_3d_velocity": mountain_car_3d_velocity_rules,
}
