"""The numba TD learners against a plain-Python reference, goldens, and determinism.

The reference below re-implements Sutton's linear SARSA(lambda) / Q-learning / Watkins
Q(lambda) step with dense traces and the HARL action choice (Eq. 3); it shares only the
random stream with the kernel, so equality checks the sparse-trace bookkeeping, the fused
decay, the heuristic and every algorithm switch.
"""

from __future__ import annotations

import numpy as np
import pytest

from l3_agent.core.heuristics import StateRuleHeuristic, mountain_car_3d_velocity_rules
from l3_agent.core.rng import next_uniform, seed_streams
from l3_agent.core.runner import run_learning
from l3_agent.core.schedule import HeuristicSchedule
from l3_agent.core.td import TDAgent, TDSettings
from l3_agent.core.tile_coding import TileCoderSpec, features
from l3_sim.core import make_domain

SPEC2 = TileCoderSpec(10, 10000, (0.2125, 0.0175), 3)
SPEC3 = TileCoderSpec(16, 102400, (0.2125, 0.0175, 0.2125, 0.0175), 5, input_order=(0, 2, 1, 3))


class Reference:
    def __init__(self, spec, settings, n, seed):
        self.spec, self.s = spec, settings
        self.theta = np.zeros((n, spec.memory_size))
        self.e = [dict() for _ in range(n)]
        self.floor = [settings.trace_floor] * n
        self.rng = seed_streams(seed, n)
        self.actions = np.zeros(n, dtype=np.int64)
        self.feats = np.zeros((n, spec.num_actions, spec.num_tilings), dtype=np.int64)

    def q(self, i):
        return np.array([sum(self.theta[i, f] for f in self.feats[i, a]) for a in range(self.spec.num_actions)])

    def choose(self, i, q, mask, kind, eta, xi):
        if self.s.epsilon > 0 and next_uniform(self.rng, i) < self.s.epsilon:
            return int(next_uniform(self.rng, i) * len(q))
        scores = q + np.where(mask, xi * (eta if kind == "constant" else q.max() - q + eta), 0.0)
        best, ties = 0, 1
        for a in range(1, len(q)):
            if scores[a] > scores[best]:
                best, ties = a, 1
            elif scores[a] == scores[best]:
                ties += 1
                if next_uniform(self.rng, i) * ties < 1.0:
                    best = a
        return best

    def start(self, which, states, mask, kind, xi, eta):
        for i in np.flatnonzero(which):
            self.e[i].clear()
            self.feats[i] = features(self.spec, states[i : i + 1])[0]
            self.actions[i] = self.choose(i, self.q(i), mask[i], kind, eta[i], xi[i])
        return self.actions.copy()

    def step(self, active, rewards, terminated, states, mask, kind, xi, eta):
        s = self.s
        lam = 0.0 if s.algorithm in ("sarsa", "q_learning") else s.lam
        for i in np.flatnonzero(active):
            e, a = self.e[i], self.actions[i]
            for b in range(self.spec.num_actions):
                if b != a and s.clear_other_traces:
                    for f in self.feats[i, b]:
                        e.pop(int(f), None)
            for f in self.feats[i, a]:
                f = int(f)
                if f not in e:
                    while len(e) >= s.max_traces:
                        self.floor[i] *= 1.1
                        for g in [g for g, v in e.items() if v < self.floor[i]]:
                            del e[g]
                e[f] = 1.0
            delta = rewards[i] - self.q(i)[a]
            self.feats[i] = features(self.spec, states[i : i + 1])[0]
            q = self.q(i)
            nxt, greedy = a, True
            if not terminated[i]:
                nxt = self.choose(i, q, mask[i], kind, eta[i], xi[i])
                greedy = q[nxt] == q.max()
                delta += s.gamma * (q[nxt] if s.algorithm in ("sarsa_lambda", "sarsa") else q.max())
            step = s.alpha / self.spec.num_tilings * delta
            for f in list(e):
                self.theta[i, f] += step * e[f]
                e[f] *= s.gamma * lam
                if e[f] < self.floor[i]:
                    del e[f]
            if s.algorithm == "q_lambda" and not greedy:
                e.clear()
            self.actions[i] = nxt
        return self.actions.copy()


