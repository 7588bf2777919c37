"""Hebbian mapping (Algorithm 4): Table 1 across seeds, read-out rules, settings."""

from __future__ import annotations

import numpy as np
import pytest

from l3_mapper.core import HebbianSettings, VelocityChangeProbe, learn_mapping, read_out
from l3_sim.core import make_domain

TABLE1 = {"neutral": "neutral", "west": "left", "east": "right", "south": "left", "north": "right"}


def learn(seed, **settings):
    s = HebbianSettings(**settings)
    src = VelocityChangeProbe(make_domain("mountain_car_2d", s.parallel, seed), [1])
    tgt = VelocityChangeProbe(make_domain("mountain_car_3d", s.parallel, seed + 1), [1, 3])
    return learn_mapping(src, tgt, s, seed=seed)


def test_table1_for_at_least_9_of_10_seeds_with_the_code_settings():
    hits = sum(learn(seed).table() == TABLE1 for seed in range(10))
    assert hits >= 9


def test_the_papers_bias_does_not_reproduce_table1():
    # with beta_0 = +0.01 every weak output fires (documented in README and domain-specs)
    assert learn(0, bias=0.01, activation="paper").table() != TABLE1


def test_read_out_infers_neutral_and_prefers_the_largest_sum():
    w = np.array([[0.0, 0.0, 0.0], [2.0, 0.0, -2.0], [-2.0, 0.0, 2.0], [1.0, 0.0, 0.5]])
    assert read_out(w, -0.01).tolist() == [1, 0, 2, 0]
    assert read_out(np.zeros((2, 2)), 0.0, "paper").tolist() == [0, 0]  # sum >= 0 fires for all
    assert read_out(np.zeros((2, 2)), 0.0, "code").tolist()[0] in (0, 1)


def test_batching_is_an_estimator_of_the_same_sum():
    a = learn(3, iterations=200_000, parallel=1000)
    b = learn(3, iterations=200_000, parallel=4000)
    strong = np.abs(b.weights) > 0.005  # the thrust-thrust links; the rest is gravity noise
    assert strong.sum() == 8
    np.testing.assert_allclose(a.weights[strong], b.weights[strong], rtol=0.1)
    assert a.table() == b.table()


def test_settings_are_validated():
    with pytest.raises(ValueError, match="activation"):
        HebbianSettings(activation="sigmoid")
    with pytest.raises(ValueError, match="iterations"):
        HebbianSettings(iterations=0)
