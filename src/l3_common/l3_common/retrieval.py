"""The answer to a batched case query as arrays (numpy only: pure cores and nodes alike)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class RetrievalArrays:
    """Per problem: found, the case (-1: none), its source action (-1), its expected return,
    the score and the projection that matched."""

    found: np.ndarray
    case_index: np.ndarray
    action: np.ndarray
    expected_return: np.ndarray
    score: np.ndarray
    projection_index: np.ndarray


def every_case_threshold(similarity: str) -> float:
    """The query threshold at which every case passes, so that each problem gets its nearest
    case however far it is (the case-seeded values' ``value_reach: nearest``): the largest
    float as a distance (manhattan, euclidean); 0 as a similarity (gaussian, Eq. 14: any case
    whose scope radii hold the problem answers; beyond every case's scope nothing does)."""
    return 0.0 if similarity == "gaussian" else float(np.finfo(np.float64).max)