def drive(agent, env_name, episodes, heuristic=None, *, step_options=None, **env_options):
    """run_learning's loop, written against either learner (start/step/actions)."""
    env = make_domain(env_name, agent_trials(agent), seed=0, **env_options)
    n = agent_trials(agent)
    xi, eta = np.ones(n), np.ones(n)
    kind = heuristic.kind if heuristic else "advantage"

    def mask(states):
        return heuristic.select(states)[0] if heuristic else np.zeros((n, agent.spec.num_actions), dtype=bool)

    states = env.reset().states
    agent.start(np.ones(n, dtype=bool), states, mask(states), kind, xi, eta)
    done = np.zeros(n, dtype=np.int64)
    lengths = []
    while (done < episodes).any():
        active = done < episodes
        r = env.step(np.where(active, agent.actions, -1))
        agent.step(active, r.rewards, r.terminated, r.final_states, mask(r.final_states), kind, xi, eta,
                   **(step_options or {}))  # fmt: skip
        ended = active & (r.terminated | r.truncated)
        if ended.any():
            done[ended] += 1
            lengths.append(int(ended.sum()))
            agent.start(ended & (done < episodes), r.states, mask(r.states), kind, xi, eta)
    return agent


def agent_trials(agent):
    return agent.theta.shape[0]


@pytest.mark.parametrize("algorithm", ["sarsa_lambda", "sarsa", "q_learning", "q_lambda"])
@pytest.mark.parametrize("epsilon", [0.0, 0.1])
def test_kernel_equals_reference_2d(algorithm, epsilon):
    settings = TDSettings(algorithm=algorithm, alpha=0.5, lam=0.9, epsilon=epsilon, max_traces=60)
    fast = drive(TDAgent(SPEC2, settings, 2, seed=4), "mountain_car_2d", 3, max_steps=400)
    slow = drive(Reference(SPEC2, settings, 2, seed=4), "mountain_car_2d", 3, max_steps=400)
    np.testing.assert_array_equal(fast.theta, slow.theta)
    assert np.abs(fast.theta).sum() > 0


@pytest.mark.parametrize("algorithm", ["sarsa_lambda", "q_lambda"])
def test_deferred_updates_equal_reference(algorithm):
    """Updates left pending by ``defer_update`` run at the trial's next step or start, or when
    the weights are read: every action and weight is as without deferral."""
    settings = TDSettings(algorithm=algorithm, alpha=0.5, lam=0.9, epsilon=0.1, max_traces=60)
    fast = drive(TDAgent(SPEC2, settings, 3, seed=4), "mountain_car_2d", 3, step_options={"defer_update": True},
                 max_steps=300)  # fmt: skip
    slow = drive(Reference(SPEC2, settings, 3, seed=4), "mountain_car_2d", 3, max_steps=300)
    np.testing.assert_array_equal(fast.actions, slow.actions)
    np.testing.assert_array_equal(fast.theta, slow.theta)  # (the read runs the last pending updates)


class RemoteDomain:
    """A domain behind ``step_async`` (as ``l3_common.clients.SimClient``), logging the order."""

    def __init__(self, domain, log):
        self.domain, self.log = domain, log

    def reset(self, seed=None):
        return self.domain.reset(seed)

    def step(self, actions):
        raise AssertionError("the runner steps a remote environment with step_async")

    def step_async(self, actions):
        self.log.append("sent")
        result = self.domain.step(actions)

        def finish():
            self.log.append("received")
            return result

        return finish


def test_runner_updates_while_a_remote_step_is_out():
    log = []
    settings = TDSettings(alpha=0.5, lam=0.9)
    agent = TDAgent(SPEC2, settings, 2, seed=6)
    apply_updates = agent.apply_updates
    agent.apply_updates = lambda: (log.append("update"), apply_updates())
    remote = run_learning(RemoteDomain(make_domain("mountain_car_2d", 2, seed=6, max_steps=200), log), agent, 2)
    local_agent = TDAgent(SPEC2, settings, 2, seed=6)
    local = run_learning(make_domain("mountain_car_2d", 2, seed=6, max_steps=200), local_agent, 2)
    assert log[:6] == ["sent", "update", "received"] * 2 and len(log) == 3 * remote.steps.sum(axis=1).max()
    np.testing.assert_array_equal(remote.returns, local.returns)
    np.testing.assert_array_equal(agent.theta, local_agent.theta)


