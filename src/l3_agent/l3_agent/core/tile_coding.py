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
from typing import NamedTuple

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
        if self.memory_size * (len(self.tile_widths) + 1) >= 2**32:
            raise ValueError(f"memory_size must stay below 2**32 / {len(self.tile_widths) + 1} (uint32 tile sums)")

    @property
    def order(self) -> np.ndarray:
        n = len(self.tile_widths)
        return np.asarray(self.input_order if self.input_order is not None else range(n), dtype=np.int64)

    def hash_table(self) -> np.ndarray:
        rng = np.random.default_rng(self.hash_seed)
        return rng.integers(0, 2**32, HASH_TABLE_SIZE, dtype=np.int64)


class Coder(NamedTuple):
    """A ``TileCoderSpec`` as the kernels read it: every hash term that does not depend on the
    state is looked up once here (``make_coder``)."""

    order: np.ndarray  # (d,) state variable tiled as dimension i
    scales: np.ndarray  # (d,) num_tilings / tile width, by state variable
    offsets: np.ndarray  # (num_tilings, d) j (1 + 2 i) mod num_tilings
    table_mod: np.ndarray  # (2048,) R mod memory_size
    tiling_terms: np.ndarray  # (num_tilings,) R[(j + 449 d) mod 2048] mod memory_size
    action_terms: np.ndarray  # (num_actions,) R[(a + 449 (d + 1)) mod 2048] mod memory_size
    num_tilings: int
    memory_size: int


def make_coder(spec: TileCoderSpec) -> Coder:
    """Precompute the state-independent parts of the module docstring's hash."""
    n, d, m = spec.num_tilings, len(spec.tile_widths), spec.memory_size
    table = spec.hash_table()
    offsets = (np.arange(n)[:, None] * (1 + 2 * np.arange(d))[None, :]) % n
    return Coder(
        order=spec.order,
        scales=n / np.asarray(spec.tile_widths, dtype=np.float64),
        offsets=offsets.astype(np.int64),
        table_mod=table % m,
        tiling_terms=table[(np.arange(n) + HASH_STRIDE * d) % HASH_TABLE_SIZE] % m,
        action_terms=table[(np.arange(spec.num_actions) + HASH_STRIDE * (d + 1)) % HASH_TABLE_SIZE] % m,
        num_tilings=n,
        memory_size=m,
    )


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
def active_tiles(state, coder, out):
    """Fill ``out[a, j]`` with the memory index of tiling ``j``'s tile for action ``a``.

    Same indices as the module docstring's formula, rearranged so the loops hold no division and
    no allocation: ``q - (q - b) mod n = q - (r - b (+ n if r < b))`` with ``r = q mod n``, and the
    sum of the hash terms is taken modulo ``M`` term by term (each term is stored mod ``M``; the
    running sum stays below ``(d + 1) M``, inside uint32 for any memory below 2**32 / (d + 1)).
    """
    n, m = coder.num_tilings, coder.memory_size
    inv_n, inv_m = 1.0 / n, 1.0 / m
    num_actions = out.shape[0]
    terms = out[0]  # row 0 accumulates each tiling's sum; it is rewritten last
    for j in range(n):
        terms[j] = coder.tiling_terms[j]
    for i in range(state.shape[0]):
        k = coder.order[i]
        q = np.int64(np.floor(state[k] * coder.scales[k]))
        r = _mod(q, n, inv_n)
        base = q + HASH_STRIDE * i
        for j in range(n):
            offset = r - coder.offsets[j, i]
            if offset < 0:
                offset += n
            terms[j] += coder.table_mod[(base - offset) & _HASH_MASK]  # & is floor mod for 2**k
    for j in range(n):
        partial = _mod(np.int64(terms[j]), m, inv_m)
        for a in range(num_actions - 1, -1, -1):
            index = partial + coder.action_terms[a]
            out[a, j] = index - m if index >= m else index


def features(spec: TileCoderSpec, states: np.ndarray) -> np.ndarray:
    """Active tiles for each state and action: shape (len(states), num_actions, num_tilings)."""
    states = np.atleast_2d(np.asarray(states, dtype=np.float64))
    out = np.empty((len(states), spec.num_actions, spec.num_tilings), dtype=np.int64)
    coder = make_coder(spec)
    for k, s in enumerate(states):
        active_tiles(s, coder, out[k])
    return out
