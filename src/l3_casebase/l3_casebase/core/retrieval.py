"""Case retrieval by similarity (paper Eqs. 8, 11, 14), batched over problems.

A problem (target state) is read in case space through ``P`` projections (rows of index
vectors into the problem): Eq. 11 reads a 3D mountain-car state ``(x, x_dot, y, y_dot)`` as
``(x, x_dot)`` and as ``(y, y_dot)``. For each problem the best case over all projections is
retrieved (first projection on ties, then the lowest case index) among the cases that pass
the threshold; the search is exact and runs on the case base's k-d tree or, for small case
bases, its candidate grid (``index.py``).

* ``manhattan`` (Eq. 8 with ``dist = |a - b|``; Eq. 11): score = sum |c_i - p_i|, a distance;
  accepted when ``<= threshold`` (authors' code: 0.10).
* ``euclidean``: score = sqrt(sum (c_i - p_i)^2), accepted when ``<= threshold``.
* ``gaussian`` (Eq. 14): score = exp(-sum ((c_i - p_i) / tau_i)^2), a similarity in (0, 1],
  0 when any |c_i - p_i| exceeds the case's scope radius tau_i; accepted when
  ``>= threshold`` and > 0.

A problem no case passes for gets ``found = False``, case and projection -1, and the score of
"nothing": ``inf`` for the distances, 0 for ``gaussian``.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from l3_casebase.core.case_base import CaseBase
from l3_casebase.core.index import METRICS, query_many

SIMILARITIES = tuple(METRICS)


class Retrieval:
    """Per problem: found, case_index (-1), action (-1), expected_return, score, projection."""

    __slots__ = ("action", "case_index", "expected_return", "found", "projection_index", "score")

    def __init__(self, found, case_index, action, expected_return, score, projection_index):
        self.found = found
        self.case_index = case_index
        self.action = action
        self.expected_return = expected_return
        self.score = score
        self.projection_index = projection_index


@njit(cache=True)
def _read_cases(case, cost, gaussian, actions, returns, found, action, expected_return, score):
    """Per problem, from the index's best case and its cost: found, the case's action and
    expected return (-1 and NaN when none passed) and the score (a gaussian cost is the negated
    similarity; nothing scores 0 there, inf for the distances)."""
    for i in range(case.shape[0]):
        c = case[i]
        found[i] = c >= 0
        action[i] = actions[c] if c >= 0 else -1
        expected_return[i] = returns[c] if c >= 0 else np.nan
        score[i] = (-cost[i] if c >= 0 else 0.0) if gaussian else cost[i]


def check_query(case_base: CaseBase, problems, similarity: str, threshold: float, projections) -> tuple:
    """Validated (problems, projections) as float64 (N, D) and int64 (P, d); ValueError else."""
    if similarity not in SIMILARITIES:
        raise ValueError(f"unknown similarity {similarity!r}; expected one of {SIMILARITIES}")
    if not np.isfinite(threshold):
        raise ValueError("threshold must be finite")
    if len(case_base) == 0:
        raise ValueError(f"case base {case_base.name!r} is empty")
    problems = np.ascontiguousarray(problems, dtype=np.float64)
    d = case_base.dimension
    if problems.ndim != 2:
        raise ValueError(f"problems must be a 2-D array (N, D), got shape {problems.shape}")
    if projections is None:
        if problems.shape[1] != d:
            raise ValueError(f"problems have {problems.shape[1]} attributes, the case base {d}; give projections")
        projections = np.arange(d)[None, :]
    projections = np.ascontiguousarray(projections, dtype=np.int64)
    if projections.ndim != 2 or projections.shape[1] != d:
        raise ValueError(f"each projection must pick {d} problem attributes (the case dimension)")
    if projections.size and (projections.min() < 0 or projections.max() >= problems.shape[1]):
        raise ValueError(f"projection indices must lie in 0..{problems.shape[1] - 1}")
    if not np.isfinite(problems).all():
        raise ValueError("problems contain NaN or infinity")
    return problems, projections


def retrieve(
    case_base: CaseBase,
    problems: np.ndarray,
    *,
    similarity: str = "manhattan",
    threshold: float = 0.10,
    projections: np.ndarray | None = None,
) -> Retrieval:
    """Most similar case for each row of ``problems`` (N, D)."""
    problems, projections = check_query(case_base, problems, similarity, threshold, projections)
    n = len(problems)
    case = np.empty(n, dtype=np.int64)
    cost = np.empty(n)
    proj = np.empty(n, dtype=np.int64)
    metric = METRICS[similarity]
    tree, grid = case_base.tree(), case_base.grid(similarity)
    query_many(tree, grid, problems, projections, metric, float(threshold), case, cost, proj)
    found = np.empty(n, dtype=np.bool_)
    action = np.empty(n, dtype=np.int64)
    expected_return = np.empty(n)
    score = np.empty(n)
    _read_cases(case, cost, metric == METRICS["gaussian"], case_base.actions, case_base.expected_returns, found,
                action, expected_return, score)  # fmt: skip
    return Retrieval(found, case, action, expected_return, score, proj)


def compile_retrieval() -> None:
    """Compile every kernel a retrieval runs (the index's build, grid and search, and
    ``_read_cases``), or load them from numba's cache, by retrieving from a two-case base with
    each similarity. A case-base node calls it before it offers its services: its first query
    is then answered as fast as the next, not after the compile (about 12 s here without the
    cache, 0.5 s from it), which outlasts a learner's query timeout."""
    problems = np.array([[0.0, 0.0], [1.0, 1.0]])
    cb = CaseBase("warm-up", "", ("a", "b"), ("l", "r"), problems, np.array([0, 1]), np.zeros(2))
    for similarity in SIMILARITIES:
        retrieve(cb, problems, similarity=similarity, threshold=0.5 if similarity == "gaussian" else 1.0)
