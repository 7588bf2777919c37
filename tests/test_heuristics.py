"""Eq. 12 (CB-HARL) and Eq. 13 (HA-SARSA(λ)) heuristic masks, table-driven from the paper and
the authors' learn3D.cpp, through real retrieval (Eq. 11) on a hand-made case base.

learn3D.cpp, per step: d_x = min over cases of |x_c - x| + |xdot_c - xdot|, d_y likewise on
(y, ydot); if d_x <= d_y the x axis is used (ties go to x), the case must satisfy d_x <= 0.10
(inclusive), and the heuristic goes to west if map(west) = the case's action, else to east if
map(east) = it; the y axis gives south/north the same way. A case whose action is 2D neutral
(mapped to by neutral only, which acts on no axis) favours nothing; no case in range favours
nothing. Mapping (Table 1): neutral->neutral, west->left, east->right, south->left, north->right.
"""

from __future__ import annotations

import numpy as np
import pytest

from l3_agent.core.heuristics import (
    CaseHeuristic,
    StateRuleHeuristic,
    humanoid_hip_joint_rules,
    humanoid_lean_rules,
    mountain_car_3d_velocity_rules,
)
from l3_casebase.core import CaseBase, retrieve

LEFT, NEUTRAL, RIGHT = 0, 1, 2  # 2D actions
TARGET = ("neutral", "west", "east", "south", "north")
MAPPING = [NEUTRAL, LEFT, RIGHT, LEFT, RIGHT]
ACTION_AXIS = [-1, 0, 0, 1, 1]
THRESHOLD = 0.125  # exact in binary, so "distance == threshold" is tested exactly

CASES = CaseBase(
    "hand",
    "mountain_car_2d",
    ("x", "x_dot"),
    ("left", "neutral", "right"),
    problems=[[-0.5, 0.0], [0.25, 0.0], [-1.0, 0.0]],
    actions=[LEFT, NEUTRAL, RIGHT],
    expected_returns=[-50.0, -60.0, -70.0],
)

# (what the row shows, state (x, x_dot, y, y_dot), favoured target actions)
TABLE = [
    ("left case on the x axis favours only west", (-0.5, 0.0, 0.6, 0.0), {"west"}),
    ("left case on the y axis favours only south", (0.6, 0.0, -0.5, 0.0), {"south"}),
    ("right case on the x axis favours only east", (-1.0, 0.0, 0.6, 0.0), {"east"}),
    ("right case on the y axis favours only north", (0.6, 0.0, -1.0, 0.0), {"north"}),
    ("neutral case favours nothing", (0.25, 0.0, 0.6, 0.0), set()),
    ("no case within the threshold favours nothing", (0.6, 0.0, 0.6, 0.0), set()),
    ("equal distances on both axes: the x axis wins", (-0.4375, 0.0, -0.9375, 0.0), {"west"}),
    ("the nearer axis wins", (-0.4375, 0.0, -1.0, 0.0), {"north"}),
    ("distance exactly at the threshold matches (inclusive)", (-0.375, 0.0, 0.6, 0.0), {"west"}),
    ("velocity counts in the distance", (-0.5, 0.125, 0.6, 0.0), {"west"}),
    ("just beyond the threshold does not match", (-0.5, 0.126, 0.6, 0.0), set()),
]


@pytest.mark.parametrize(("why", "state", "favoured"), TABLE, ids=[row[0] for row in TABLE])
def test_case_heuristic_mask_eq12(why, state, favoured):
    heuristic = CaseHeuristic(
        retriever=lambda s: retrieve(CASES, s, threshold=THRESHOLD, projections=[[0, 1], [2, 3]]),
        target_to_source=MAPPING,
        action_projection=ACTION_AXIS,
    )
    mask = heuristic.select(np.array([state]))[0]
    assert {TARGET[a] for a in np.flatnonzero(mask[0])} == favoured, why


def test_case_heuristic_mask_is_row_wise_over_a_batch():
    heuristic = CaseHeuristic(
        retriever=lambda s: retrieve(CASES, s, threshold=THRESHOLD, projections=[[0, 1], [2, 3]]),
        target_to_source=MAPPING,
        action_projection=ACTION_AXIS,
    )
    mask = heuristic.select(np.array([row[1] for row in TABLE]))[0]
    assert [{TARGET[a] for a in np.flatnonzero(m)} for m in mask] == [row[2] for row in TABLE]


