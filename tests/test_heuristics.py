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


SEEDED_STATES = np.array([(-0.5, 0.0, 0.6, 0.0), (0.6, 0.0, -1.0, 0.0), (0.25, 0.0, 0.6, 0.0), (0.6, 0.0, 0.6, 0.0),
                          (-0.5, 0.0, -1.0, 0.0)])  # fmt: skip


def seeded(reach: float | None) -> CaseHeuristic:
    projections = [[0, 1], [2, 3]]
    return CaseHeuristic(
        retriever=lambda s, p=projections, threshold=THRESHOLD: retrieve(CASES, s, threshold=threshold, projections=p),
        target_to_source=MAPPING,
        action_projection=ACTION_AXIS,
        projections=np.array(projections),
        value_threshold=reach,
    )


def test_case_seeded_values_by_hand():
    """value_reach scope, case_value_row: the favoured action at scale x R, the others margin
    below, 0 where nothing is favoured (scale 2, margin 0.5; the returns of CASES: -50, -60,
    -70). R sums the nearest case of each projection within the threshold (``summed``) or is
    the matched case's."""
    expected = [
        [-100.5, -100.0, -100.5, -100.5, -100.5],  # the left case (-50) on x, none near on y: west
        [-140.5, -140.5, -140.5, -140.5, -140.0],  # the right case (-70) on y, none on x: north
        [0.0] * 5,  # the neutral case (-60) favours nothing
        [0.0] * 5,  # no case within the threshold
        [-240.5, -240.0, -240.5, -240.5, -240.5],  # left on x (ties: x first) and right on y: -50 - 70
    ]
    assert seeded(None).values(SEEDED_STATES, scale=2.0, margin=0.5).tolist() == expected
    expected[4] = [-100.5, -100.0, -100.5, -100.5, -100.5]  # the matched case alone
    assert seeded(None).values(SEEDED_STATES, scale=2.0, margin=0.5, summed=False).tolist() == expected


def test_case_seeded_values_reach_the_nearest_case_by_hand():
    """value_reach nearest: the same favoured actions (Eq. 12 keeps its threshold), but R reads
    every projection's nearest case however far, and a state favouring nothing gets scale x R
    for every action. Manhattan distances from (0.6, 0): left case 1.1, neutral 0.35, right 1.6."""
    expected = [
        [-220.5, -220.0, -220.5, -220.5, -220.5],  # left on x (-50), nearest on y the neutral (-60)
        [-260.5, -260.5, -260.5, -260.5, -260.0],  # nearest on x the neutral (-60), right on y (-70): north
        [-240.0] * 5,  # the neutral case on x (d 0) and on y (d 0.35): -120, nothing favoured
        [-240.0] * 5,  # no case within the threshold: the neutral one nearest on both axes
        [-240.5, -240.0, -240.5, -240.5, -240.5],  # left on x and right on y, as within the threshold
    ]
    heuristic = seeded(np.finfo(float).max)
    assert heuristic.values(SEEDED_STATES, scale=2.0, margin=0.5).tolist() == expected
    matched = [
        [-100.5, -100.0, -100.5, -100.5, -100.5],  # Eq. 11's match: the left case at distance 0
        [-140.5, -140.5, -140.5, -140.5, -140.0],  # the right case at 0 on y
        [-120.0] * 5,  # the neutral case at 0
        [-120.0] * 5,  # the neutral case at 0.35 on both axes (x first)
        [-100.5, -100.0, -100.5, -100.5, -100.5],  # the left case (x first on the tie at 0)
    ]
    assert heuristic.values(SEEDED_STATES, scale=2.0, margin=0.5, summed=False).tolist() == matched
    far = np.array([(40.0, 0.0, 40.0, 0.0)])  # far beyond every case: the right-most, the neutral one
    assert heuristic.values(far, scale=1.0, margin=0.5).tolist() == [[-120.0] * 5]


def test_every_case_threshold_reaches_any_distance_and_the_whole_gaussian_scope():
    """l3_common.retrieval.every_case_threshold: a distance query answers however far; a
    Gaussian query (Eq. 14, radius 0.5 per attribute) answers wherever a case's scope holds the
    problem, at any similarity above 0 (gap 0.45: exp(-0.81) = 0.44, below the 0.5 a job would
    ask), and nothing beyond every scope (gap 0.55)."""
    from l3_common.retrieval import every_case_threshold

    far = np.array([[1e6, 0.0]])
    for similarity in ("manhattan", "euclidean"):
        found = retrieve(CASES, far, similarity=similarity, threshold=every_case_threshold(similarity))
        assert found.found.tolist() == [True] and found.case_index.tolist() == [1]  # the neutral case, right-most
    scoped = CaseBase("scoped", "mountain_car_2d", ("x", "x_dot"), ("left", "neutral", "right"),
                      problems=CASES.problems, actions=CASES.actions, expected_returns=CASES.expected_returns,
                      scopes=np.full((3, 2), 0.5))  # fmt: skip
    reach = every_case_threshold("gaussian")
    inside, beyond = np.array([[0.25 + 0.45, 0.0]]), np.array([[0.25 + 0.55, 0.0]])
    assert retrieve(scoped, inside, similarity="gaussian", threshold=0.5).found.tolist() == [False]
    found = retrieve(scoped, inside, similarity="gaussian", threshold=reach)
    assert found.case_index.tolist() == [1] and found.score[0] == pytest.approx(np.exp(-0.81), rel=1e-12)
    assert retrieve(scoped, beyond, similarity="gaussian", threshold=reach).found.tolist() == [False]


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
