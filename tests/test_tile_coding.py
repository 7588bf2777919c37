"""CMAC tile coding against an independent transcription of Sutton's GetTiles."""

from __future__ import annotations

import math

import numpy as np

from l3_agent.core.tile_coding import TileCoderSpec, features


def reference_tiles(spec: TileCoderSpec, state, action):
    table = spec.hash_table()
    n, order = spec.num_tilings, list(spec.order)
    q = [math.floor(state[k] / spec.tile_widths[k] * n) for k in order]
    out = []
    for j in range(n):
        coords = []
        for i, qi in enumerate(q):
            base = j * (1 + 2 * i)
            if qi >= base:  # Sutton's two branches, kept literally
                coords.append(qi - ((qi - base) % n))
            else:
                coords.append(qi + 1 + ((base - qi - 1) % n) - n)
        coords += [j, action]
        out.append(sum(int(table[(c + 449 * k) % 2048]) for k, c in enumerate(coords)) % spec.memory_size)
    return out


def test_matches_reference_in_2d_and_3d():
    rng = np.random.default_rng(0)
    for spec, low, high in (
        (TileCoderSpec(10, 10000, (0.2125, 0.0175), 3), [-1.2, -0.07], [0.6, 0.07]),
        (
            TileCoderSpec(16, 102400, (0.2125, 0.0175, 0.2125, 0.0175), 5, input_order=(0, 2, 1, 3)),
            [-1.2, -0.07, -1.2, -0.07],
            [0.6, 0.07, 0.6, 0.07],
        ),
    ):
        states = rng.uniform(low, high, (50, len(low)))
        got = features(spec, states)
        for s, f in zip(states, got, strict=True):
            for a in range(spec.num_actions):
                assert f[a].tolist() == reference_tiles(spec, s, a)


def test_nearby_states_share_tiles_far_ones_do_not():
    spec = TileCoderSpec(10, 10000, (0.2125, 0.0175), 3)
    f = features(spec, np.array([[-0.5, 0.0], [-0.49, 0.0], [0.4, 0.05]]))
    shared_near = len(set(f[0, 1]) & set(f[1, 1]))
    shared_far = len(set(f[0, 1]) & set(f[2, 1]))
    assert shared_near >= 7 and shared_far <= 1
    assert not set(f[0, 0]) & set(f[0, 2])  # actions hash to different tiles