def test_case_seeded_values_by_hand():
    """case_value_row: the favoured action at scale x R, the others margin below, 0 where nothing
    is favoured (scale 2, margin 0.5; the returns of CASES: -50, -60, -70). R sums the nearest
    case of each projection (``summed``) or is the matched case's."""
    projections = [[0, 1], [2, 3]]
    heuristic = CaseHeuristic(
        retriever=lambda s, p=projections: retrieve(CASES, s, threshold=THRESHOLD, projections=p),
        target_to_source=MAPPING,
        action_projection=ACTION_AXIS,
        projections=np.array(projections),
    )
    states = np.array([(-0.5, 0.0, 0.6, 0.0), (0.6, 0.0, -1.0, 0.0), (0.25, 0.0, 0.6, 0.0), (0.6, 0.0, 0.6, 0.0),
                       (-0.5, 0.0, -1.0, 0.0)])  # fmt: skip
    expected = [
        [-100.5, -100.0, -100.5, -100.5, -100.5],  # the left case (-50) on x, none near on y: west
        [-140.5, -140.5, -140.5, -140.5, -140.0],  # the right case (-70) on y, none on x: north
        [0.0] * 5,  # the neutral case (-60) favours nothing
        [0.0] * 5,  # no case within the threshold
        [-240.5, -240.0, -240.5, -240.5, -240.5],  # left on x (ties: x first) and right on y: -50 - 70
    ]
    assert heuristic.values(states, scale=2.0, margin=0.5).tolist() == expected
    expected[4] = [-100.5, -100.0, -100.5, -100.5, -100.5]  # the matched case alone
    assert heuristic.values(states, scale=2.0, margin=0.5, summed=False).tolist() == expected


# Eq. 13: favour west when x_dot < 0 and south when y_dot < 0 (strictly below zero)
RULES = [
    ((0.0, -0.01, 0.0, 0.01), {"west"}),
    ((0.0, 0.01, 0.0, -0.01), {"south"}),
    ((0.0, -0.01, 0.0, -0.01), {"west", "south"}),
    ((0.0, 0.0, 0.0, 0.0), set()),
]


@pytest.mark.parametrize(("state", "favoured"), RULES)
def test_hand_coded_rule_mask_eq13(state, favoured):
    heuristic = StateRuleHeuristic(mountain_car_3d_velocity_rules(), num_actions=5)
    mask = heuristic.select(np.array([state]))[0]
    assert {TARGET[a] for a in np.flatnonzero(mask[0])} == favoured


HUMANOID_ACTIONS = ("hip+", "hip-", "knee+", "knee-", "ankle+", "ankle-", "none")
# Eq. 15 from Sec. 5.2's words, state (ankle, knee, hip, torso_pitch, torso_pitch_rate):
# "if the Nao is leaning forward, move the HIP angle -0.5 deg, if it is leaning backward, +0.5 deg"
LEAN_RULES = [
    ((0.1, -0.2, -0.05, 0.1, 0.0), {"hip-"}),  # leaning forward, whatever the hip's own angle
    ((-0.1, 0.0, 0.05, -0.1, 0.0), {"hip+"}),  # leaning backward
    ((0.1, -0.2, 0.1, 0.0, 0.0), set()),  # upright: no rule fires
    ((0.3, 0.0, 0.0, 1e-9, 0.0), {"hip-"}),
]
# the variant: Eq. 15's "HipPitch" read as the hip joint's angle (index 2)
HIP_JOINT_RULES = [
    ((0.1, -0.2, -0.05, 0.1, 0.0), {"hip+"}),
    ((-0.1, 0.0, 0.05, -0.1, 0.0), {"hip-"}),
    ((0.1, -0.2, 0.0, 0.2, 0.0), set()),
    ((-0.3, 0.0, 1e-9, 0.2, 0.0), {"hip-"}),
]


@pytest.mark.parametrize(
    ("rules", "state", "favoured"),
    [(humanoid_lean_rules, *row) for row in LEAN_RULES] + [(humanoid_hip_joint_rules, *row) for row in HIP_JOINT_RULES],
)
def test_hand_coded_rule_mask_eq15(rules, state, favoured):
    heuristic = StateRuleHeuristic(rules(), num_actions=7, kind="advantage")
    mask = heuristic.select(np.array([state]))[0]
    assert {HUMANOID_ACTIONS[a] for a in np.flatnonzero(mask[0])} == favoured
