"""Conversions between flat message arrays and numpy (pure functions, checked)."""

from __future__ import annotations

import array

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


def flat(values) -> array.array:
    """A float64 message field (``array.array('d')``: rclpy's setters take it without a
    per-element check, which for lists costs more than the DDS round trip)."""
    return array.array("d", np.ascontiguousarray(values, dtype=np.float64).tobytes())


def int32s(values) -> array.array:
    """An int32 message field, as ``flat``."""
    return array.array("i", np.ascontiguousarray(values, dtype=np.int32).tobytes())
