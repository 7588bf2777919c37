"""Conversions between flat message arrays and numpy (pure functions, checked)."""

from __future__ import annotations

import numpy as np


def rows(values, width: int, name: str, *, count: int | None = None) -> np.ndarray:
    """A flat sequence as a (N, width) float64 array; errors name the field."""
    arr = np.asarray(values, dtype=np.float64)
    if width < 1:
        raise ValueError(f"{name}: row width must be >= 1, got {width}")
    if arr.size % width:
        raise ValueError(f"{name}: {arr.size} values do not split into rows of {width}")
    out = arr.reshape(-1, width)
    if count is not None and len(out) != count:
        raise ValueError(f"{name}: expected {count} rows of {width}, got {len(out)}")
    if not np.isfinite(out).all():
        raise ValueError(f"{name}: contains NaN or infinity")
    return out


def flat(array) -> list[float]:
    return np.asarray(array, dtype=np.float64).ravel().tolist()


def int_list(array) -> list[int]:
    return [int(v) for v in np.asarray(array).ravel()]
