"""CMAC tile coding after Sutton's ``tiles.C`` (hashed memory, one tile set per action).

Inputs are first divided by per-variable tile widths (MC: position 1.7/8, velocity 0.14/8), so
one unit is one tile. With ``n`` tilings the scaled input is quantised to ``q_i = floor(v_i n)``
and tiling ``j`` is displaced by ``j (1 + 2 i) / n`` of a tile in dimension ``i`` (Sutton's
deterministic asymmetric offsets). The coordinates (tile indices, tiling ``j``, action ``a``)
are hashed as ``sum_k R[(c_k + 449 k) mod 2048] mod memory_size`` with ``R`` a table of 2048
random 32-bit integers (drawn here from ``hash_seed``; Sutton's comes from C ``rand()``).
Q(s, a) is the sum of the ``n`` weights of the active tiles (binary features, linear).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

HASH_TABLE_SIZE = 2048
HASH_STRIDE = 449
_HASH_MASK = HASH_TABLE_SIZE - 1  # HASH_TABLE_SIZE is a power of two


@dataclass(frozen=True)
class TileCoderSpec:
    num_tilings: int
    memory_size: int
    tile_widths: tuple[float, ...]  # one per state variable (units of that variable)
    num_actions: int
    hash_seed: int = 0
    # order in which state variables enter the tiler (offsets j(1+2i)/n depend on position i);
    # MC3D authors' code tiles (x, y, x_dot, y_dot), i.e. (0, 2, 1, 3) of our state order
    input_order: tuple[int, ...] | None = None

    def __post_init__(self) -> None:
        if self.num_tilings < 1 or self.memory_size < 1 or self.num_actions < 1:
            raise ValueError("num_tilings, memory_size and num_actions must be >= 1")
        if any(w <= 0 for w in self.tile_widths):
            raise ValueError("tile widths must be positive")
        if self.input_order is not None and sorted(self.input_order) != list(range(len(self.tile_widths))):
            raise ValueError(f"input_order must permute 0..{len(self.tile_widths) - 1}")

    @property
    def order(self) -> np.ndarray:
        n = len(self.tile_widths)
        return np.asarray(self.input_order if self.input_order is not None else range(n), dtype=np.int64)

    def hash_table(self) -> np.ndarray:
        rng = np.random.default_rng(self.hash_seed)
        return rng.integers(0, 2**32, HASH_TABLE_SIZE, dtype=np.int64)

    def inverse_widths(self) -> np.ndarray:
        return 1.0 / np.asarray(self.tile_widths, dtype=np.float64)


@njit(cache=True, inline="always")
def _mod(x, m, inv_m):
    """Floor modulo ``x mod m`` for |x| < 2**52 via a float reciprocal (integer division is slow)."""
    r = x - np.int64(np.floor(x * inv_m)) * m
    if r < 0:
        r += m
    elif r >= m:
        r -= m
    return r


@njit(cache=True, inline="always")
def active_tiles(state, order, inv_widths, num_tilings, memory_size, num_actions, table, out):
    """Fill ``out[a, j]`` with the memory index of tiling ``j``'s tile for action ``a``.

    ``order[i]`` is the state variable tiled as dimension ``i``. Integer identities keep the
    divisions out of the loops (same indices as the formula in the module docstring):
    ``(q - b) mod n = r - b (+ n if r < b)`` with ``r = q mod n`` and ``b = j (1 + 2 i) mod n``
    advanced by ``1 + 2 i`` per tiling; ``(p + t_a) mod M = (p mod M + t_a mod M) mod M``.
    """
    d = state.shape[0]
    scratch = np.empty(3 * d + num_actions, dtype=np.int64)
    q, r, b, t = scratch[:d], scratch[d : 2 * d], scratch[2 * d : 3 * d], scratch[3 * d :]
    n = num_tilings
    inv_n, inv_m = 1.0 / n, 1.0 / memory_size
    for i in range(d):
        k = order[i]
        q[i] = np.int64(np.floor(state[k] * inv_widths[k] * n))
        r[i] = _mod(q[i], n, inv_n)
        b[i] = 0
    for a in range(num_actions):
        t[a] = _mod(table[(a + HASH_STRIDE * (d + 1)) & _HASH_MASK], memory_size, inv_m)
    for j in range(n):
        partial = np.int64(0)
        for i in range(d):
            offset = r[i] - b[i]
            if offset < 0:
                offset += n
            partial += table[(q[i] - offset + HASH_STRIDE * i) & _HASH_MASK]  # & is floor mod for 2**k
            b[i] += 1 + 2 * i
            while b[i] >= n:
                b[i] -= n
        partial = _mod(partial + table[(j + HASH_STRIDE * d) & _HASH_MASK], memory_size, inv_m)
        for a in range(num_actions):
            index = partial + t[a]
            out[a, j] = index - memory_size if index >= memory_size else index


def features(spec: TileCoderSpec, states: np.ndarray) -> np.ndarray:
    """Active tiles for each state and action: shape (len(states), num_actions, num_tilings)."""
    states = np.atleast_2d(np.asarray(states, dtype=np.float64))
    out = np.empty((len(states), spec.num_actions, spec.num_tilings), dtype=np.int64)
    table, inv, order = spec.hash_table(), spec.inverse_widths(), spec.order
    for k, s in enumerate(states):
        active_tiles(s, order, inv, spec.num_tilings, spec.memory_size, spec.num_actions, table, out[k])
    return out
