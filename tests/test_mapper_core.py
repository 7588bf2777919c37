"""Hebbian mapping (Algorithm 4): Table 1 across seeds, read-out rules, settings."""

from __future__ import annotations

from types import SimpleNamespace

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
    # with beta_0 = +0.01 every weak output fires (docs/reference.md#the-action-mapping)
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


class _ScriptedDomain:
    """One car whose steps reach the scripted states; a step marked ``reset`` restarts it at 0."""

    action_names = ("a",)

    def __init__(self, script):
        self.script = list(script)

    def reset(self):
        return SimpleNamespace(states=np.zeros((1, 1)))

    def step(self, actions):
        final, reset = self.script.pop(0)
        return SimpleNamespace(final_states=np.array([[final]]), states=np.array([[0.0 if reset else final]]))


@pytest.mark.parametrize(("after_reset", "third"), [("pre_reset", 0.1 - 0.5), ("start", 0.1 - 0.0)])
def test_consequence_after_a_reset(after_reset, third):
    # velocity 0 -> 0.3 -> 0.5 (goal: the car restarts at 0) -> 0.1
    probe = VelocityChangeProbe(_ScriptedDomain([(0.3, False), (0.5, True), (0.1, False)]), [0], after_reset)
    got = [float(probe.consequences(np.zeros(1, dtype=np.int64))[0, 0]) for _ in range(3)]
    assert got == pytest.approx([0.3, 0.2, third])
    with pytest.raises(ValueError, match="after_reset"):
        VelocityChangeProbe(_ScriptedDomain([]), [0], "later")


TABLE5 = {"hip+": "torque+", "hip-": "torque-", "none": "torque0"}


def test_table5_hip_rows_for_at_least_9_of_10_seeds():
    """Table 5 with humanoid.yaml's mapping settings (the declared defaults, bias -0.01): positive
    torque <-> +0.5 deg hip, negative <-> -0.5 deg hip, as the paper's table says, on >= 9 of 10
    seeds. Its third row (no torque <-> no action) depends on the bias and is reported, not
    asserted (docs/results/table5: 4 of 10 at -0.01, 10 of 10 at the variant -0.5)."""
    pytest.importorskip("pybullet")
    from l3_bringup.experiments.inprocess import run_mapping
    from l3_bringup.experiments.settings import load_experiment

    s = load_experiment("humanoid")
    hits = 0
    for seed in range(10):
        table = run_mapping(s["mapping"], "acrobot", "humanoid", seed, s["source"]["domain_options"],
                            s["target"]["domain_options"]).table()  # fmt: skip
        hits += all(table[t] == TABLE5[t] for t in ("hip+", "hip-"))
    assert hits >= 9


@pytest.mark.slow
def test_one_car_at_a_time_gives_table1_like_the_batched_mapping():
    """``mapping.parallel: 1`` (map2Dto3D.cpp: one car of each kind, 500 000 sequential steps)
    gives Table 1 as the default 1000 cars per batch do (README: 10 of 10 seeds with
    ``l3 reproduce table1 --set mapping.parallel=1``; one seed here, about a minute)."""
    from l3_bringup.experiments.inprocess import run_mapping
    from l3_bringup.experiments.settings import load_experiment

    s = load_experiment("mountain_car")
    mapping = run_mapping({**s["mapping"], "parallel": 1}, "mountain_car_2d", "mountain_car_3d", 0,
                          s["source"]["domain_options"], s["target"]["domain_options"])  # fmt: skip
    assert mapping.table() == TABLE1