@pytest.mark.parametrize(
    "traces",
    [
        dict(lam=1.0, max_traces=60),  # no decay: traces leave only through culls
        dict(lam=1.0, gamma=1.0, max_traces=25, trace_floor=0.5),
        dict(lam=0.5, gamma=0.8, trace_floor=0.2),  # short-lived traces
        dict(lam=0.99, max_traces=2000),  # long-lived traces
        dict(lam=0.9, clear_other_traces=False, max_traces=80),
    ],
)
def test_trace_settings_equal_reference(traces):
    settings = TDSettings(alpha=0.5, **traces)
    fast = drive(TDAgent(SPEC2, settings, 2, seed=5), "mountain_car_2d", 3, max_steps=300)
    slow = drive(Reference(SPEC2, settings, 2, seed=5), "mountain_car_2d", 3, max_steps=300)
    np.testing.assert_array_equal(fast.theta, slow.theta)
    assert np.abs(fast.theta).sum() > 0


def test_kernel_equals_reference_3d_with_heuristic():
    settings = TDSettings(alpha=0.2, lam=0.95)
    heuristic = StateRuleHeuristic(mountain_car_3d_velocity_rules(), 5, "advantage")
    fast = drive(TDAgent(SPEC3, settings, 2, seed=1), "mountain_car_3d", 2, heuristic, max_steps=300)
    slow = drive(Reference(SPEC3, settings, 2, seed=1), "mountain_car_3d", 2, heuristic, max_steps=300)
    np.testing.assert_array_equal(fast.theta, slow.theta)


def mc2d_curves(algorithm, seed=0, trials=2, episodes=8):
    env = make_domain("mountain_car_2d", trials, seed=seed)
    agent = TDAgent(SPEC2, TDSettings(algorithm=algorithm, alpha=0.5, lam=0.9), trials, seed=seed)
    return run_learning(env, agent, episodes)


# Golden episode lengths in tests/golden/mc2d_lengths.json: MC2D, Sutton's parameters, seed 0,
# 2 trials x 8 episodes, recorded from this implementation once it matched the reference above;
# they pin the hash table, the seeding and the tie-breaking stream against silent changes.
@pytest.mark.parametrize("algorithm", ["sarsa_lambda", "sarsa", "q_learning", "q_lambda"])
def test_golden_episode_lengths(algorithm, golden_lengths):
    steps = mc2d_curves(algorithm).steps
    assert steps.tolist() == golden_lengths[algorithm]


@pytest.fixture(scope="module")
def golden_lengths():
    import json
    from pathlib import Path

    return json.loads((Path(__file__).parent / "golden" / "mc2d_lengths.json").read_text())


def test_same_seed_same_results_and_trials_are_independent():
    a, b = mc2d_curves("sarsa_lambda", seed=3), mc2d_curves("sarsa_lambda", seed=3)
    np.testing.assert_array_equal(a.returns, b.returns)
    assert not np.array_equal(a.returns, mc2d_curves("sarsa_lambda", seed=4).returns)


def test_sarsa_lambda_learns_mountain_car_2d():
    curves = mc2d_curves("sarsa_lambda", trials=3, episodes=60)
    assert curves.returns[:, 0].mean() < -700  # first episode: a long random walk
    assert curves.returns[:, -10:].mean() > -200  # Sutton & Barto: near-optimal in ~100 episodes


def test_heuristic_schedule_kill_switch_and_cutoff():
    env = make_domain("mountain_car_3d", 2, max_steps=50)
    agent = TDAgent(SPEC3, TDSettings(), 2, seed=0)
    heuristic = StateRuleHeuristic(mountain_car_3d_velocity_rules(), 5, "constant")
    schedule = HeuristicSchedule(xi=1.0, xi_decay=0.5, eta=100.0, kill_switch_bad_episodes=2, bad_return=-50)
    curves = run_learning(env, agent, 4, heuristic, schedule)
    assert curves.xi[0].tolist() == [1.0, 0.5, 0.25, 0.125]
    assert (curves.heuristic_fraction[:, :2] > 0).all()  # heuristic on for the first two (capped) episodes
    assert (curves.heuristic_fraction[:, 2:] == 0).all()  # then switched off


