"""The state mapping learned by regression scoring (l3_mapper/core/state_mapping.py): on toy
tasks whose dynamics are written out here the projections, each action's projection and the
action maps are the ones read off by hand; on the 3D car it recovers the hand mapping of
mountain_car.yaml, on CartPole -> CartPole the identity; rollouts keep the state a step
reached before the restart."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from l3_mapper.core.state_mapping import learn_state_mapping, rollout_transitions

PUSH = 0.05


class Box:
    """A lockstep task of 8 copies with one-step dynamics ``s' = 0.9 s + PUSH * push[a]`` (per
    variable) on [-1, 1]^d, every step a restart to a uniform state (so the rollout's states
    cover the box)."""

    num_trials = 8

    def __init__(self, push: list[list[float]], names: list[str]):
        self.push = np.asarray(push, dtype=np.float64)
        d = self.push.shape[1]
        self.state_names, self.action_names = [f"s{k}" for k in range(d)], names
        self.state_low, self.state_high = -np.ones(d), np.ones(d)

    def transitions(self, states, actions):
        return 0.9 * states + PUSH * self.push[actions]

    def _draw(self):
        return self.rng.uniform(-1, 1, (self.num_trials, len(self.state_names)))

    def reset(self, seed):
        self.rng = np.random.default_rng(seed)
        self.states = self._draw()
        return SimpleNamespace(states=self.states)

    def step(self, actions):
        reached = self.transitions(self.states, actions)
        self.states = self._draw()
        return SimpleNamespace(states=self.states, final_states=reached)


# the 2D car's three actions on one axis; the 3D car's five on two (neutral, west, east, south, north)
LINE = Box([[-1.0], [0.0], [1.0]], ["left", "neutral", "right"])
PLANE = Box([[0, 0], [-1, 0], [1, 0], [0, -1], [0, 1]], ["neutral", "west", "east", "south", "north"])


def test_a_plane_read_as_two_lines():
    """Each axis of the plane behaves as the line: both are projections; west/east move the first
    and map to left/right there, south/north the second, neutral neither (maps to neutral)."""
    m = learn_state_mapping(LINE, PLANE, count=3000, degree=1, seed=0)
    assert sorted(m.projections) == [(0,), (1,)]
    axis = {p: j for j, p in enumerate(m.projections)}
    assert m.action_projection == [-1, axis[(0,)], axis[(0,)], axis[(1,)], axis[(1,)]]
    assert m.action_maps[axis[(0,)]].tolist() == [1, 0, 2, 1, 1]
    assert m.action_maps[axis[(1,)]].tolist() == [1, 1, 1, 0, 2]
    assert (m.target_transitions, m.source_transitions) == (3000, 3000)


def test_a_swapped_task_is_read_through_the_swap():
    """A target whose variables are the source's in the other order (and its actions reversed)
    is read through that permutation, and each action maps to the one that pushes the same way."""
    source = Box([[1.0, 0.0], [0.0, 1.0], [0.0, 0.0]], ["a", "b", "rest"])
    source.transitions = lambda s, a: s * [0.5, -0.3] + PUSH * source.push[a]
    target = Box([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]], ["rest", "b", "a"])
    target.transitions = lambda s, a: s * [-0.3, 0.5] + PUSH * target.push[a]
    m = learn_state_mapping(source, target, count=3000, degree=1, seed=1)
    assert m.projections == [(1, 0)]
    assert m.action_maps.tolist() == [[2, 1, 0]] and m.action_projection == [-1, 0, 0]


def test_a_rollout_keeps_the_state_a_step_reached_before_the_restart():
    """A counter that restarts at 3: every transition is (s, a, s + a), the reached 3 included,
    never the restart's 0 as a next state of 2 + 1."""

    class Counter:
        num_trials, action_names, state_names = 2, ["stay", "up"], ["n"]

        def reset(self, seed):
            self.n = np.zeros((2, 1))
            return SimpleNamespace(states=self.n.copy())

        def step(self, actions):
            reached = self.n + actions[:, None]
            self.n = np.where(reached >= 3, 0.0, reached)
            return SimpleNamespace(states=self.n.copy(), final_states=reached)

    data = rollout_transitions(Counter(), 40, seed=3)
    assert len(data.actions) == 40
    assert np.array_equal(data.next_states[:, 0], data.states[:, 0] + data.actions)
    assert (data.next_states == 3).any() and (data.states < 3).all()


