"""The PyBullet humanoid of Experiment 2: the model against the published figures, the task."""

from __future__ import annotations

import numpy as np
import pytest

from l3_sim.core import make_domain
from l3_sim.core.humanoid import ACTION_NAMES, DEG, nao_model

pytest.importorskip("pybullet")

# SimSpark nao (docs/reference.md#the-humanoid): body masses of naoleg.rsg / naorobottypes.rb type 0, kg
PUBLISHED_MASSES = {"torso": 1.2171, "neck": 0.05, "head": 0.35, "shoulder": 0.07, "upper_arm": 0.15,
                    "elbow": 0.035, "lower_arm": 0.2, "hip1": 0.09, "hip2": 0.125, "thigh": 0.275,
                    "shank": 0.225, "ankle": 0.125, "foot": 0.2}  # fmt: skip
PER_SIDE = {"shoulder", "upper_arm", "elbow", "lower_arm", "hip1", "hip2", "thigh", "shank", "ankle", "foot"}


def total_published_mass() -> float:
    return sum(m * (2 if name in PER_SIDE else 1) for name, m in PUBLISHED_MASSES.items())


@pytest.mark.parametrize("legs", ["merged", "two"])
def test_model_mass_and_height_match_the_published_nao(legs):
    model = nao_model()
    assert model.total_mass == pytest.approx(total_published_mass()) == pytest.approx(4.6071)
    assert model.standing_height == pytest.approx(0.605)  # the paper: "57 cm high, around 4.5 kg"
    env = make_domain("humanoid", 2, 0, legs=legs, start_lean_deg=0.0, start_outside_goal=False)
    c = env._client
    for body in env._robots:  # what PyBullet simulates carries the same mass and stands as tall
        links = range(-1, c.getNumJoints(body))
        assert sum(c.getDynamicsInfo(body, link)[0] for link in links) == pytest.approx(4.6071)
        boxes = [c.getAABB(body, link) for link in links]
        assert min(b[0][2] for b in boxes) == pytest.approx(0.0, abs=1e-9)
        assert max(b[1][2] for b in boxes) == pytest.approx(0.605, abs=1e-6)
    env.close()


def test_start_leans_the_body_at_the_ankle_with_the_feet_flat():
    env = make_domain("humanoid", 20, 3)
    states = env.reset().states
    lean = states[:, 0]
    assert (np.abs(lean) <= 20 * DEG).all() and lean.std() > 5 * DEG  # U[-20, 20] deg
    np.testing.assert_allclose(states[:, 3], lean, atol=1e-9)  # torso pitch = ankle + knee + hip
    assert (states[:, 1:3] == 0).all()
    c = env._client
    for body in env._robots:  # the feet stay flat
        assert c.getEulerFromQuaternion(c.getLinkState(body, 2)[5])[1] == pytest.approx(0.0, abs=1e-9)
    env.close()


def test_no_start_lies_in_the_goal_band():
    """A start inside the +-2 deg goal band at rest would score a goal for no action: such a
    lean is drawn again (the default); with ``start_outside_goal=False`` about one start in
    ten (2 / 20 of U[-20, 20] deg) lies there."""
    kept = make_domain("humanoid", 200, 4, start_outside_goal=False).reset().states[:, 3]
    drawn = make_domain("humanoid", 200, 4).reset().states[:, 3]
    inside = np.abs(kept) <= 2 * DEG
    assert 8 <= inside.sum() <= 35  # binomial(200, 0.1): mean 20
    assert (np.abs(drawn) > 2 * DEG).all()
    np.testing.assert_array_equal(drawn[~inside], kept[~inside])  # the other starts are the same draws
    with pytest.raises(ValueError, match="start_outside_goal"):
        make_domain("humanoid", 1, 0, start_lean_deg=1.0)


def test_the_same_seed_gives_the_same_run():
    runs = []
    for _ in range(2):
        env = make_domain("humanoid", 3, 11)
        actions = np.random.default_rng(0).integers(0, len(ACTION_NAMES), (60, 3))
        runs.append(np.array([env.step(a).final_states for a in actions]))
        env.close()
    np.testing.assert_array_equal(runs[0], runs[1])


@pytest.mark.parametrize("after_fall", ["end", "restart"])
def test_a_fall_is_detected_and_ends_or_restarts_the_robot(after_fall):
    seed = next(k for k in range(100) if make_domain("humanoid", 1, k).reset().states[0, 0] > 15 * DEG)
    env = make_domain("humanoid", 1, seed, after_fall=after_fall)
    fell = None
    for t in range(300):
        r = env.step(np.array([ACTION_NAMES.index("ankle+")]))  # lean ever further forward
        if abs(r.final_states[0, 3]) > 50 * DEG:
            fell = t
            break
    assert fell is not None, "leaning ever further forward never fell"
    assert r.rewards[0] == -1.0 and not r.truncated[0]
    assert bool(r.terminated[0]) == (after_fall == "end")
    assert abs(r.states[0, 3]) <= 20 * DEG  # a new start, leaning at most 20 deg
    assert env._steps[0] == (0 if after_fall == "end" else fell + 1)  # a restart keeps the episode's clock
    env.close()