def test_agent_rejects_bad_states():
    agent = TDAgent(SPEC2, TDSettings(), 2, seed=0)
    ones = np.ones(2)
    with pytest.raises(ValueError, match="shape"):
        agent.start(np.ones(2, bool), np.zeros((2, 3)), None, "advantage", ones, ones)
    with pytest.raises(ValueError, match="NaN"):
        agent.start(np.ones(2, bool), np.array([[np.nan, 0.0], [0.0, 0.0]]), None, "advantage", ones, ones)
    with pytest.raises(ValueError, match="unknown algorithm"):
        TDSettings(algorithm="dqn")


def test_float32_weights_as_in_the_authors_code():
    agent = TDAgent(SPEC2, TDSettings(alpha=0.5, lam=0.9, weight_dtype="float32"), 2, seed=0)
    curves = run_learning(make_domain("mountain_car_2d", 2, seed=0), agent, 3)
    assert agent.theta.dtype == np.float32 and agent.learners.q.dtype == np.float32
    assert curves.steps[:, 2].max() < curves.steps[:, 0].max()  # it learns
    with pytest.raises(ValueError, match="weight_dtype"):
        TDSettings(weight_dtype="float16")


def test_adaptive_credit_follows_its_equation_by_hand():
    """schedule docstring: c_k <- c_k + beta ((Q(s, a_c) - y_b) - c_k), y_b = delta + Q(s, b),
    w_k = clip(1 + c_k / kappa, 0, 1), xi_k = xi w_k; uses count followed decisions only."""
    from l3_agent.core.schedule import ScheduleState

    sched = ScheduleState(HeuristicSchedule(xi=0.8, credit="deviation", credit_rate=0.5, credit_tolerance=1.0,
                                            deviation=0.1), 1, 1)  # fmt: skip
    one, no, yes = np.ones(1, bool), np.zeros(1, bool), np.ones(1, bool)
    sched.note_cases(one, [0])
    sched.first_choices(one, no, yes, [-10.0], [-12.0])  # passed case 0 over: Q(a_c) -10, Q(b) -12
    sched.note_cases(one, [0])
    sched.credit(one, [-1.5], no, yes, [-10.0], [-5.0])  # y_b = -13.5: sample 3.5 -> c = 1.75
    assert sched.arrays.credit[0, 0] == pytest.approx(1.75) and sched.xi_now[0] == pytest.approx(0.8)
    sched.note_cases(one, [0])
    sched.credit(one, [-1.0], yes, no, [-10.0], [-10.0])  # y_b = -6: sample -4 -> c = -1.125
    assert sched.arrays.credit[0, 0] == pytest.approx(-1.125)
    sched.note_cases(one, [0])
    assert sched.xi_now[0] == 0.0  # w = clip(1 - 1.125, 0, 1)
    sched.note_cases(one, [-1])
    assert sched.xi_now[0] == pytest.approx(0.8)  # no case: the schedule's xi
    sched.credit(one, [-1.0], no, no, [0.0], [0.0])  # the followed decision above is counted
    sched.end_episodes(one, [-42.0])
    stats = sched.statistics()
    assert stats.uses.tolist() == [1] and stats.episodes_used.tolist() == [1]
    assert stats.mean_return_after_use[0] == -42.0 and stats.weight[0] == 0.0
    with pytest.raises(ValueError, match="credit rule"):
        HeuristicSchedule(credit="td")


class RestartingCorridor:
    """One trial, one action: from 0.5 a fall (reward -1) restarts the trial at 5.5 inside the
    episode; from there 6.5 (-1), then +1 as the 3-step episode is truncated at 7.5."""

    num_trials = 1

    def reset(self, seed=None):
        from l3_sim.core.domain import ResetResult

        self.k = 0
        return ResetResult(np.array([[0.5]]))

    def step(self, actions):
        from l3_sim.core.domain import StepResult

        self.k += 1
        final, state, reward = {1: (1.5, 5.5, -1.0), 2: (6.5, 6.5, -1.0), 3: (7.5, 0.5, 1.0)}[self.k]
        if self.k == 3:
            self.k = 0
        no = np.zeros(1, dtype=bool)
        return StepResult(np.array([[state]]), np.array([[final]]), np.array([reward]), no, no | (final == 7.5))


