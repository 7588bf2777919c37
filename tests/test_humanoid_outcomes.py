"""Experiment 2's outcomes, not only its plumbing: the robot PyBullet simulates against the
paper's figures, a scripted controller that reaches equilibrium (and what happens after), and
a reduced run of the learners compared with each other on the same seeds."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("pybullet")

from l3_sim.core import make_domain
from l3_sim.core.humanoid import ACTION_NAMES, DEG

# Sec. 5.2: "57cm high and weighing around 4.5kg". The model is SimSpark's nao (4.6071 kg,
# 0.605 m standing): it stands within 7 % of the paper's height and 5 % of its mass, the gap
# between the paper's round figures and the simulator model it ran.
PAPER_HEIGHT_M, PAPER_MASS_KG = 0.57, 4.5
HEIGHT_TOLERANCE, MASS_TOLERANCE = 0.07, 0.05


@pytest.mark.parametrize("legs", ["merged", "two"])
def test_what_pybullet_simulates_weighs_and_stands_as_the_paper_says(legs):
    """Mass from PyBullet's own dynamics info of every link, height from the links' bounding
    boxes of a robot standing upright (start_lean_deg 0), never from the model's tables."""
    env = make_domain("humanoid", 1, 0, legs=legs, start_lean_deg=0.0, start_outside_goal=False)
    c, body = env._client, env._robots[0]
    links = range(-1, c.getNumJoints(body))
    mass = sum(c.getDynamicsInfo(body, link)[0] for link in links)
    boxes = [c.getAABB(body, link) for link in links]
    height = max(b[1][2] for b in boxes) - min(b[0][2] for b in boxes)
    env.close()
    assert mass == pytest.approx(PAPER_MASS_KG, rel=MASS_TOLERANCE)
    assert height == pytest.approx(PAPER_HEIGHT_M, rel=HEIGHT_TOLERANCE)


def lean_controller(state: np.ndarray) -> np.ndarray:
    """Eq. 15's rule as a policy: hip- while the body leans forward, hip+ while it leans back."""
    return np.where(state[:, 3] > 0, ACTION_NAMES.index("hip-"), ACTION_NAMES.index("hip+"))


def until_goal(env, state: np.ndarray, limit: int = 500):
    """Step robot 0 with the lean controller until it scores (10 s of 20 ms cycles at most):
    (steps taken, the scoring step's result)."""
    for steps in range(1, limit + 1):
        result = env.step(lean_controller(state))
        if result.rewards[0] > 0:
            return steps, result
        state = result.states
    pytest.fail(f"the lean controller never reached equilibrium in {limit} steps")


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_a_scripted_controller_reaches_equilibrium_and_the_episode_ends_there(seed):
    """With after_goal=end the lean controller stops the robot upright and still within a few
    seconds: the step that scores is the terminal one, +1, upright within the goal band."""
    env = make_domain("humanoid", 1, seed, after_goal="end", after_fall="end")
    state = env.reset().states
    assert abs(state[0, 3]) > 2 * DEG  # no start in the goal band
    steps, result = until_goal(env, state)
    final = result.final_states[0]
    assert result.terminated[0] and result.rewards[0] == 1.0
    assert abs(final[3]) <= 2 * DEG and abs(final[4]) <= 0.2 and steps > 1  # reached by acting
    env.close()


def test_after_a_goal_the_robot_restarts_inside_the_same_episode():
    """after_goal=restart (the default): the goal scores +1, the robot starts again at a new
    lean outside the goal band, and the episode's clock goes on."""
    env = make_domain("humanoid", 1, 2)
    steps, result = until_goal(env, env.reset().states)
    assert not result.terminated[0] and not result.truncated[0]
    assert not np.array_equal(result.final_states[0], result.states[0])  # a new start
    assert abs(result.states[0, 3]) > 2 * DEG and (result.states[0, 1:3] == 0).all()
    assert env._steps[0] == steps  # the episode's clock kept
    env.close()


REDUCED = {"trials": 10, "source": {"episodes": 1000}, "target": {"episodes": 2, "domain_options": {"episode_s": 20.0}}}


@pytest.fixture(scope="module")
def reduced_run():
    from l3_bringup.experiments.settings import Experiment, load_experiment
    from l3_bringup.experiments.stages import run_inprocess
    from l3_bringup.reports.run_folder import performance

    settings = load_experiment("humanoid", REDUCED)
    settings["algorithms"] = {k: settings["algorithms"][k] for k in ("Q-learning", "HAQL")}
    exp = Experiment(settings)
    out = run_inprocess(exp, progress=False)
    return performance(exp, out.target_returns, out.target_steps)


def test_haql_rights_the_robot_from_its_first_episode(reduced_run):
    """A prediction of the paper (HAQL ahead of Q-learning from the start, Fig. 8) and of the
    physics above (Eq. 15's lean rule, played as a policy, reaches equilibrium): with Q = 0 the
    rule decides HAQL's greedy choices, so on the same seeds it reaches the goal more often than
    Q-learning in the first episode, significant at 99 % (10 robots, 20 s episodes). How the
    case-based learners compare is measured in docs/results/fig8, not asserted here."""
    from l3_bringup.reports.metrics import t_test

    goals, q = reduced_run["HAQL"], reduced_run["Q-learning"]
    t_abs, critical = t_test(goals, q, 0.99)
    assert t_abs[0] > critical and goals[:, 0].mean() > q[:, 0].mean()
