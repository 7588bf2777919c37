"""Case retrieval by similarity (paper Eqs. 8, 11, 14), batched over problems.

A problem (target state) is read in case space through ``P`` projections (rows of index
vectors into the problem): Eq. 11 reads a 3D mountain-car state ``(x, x_dot, y, y_dot)`` as
``(x, x_dot)`` and as ``(y, y_dot)``. For each problem the best case over all projections is
retrieved (first projection on ties) and accepted when its score passes the threshold.

* ``manhattan`` (Eq. 8 with ``dist = |a - b|``; Eq. 11): score = sum |c_i - p_i|, a distance;
  accepted when ``<= threshold`` (authors' code: 0.10).
* ``euclidean``: score = sqrt(sum (c_i - p_i)^2), accepted when ``<= threshold``.
* ``gaussian`` (Eq. 14): score = exp(-sum ((c_i - p_i) / tau_i)^2), a similarity in (0, 1],
  set to 0 when any |c_i - p_i| exceeds the case's scope radius tau_i; accepted when
  ``>= threshold`` and > 0.
"""

from __future__ import annotations

import numpy as np

from l3_casebase.core.case_base import CaseBase

SIMILARITIES = ("manhattan", "euclidean", "gaussian")
_CHUNK = 4096  # problems per block, bounds the (block, cases, width) temporary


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


def _scores(cases: np.ndarray, scopes: np.ndarray, points: np.ndarray, similarity: str) -> np.ndarray:
    diff = cases[None, :, :] - points[:, None, :]
    if similarity == "manhattan":
        return np.abs(diff).sum(axis=2)
    if similarity == "euclidean":
        return np.sqrt((diff * diff).sum(axis=2))
    scaled = diff / scopes[None, :, :]
    sim = np.exp(-(scaled * scaled).sum(axis=2))
    sim[(np.abs(diff) > scopes[None, :, :]).any(axis=2)] = 0.0
    return sim


def retrieve(
    case_base: CaseBase,
    problems: np.ndarray,
    *,
    similarity: str = "manhattan",
    threshold: float = 0.10,
    projections: np.ndarray | None = None,
) -> Retrieval:
    """Most similar case for each row of ``problems`` (N, D)."""
    if similarity not in SIMILARITIES:
        raise ValueError(f"unknown similarity {similarity!r}; expected one of {SIMILARITIES}")
    if not np.isfinite(threshold):
        raise ValueError("threshold must be finite")
    if len(case_base) == 0:
        raise ValueError(f"case base {case_base.name!r} is empty")
    problems = np.asarray(problems, dtype=np.float64)
    d = case_base.dimension
    if problems.ndim != 2:
        raise ValueError(f"problems must be a 2-D array (N, D), got shape {problems.shape}")
    if projections is None:
        if problems.shape[1] != d:
            raise ValueError(f"problems have {problems.shape[1]} attributes, the case base {d}; give projections")
        projections = np.arange(d)[None, :]
    projections = np.asarray(projections, dtype=np.int64)
    if projections.ndim != 2 or projections.shape[1] != d:
        raise ValueError(f"each projection must pick {d} problem attributes (the case dimension)")
    if projections.size and (projections.min() < 0 or projections.max() >= problems.shape[1]):
        raise ValueError(f"projection indices must lie in 0..{problems.shape[1] - 1}")
    if not np.isfinite(problems).all():
        raise ValueError("problems contain NaN or infinity")
    higher_is_better = similarity == "gaussian"
    n = len(problems)
    best_score = np.full(n, -np.inf if higher_is_better else np.inf)
    best_case = np.zeros(n, dtype=np.int64)
    best_proj = np.zeros(n, dtype=np.int64)
    for start in range(0, n, _CHUNK):
        block = slice(start, start + _CHUNK)
        for p, cols in enumerate(projections):
            scores = _scores(case_base.problems, case_base.scopes, problems[block][:, cols], similarity)
            pick = scores.argmax(axis=1) if higher_is_better else scores.argmin(axis=1)
            value = scores[np.arange(len(pick)), pick]
            better = value > best_score[block] if higher_is_better else value < best_score[block]
            best_score[block] = np.where(better, value, best_score[block])
            best_case[block] = np.where(better, pick, best_case[block])
            best_proj[block] = np.where(better, p, best_proj[block])
    found = (best_score >= threshold) & (best_score > 0) if higher_is_better else best_score <= threshold
    case_index = np.where(found, best_case, -1)
    return Retrieval(
        found=found,
        case_index=case_index,
        action=np.where(found, case_base.actions[best_case], -1),
        expected_return=np.where(found, case_base.expected_returns[best_case], np.nan),
        score=best_score,
        projection_index=best_proj,
    )
