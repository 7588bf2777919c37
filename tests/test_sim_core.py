"""Mountain-car dynamics against Eq. 9, walls, goal, step cap, holds, seeds, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

from l3_sim.core import DOMAINS, make_domain


def eq9(x, v, a, thrust=0.001):
    """Eq. 9 for one axis, written out by hand (a in {-1, 0, +1})."""
    v2 = min(0.07, max(-0.07, v + thrust * a - 0.0025 * math.cos(3 * x)))
    x2 = min(0.6, max(-1.2, x + v2))
    if x2 == -1.2 and v2 < 0:
        v2 = 0.0
    return x2, v2


def test_mc2d_follows_eq9_step_by_step():
    env = make_domain("mountain_car_2d", 1)
    x, v = -0.5, 0.0
    rng = np.random.default_rng(0)
    for _ in range(300):
        a = int(rng.integers(0, 3))
        r = env.step(np.array([a]))
        x, v = eq9(x, v, a - 1)
        assert r.final_states[0].tolist() == [x, v]
        assert r.rewards[0] == -1.0


def test_mc3d_axes_are_separable_eq9():
    env = make_domain("mountain_car_3d", 1)
    state = [-0.5, 0.0, -0.5, 0.0]
    push = {0: (0, 0), 1: (-1, 0), 2: (1, 0), 3: (0, -1), 4: (0, 1)}
    rng = np.random.default_rng(1)
    for _ in range(300):
        a = int(rng.integers(0, 5))
        r = env.step(np.array([a]))
        state[0], state[1] = eq9(state[0], state[1], push[a][0])
        state[2], state[3] = eq9(state[2], state[3], push[a][1])
        np.testing.assert_array_equal(r.final_states[0], state)


def test_left_wall_is_inelastic_and_3d_right_wall_too():
    env = make_domain("mountain_car_3d", 1)
    env._pos[0] = [-1.19, 0.59]
    env._vel[0] = [-0.05, 0.05]
    r = env.step(np.array([0]))
    assert r.final_states[0].tolist()[:2] == [-1.2, 0.0]
    assert r.final_states[0][2] == 0.6 and r.final_states[0][3] == 0.0


def test_goal_needs_both_axes_and_resets_in_the_same_step():
    env = make_domain("mountain_car_3d", 2)
    env._pos[:] = [[0.49, 0.55], [0.55, 0.2]]
    env._vel[:] = [[0.02, 0.02], [0.02, 0.0]]
    r = env.step(np.array([2, 2]))
    assert r.terminated.tolist() == [True, False]
    assert r.final_states[0][0] >= 0.5 and r.final_states[0][2] >= 0.5
    assert r.states[0].tolist() == [-0.5, 0.0, -0.5, 0.0]  # reset for the next decision


def test_step_cap_truncates_and_hold_freezes():
    env = make_domain("mountain_car_2d", 2, max_steps=3)
    for k in range(3):
        r = env.step(np.array([1, -1 if k else 1]))
    assert r.truncated.tolist() == [True, False] and not r.terminated.any()
    held = env.states()[1].copy()
    r = env.step(np.array([1, -1]))
    assert r.rewards[1] == 0.0 and r.final_states[1].tolist() == held.tolist()


def test_random_starts_are_seeded_per_trial():
    a = make_domain("mountain_car_2d", 3, seed=7, start="uniform").reset().states
    b = make_domain("mountain_car_2d", 3, seed=7, start="uniform").reset().states
    c = make_domain("mountain_car_2d", 3, seed=8, start="uniform").reset().states
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    assert ((a[:, 0] >= -1.2) & (a[:, 0] <= 0.6)).all()


RANDOM_STARTS = {  # each registered domain with its random start setting
    "mountain_car_2d": {"start": "gym"},
    "mountain_car_3d": {"start": "gym"},
    "acrobot": {"start": "uniform"},
    "humanoid": {},  # always a random lean
}


@pytest.mark.parametrize("name", sorted(DOMAINS))
def test_registered_domains_are_deterministic(name):
    def rollout():
        env = make_domain(name, 4, seed=3, **RANDOM_STARTS[name])
        rng = np.random.default_rng(5)
        out = [env.reset().states]
        for _ in range(200):
            out.append(env.step(rng.integers(0, len(env.action_names), 4)).states)
        return np.array(out)

    np.testing.assert_array_equal(rollout(), rollout())


def test_bad_input_is_named():
    env = make_domain("mountain_car_2d", 2)
    with pytest.raises(ValueError, match="expected 2 actions"):
        env.step(np.array([0]))
    with pytest.raises(ValueError, match="out of range"):
        env.step(np.array([0, 3]))
    with pytest.raises(ValueError, match="integers"):
        env.step(np.array([0.5, 1.0]))
    with pytest.raises(ValueError, match="unknown domain"):
        make_domain("cartpole")
    with pytest.raises(ValueError, match="unknown mountain-car setting"):
        make_domain("mountain_car_2d", thrust_scale=2)


def test_walls_none_keeps_pushing_into_the_wall_as_the_float32_c_code():
    env = make_domain("mountain_car_2d", 1, inelastic_walls="none")
    env._pos[0] = -1.19
    env._vel[0] = -0.05
    r = env.step(np.array([1]))
    x, v = r.final_states[0]
    assert x == -1.2 and v < 0  # pinned at the wall, velocity not zeroed
    r = env.step(np.array([1]))
    assert r.final_states[0][0] == -1.2 and r.final_states[0][1] > v  # gravity slowly turns it


def test_lease_one_owner_at_a_time_freed_by_release_or_idleness():
    from l3_sim.core.lease import Lease

    now = [100.0]
    lease = Lease(timeout_s=30.0, clock=lambda: now[0])
    lease.use("anyone")  # nobody holds it: a step is allowed and takes nothing
    assert lease.holder is None
    lease.take("agent")
    lease.take("agent")  # the holder may reset again
    now[0] += 29.0
    with pytest.raises(RuntimeError, match=r"leased to 'agent' \(last used 29.0 s ago"):
        lease.take("mapper")
    for act in (lease.use, lease.release):
        with pytest.raises(RuntimeError, match="leased to 'agent'"):
            act("mapper")
    lease.use("agent")  # using it keeps it
    now[0] += 29.0
    with pytest.raises(RuntimeError):
        lease.take("mapper")
    now[0] += 1.5  # idle 30.5 s > 30: another owner may take it; the old one may no longer step
    lease.take("mapper")
    with pytest.raises(RuntimeError, match="leased to 'mapper'"):
        lease.use("agent")
    lease.release("mapper")
    lease.release("mapper")  # releasing a free lease is a no-op
    lease.take("agent")
    assert lease.holder == "agent"
