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