def test_bad_settings_are_refused_with_a_reason():
    refused = [
        ({"after_goal": "stay"}, "after_goal"),
        ({"legs": "four"}, "legs"),
        ({"physics_hz": 75.0}, "whole number"),
        ({"goal_pitch_deg": float("nan")}, "goal_pitch_deg"),
        ({"start_lean_deg": 90.0}, "start_lean_deg"),
        ({"goal": "head"}, "unknown goal"),
        ({"wings": 2}, "unknown humanoid setting"),
    ]
    for bad, match in refused:
        with pytest.raises(ValueError, match=match):
            make_domain("humanoid", 1, 0, **bad)
    env = make_domain("humanoid", 2, 0)
    with pytest.raises(ValueError, match="out of range"):
        env.step(np.array([0, 7]))
    env.close()


def test_a_reset_world_runs_as_a_new_one():
    """The sim node reuses its domain across jobs: a reset must not carry the old run's state."""
    actions = np.random.default_rng(1).integers(0, len(ACTION_NAMES), (80, 2))
    fresh = make_domain("humanoid", 2, 9)
    used = make_domain("humanoid", 2, 3)
    for a in actions[::-1]:
        used.step(a)
    used.reset(9)
    np.testing.assert_array_equal(
        np.array([fresh.step(a).final_states for a in actions]), np.array([used.step(a).final_states for a in actions])
    )
    fresh.close()
    used.close()


def test_a_robot_moves_the_same_alone_and_beside_others():
    """Robots share one world with collisions between them filtered: trial 0's run does not
    depend on how many robots stand beside it (nor on what they do): 1 robot and 30, the
    experiments' trial count."""
    rng = np.random.default_rng(2)
    actions = rng.integers(0, len(ACTION_NAMES), (120, 30))
    alone = make_domain("humanoid", 1, 5)
    crowd = make_domain("humanoid", 30, 5)
    a = np.array([alone.step(row[:1]).final_states[0] for row in actions])
    b = np.array([crowd.step(row).final_states[0] for row in actions])
    np.testing.assert_array_equal(a, b)
    alone.close()
    crowd.close()


def test_with_robot_spacing_0_every_robot_moves_as_alone():
    """robot_spacing 0: all robots at the origin (collisions between them filtered), each one's
    run bit for bit that of a robot alone started from the same stream; at the 1 m spacing of
    the experiments only robot 0 (at the origin in both worlds) is."""
    from l3_sim.core.domain import trial_streams

    rng = np.random.default_rng(2)
    actions = rng.integers(0, len(ACTION_NAMES), (150, 4))
    for spacing, exact in ((0.0, range(4)), (1.0, [0])):
        crowd = make_domain("humanoid", 4, 5, robot_spacing=spacing)
        runs = np.array([crowd.step(row).final_states for row in actions])
        crowd.close()
        for i in exact:
            alone = make_domain("humanoid", 1, 5, robot_spacing=spacing)
            alone.reset(streams=[trial_streams(5, 4)[i]])
            own = np.array([alone.step(row[i : i + 1]).final_states[0] for row in actions])
            alone.close()
            np.testing.assert_array_equal(own, runs[:, i], err_msg=f"robot {i}, spacing {spacing}")


@pytest.mark.parametrize("legs", ["merged", "two"])
def test_the_whole_body_goal_is_the_centre_of_mass_leaning_over_the_ankle(legs):
    """``goal: com``, from rigid-body geometry and PyBullet's own masses and link centres: a
    start turns the straight body but its feet (they stay flat) about the ankle axis by its lean
    L, so the lean of the centre of mass over the ankle is that of the upright robot's link
    centres with every one but the feet's turned by L. The goal then reads that lean."""
    upright = make_domain("humanoid", 1, 0, legs=legs, goal="com", start_lean_deg=0.0, start_outside_goal=False)
    c, body = upright._client, upright._robots[0]
    links = range(c.getNumJoints(body))
    masses = np.array([c.getDynamicsInfo(body, link)[0] for link in range(-1, len(links))])
    centres = [c.getBasePositionAndOrientation(body)[0]]
    centres += [c.getLinkState(body, link, computeForwardKinematics=1)[0] for link in links]
    ankle = np.array(c.getLinkState(body, 2, computeForwardKinematics=1)[4])
    rel = (np.array(centres) - ankle)[:, [0, 2]]  # (x, z) about the ankle axis
    feet = np.array([False] + [link % 3 == 2 for link in links])
    upright.close()

    def lean_of(start: float) -> float:
        cos, sin = np.cos(start), np.sin(start)
        turned = np.where(feet[:, None], rel, np.column_stack([cos * rel[:, 0] + sin * rel[:, 1],
                                                                -sin * rel[:, 0] + cos * rel[:, 1]]))  # fmt: skip
        x, z = masses @ turned / masses.sum()
        return float(np.arctan2(x, z))

    env = make_domain("humanoid", 6, 2, legs=legs, goal="com", start_outside_goal=False)
    starts = env.reset().states[:, 3]  # L: the torso's start pitch
    np.testing.assert_allclose(env._lean, [lean_of(L) for L in starts], atol=1e-9)
    assert (env._lean_rate == 0).all() and np.abs(env._lean).max() > 2 * DEG
    torso = make_domain("humanoid", 6, 2, legs=legs, start_outside_goal=False)
    for _ in range(5):
        env.step(np.full(6, ACTION_NAMES.index("none")))
        torso.step(np.full(6, ACTION_NAMES.index("none")))
    fallen, goal = env._standing_and_balanced()
    band = 2.0 * DEG
    np.testing.assert_array_equal(goal, ~fallen & (np.abs(env._lean) <= band) & (np.abs(env._lean_rate) <= 0.2))
    np.testing.assert_array_equal(env._state, torso._state)  # (the goal reading changes no motion)
    env.close()
    torso.close()