@pytest.mark.parametrize(
    ("restart_return", "expected"),
    [
        # episode 1: delta_A = -1 + 0.9 Q(B) - Q(A) = -1 -> A = -0.5; B: -1 -> -0.5; D: +1 -> 0.5.
        # episode 2: delta_A = -1 + 0.9 (-0.5) - (-0.5) = -0.95 -> A = -0.975;
        # delta_B = -1 + 0.9 (0.5) + 0.5 = -0.05 -> B = -0.525; delta_D = 1 - 0.5 -> D = 0.75
        ("episode", {0.5: -0.975, 5.5: -0.525, 6.5: 0.75}),
        # the restart ends the attempt: delta_A = -1 - Q(A): -1 -> -0.5, then -0.5 -> A = -0.75
        ("attempt", {0.5: -0.75, 5.5: -0.525, 6.5: 0.75}),
    ],
)
def test_the_return_across_a_restart_by_hand(restart_return, expected):
    """runner docstring: with ``episode`` the transition into a restart bootstraps at the new
    start, r + gamma max_b Q(s_restart, b); with ``attempt`` it is terminal (alpha 0.5, gamma 0.9,
    Q-learning, one action, one tiling of width 1: each state its own tile, theta = 0 at start)."""
    spec = TileCoderSpec(1, 4096, (1.0,), 1)
    tiles = features(spec, np.array([[0.5], [1.5], [5.5], [6.5], [7.5]]))[:, 0, 0]
    assert len(set(tiles.tolist())) == 5  # no two states share a tile
    agent = TDAgent(spec, TDSettings(algorithm="q_learning", alpha=0.5, gamma=0.9), 1, seed=0)
    curves = run_learning(RestartingCorridor(), agent, 2, restart_return=restart_return)
    assert curves.returns.tolist() == [[-1.0, -1.0]] and curves.steps.tolist() == [[3, 3]]  # the episode goes on
    got = {s: float(agent.q_values(np.array([[s]]), 0)[0, 0]) for s in expected}
    assert got == pytest.approx(expected, abs=1e-12)
    assert agent.q_values(np.array([[1.5]]), 0)[0, 0] == 0.0  # the fall's state is never learned from
    with pytest.raises(ValueError, match="restart_return"):
        run_learning(RestartingCorridor(), agent, 1, restart_return="goal")


class TwoStepCorridor:
    """One trial, two actions: 0.5 -> 1.5 (reward -1) -> the end at 2.5 (reward -1), whatever
    the action; the next episode starts at 0.5 again."""

    num_trials = 1

    def reset(self, seed=None):
        from l3_sim.core.domain import ResetResult

        self.k, self.actions = 0, []
        return ResetResult(np.array([[0.5]]))

    def step(self, actions):
        from l3_sim.core.domain import StepResult

        self.actions.append(int(actions[0]))
        self.k = self.k % 2 + 1
        end = self.k == 2
        final = 2.5 if end else 1.5
        state = 0.5 if end else 1.5
        return StepResult(np.array([[state]]), np.array([[final]]), np.array([-1.0]), np.array([end]),
                          np.zeros(1, dtype=bool))  # fmt: skip