def test_the_3d_car_is_read_as_two_2d_cars():
    from l3_sim.core import make_domain

    for seed in range(3):
        m = learn_state_mapping(make_domain("mountain_car_2d", 16, seed), make_domain("mountain_car_3d", 16, seed),
                                count=10_000, seed=seed)  # fmt: skip
        assert sorted(m.projections) == [(0, 1), (2, 3)]
        by_action = [None if j < 0 else m.projections[j] for j in m.action_projection]
        assert by_action == [None, (0, 1), (0, 1), (2, 3), (2, 3)]  # mountain_car.yaml's action_projection


def test_cartpole_read_as_itself():
    pytest.importorskip("gymnasium")
    from l3_sim.core import make_domain

    box = {"state_low": [-2.4, -3.0, -0.21, -3.5], "state_high": [2.4, 3.0, 0.21, 3.5]}
    m = learn_state_mapping(make_domain("gym:CartPole-v1", 8, 0, **box), make_domain("gym:CartPole-v1", 8, 0, **box),
                            count=10_000, seed=0)  # fmt: skip
    assert m.projections == [(0, 1, 2, 3)] and m.action_maps.tolist() == [[0, 1]] and m.action_projection == [0, 0]


def test_an_auto_learner_learns_the_hand_mapping_and_then_the_same_episodes(tmp_path):
    """``projections: auto`` and ``action_projection: auto`` on the 3D car: the state-mapping
    stage runs before the target learners, its choice and cost go into the run's metrics, and
    the learner then retrieves as the hand mapping does (mountain_car.yaml's): the same episodes
    as L3-SARSA(λ), whatever order the two projections came in."""
    from tiny import TINY

    from l3_bringup.experiments.settings import checked_experiment, deep_merge, load_experiment
    from l3_bringup.experiments.stages import run_inprocess
    from l3_bringup.reports.run_folder import start_run_dir, write_run

    auto = {"heuristic": {"type": "cases", "projections": "auto", "action_projection": "auto"}}
    overrides = deep_merge(TINY, {"target": {"domain_options": {"max_steps": 2000}},
                                  "algorithms": {"L3-SARSA(λ) [auto]": auto}})  # fmt: skip
    exp = checked_experiment(load_experiment("demo", overrides))
    out = run_inprocess(exp, progress=False)
    learned = out.state_mapping
    assert sorted(map(tuple, learned["projections"])) == [(0, 1), (2, 3)]
    assert learned["target_transitions"] == 10_000 and out.timings["state_mapping_s"] > 0
    returns = out.target_returns
    assert np.array_equal(returns["L3-SARSA(λ) [auto]"], returns["L3-SARSA(λ)"])
    used = [out.inprocess_curves[k].heuristic_fraction for k in ("L3-SARSA(λ) [auto]", "L3-SARSA(λ)")]
    assert np.array_equal(*used) and used[0].mean() > 0  # (the cases steered the same choices)
    assert write_run(exp, out, start_run_dir(exp, exp.name, tmp_path), backend="inprocess")["state_mapping"] == learned


def test_an_auto_setting_is_checked_before_anything_runs():
    from l3_bringup.experiments.errors import SettingsError
    from l3_bringup.experiments.settings import checked_experiment, command_line_overrides, load_experiment

    assert checked_experiment(load_experiment("demo", command_line_overrides(sets=["target.projections=auto"])))
    with pytest.raises(SettingsError, match=r"target\.projections"):
        checked_experiment(load_experiment("demo", command_line_overrides(sets=["target.projections=automatic"])))