def test_case_seeded_values_by_hand():
    """td docstring: with a given prior Q(s, a) = theta . phi(s, a) + Phi(s, a), the weights
    starting at 0 (Q-learning, alpha 0.5, gamma 0.9, one tiling of width 1). Phi(0.5) = (-10,
    -11), Phi(1.5) = (-5, -6). Episode 1: a = 0 at 0.5 (Q = Phi); delta = -1 + 0.9 (-5) + 10 =
    4.5 -> theta(0.5, 0) = 2.25; at 1.5 a = 0, delta = -1 + 5 = 4 (the end) -> theta(1.5, 0) = 2.
    Episode 2: Q(0.5) = (-7.75, -11): a = 0; delta = -1 + 0.9 (-3) + 7.75 = 4.05 -> 2.25 +
    2.025 = 4.275; Q(1.5) = (-3, -6): a = 0, delta = -1 + 3 = 2 -> 3."""
    spec = TileCoderSpec(1, 4096, (1.0,), 2)
    tiles = features(spec, np.array([[0.5], [1.5]]))[:, :, 0]
    assert len(set(tiles.ravel().tolist())) == 4  # no two (state, action) pairs share a tile
    from l3_agent.core.td import given_prior

    phi = {0.5: [-10.0, -11.0], 1.5: [-5.0, -6.0], 2.5: [0.0, 0.0]}
    agent = TDAgent(spec, TDSettings(algorithm="q_learning", alpha=0.5, gamma=0.9), 1, seed=0,
                    value_prior=given_prior(spec))  # fmt: skip
    env = TwoStepCorridor()
    run_learning(env, agent, 2, advice=lambda states, rows: np.array([phi[float(s[0])] for s in states]))
    assert env.actions == [0, 0, 0, 0]
    theta = agent.q_values(np.array([[0.5], [1.5]]), 0)  # the weights' part (the prior is the caller's)
    np.testing.assert_allclose(theta, [[4.275, 0.0], [3.0, 0.0]], rtol=0, atol=1e-12)
    with pytest.raises(ValueError, match="prior="):
        run_learning(TwoStepCorridor(), agent, 1)  # a given prior needs its advice
    plain = TDAgent(spec, TDSettings(algorithm="q_learning"), 1, seed=0)
    with pytest.raises(ValueError, match="given prior"):
        run_learning(TwoStepCorridor(), plain, 1, advice=lambda states, rows: np.zeros((len(states), 2)))
    with pytest.raises(ValueError, match="NaN"):
        run_learning(TwoStepCorridor(), agent, 1, advice=lambda states, rows: np.full((len(states), 2), np.nan))


def test_policy_reuse_follows_a_case_with_probability_psi_decaying_per_episode():
    """schedule docstring: where a case answers, the choice follows it (xi in force) with
    probability psi_e = reuse * reuse_decay ** e, else it is the learner's own (xi 0); the draws
    are each trial's own stream (seed, REUSE_STREAM), so trial 1 of a shard starting at trial 1
    draws as trial 1 of the whole job."""
    from l3_agent.core.rng import next_uniform, seed_streams
    from l3_agent.core.schedule import REUSE_STREAM, ScheduleState

    schedule = HeuristicSchedule(xi=1.0, xi_decay=1.0, kill_switch_bad_episodes=None, reuse=0.8, reuse_decay=0.5)
    sched = ScheduleState(schedule, 2, 1, seed=11)
    shard = ScheduleState(schedule, 1, 1, seed=11, first_trial=1)
    draws = seed_streams([11, REUSE_STREAM], 2)
    both = np.ones(2, dtype=bool)
    for episode in range(4):
        psi = 0.8 * 0.5**episode
        for _ in range(50):
            sched.note_cases(both, [0, 0])
            shard.note_cases(both[:1], [0])
            follows = [next_uniform(draws, i) < psi for i in range(2)]
            assert sched.xi_now.tolist() == [1.0 if f else 0.0 for f in follows]
            assert shard.xi_now[0] == sched.xi_now[1]
        sched.note_cases(both, [-1, -1])  # no case answers: no draw, the schedule's xi
        assert sched.xi_now.tolist() == [1.0, 1.0]
        sched.end_episodes(both, np.zeros(2))
        shard.end_episodes(both[:1], np.zeros(1))
        assert sched.arrays.psi.tolist() == pytest.approx([0.8 * 0.5 ** (episode + 1)] * 2)
    off = ScheduleState(HeuristicSchedule(), 1, 1, seed=11)
    off.note_cases(both[:1], [0])
    assert off.xi_now[0] == 1.0  # reuse 0: Eq. 3's choice, no draw
    with pytest.raises(ValueError, match="reuse"):
        HeuristicSchedule(reuse=1.5)
