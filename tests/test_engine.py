"""The batch engine equals the lockstep reference runner, bit for bit, for every feature."""

from __future__ import annotations

import numpy as np
import pytest

from l3_agent.core.job import LearningJob, execute
from l3_bringup.experiments.engine import execute_batch, supports
from l3_casebase.core import CaseBase, retrieve
from l3_sim.core import make_domain

TILES_3D = {
    "num_tilings": 8,
    "memory_size": 8192,
    "num_actions": 5,
    "tile_widths": [0.2125, 0.0175, 0.2125, 0.0175],
    "input_order": [0, 2, 1, 3],
}


def job(**over) -> LearningJob:
    base = {
        "domain": "mountain_car_3d",
        "trials": 4,
        "episodes": 6,
        "seed": 3,
        "domain_options": {"max_steps": 300},
        "learner": {"algorithm": "sarsa_lambda", "alpha": 0.2, "lambda": 0.95},
        "tile_coding": TILES_3D,
    }
    base.update(over)
    return LearningJob.from_dict(base)


def case_base(seed: int = 0) -> CaseBase:
    rng = np.random.default_rng(seed)
    problems = rng.uniform([-1.2, -0.07], [0.6, 0.07], (300, 2))
    return CaseBase(
        "cb", "mountain_car_2d", ("x", "x_dot"), ("left", "neutral", "right"), problems, rng.integers(0, 3, 300),
        rng.normal(size=300),
    )  # fmt: skip


CASES = {
    "type": "cases",
    "similarity": "manhattan",
    "threshold": 0.1,
    "projections": [[0, 1], [2, 3]],
    "action_projection": [-1, 0, 0, 1, 1],
}
MAPPING = np.array([1, 0, 2, 0, 2])
TILES_2D = {"num_tilings": 4, "memory_size": 512, "num_actions": 3, "tile_widths": [0.2125, 0.0175]}
VALUE_TRANSFER = {  # value addition through both projections, random source weights
    "method": "value_addition",
    "projections": [[0, 1], [2, 3]],
    "action_maps": [[1, 0, 2, 1, 1], [1, 1, 1, 0, 2]],
    "weights": [[1.0, 0.9, 0.8, 0.2, 0.1], [1.0, 0.1, 0.3, 0.7, 1.2]],
    "source_tile_coding": TILES_2D,
    "source_weights": np.random.default_rng(5).uniform(-30.0, 0.0, 512).tolist(),
}

CONFIGS = {
    "sarsa_lambda": {},
    "q_lambda_epsilon": {"learner": {"algorithm": "q_lambda", "alpha": 0.2, "lambda": 0.9, "epsilon": 0.1}},
    "q_learning_uniform_starts": {
        "learner": {"algorithm": "q_learning", "alpha": 0.3, "epsilon": 0.05},
        "domain_options": {"max_steps": 200, "start": "uniform", "inelastic_walls": "both"},
    },
    "hand_coded_rules": {
        "heuristic": {"type": "hand_coded", "rules": "mountain_car_3d_velocity", "kind": "constant"},
        "schedule": {"eta": 1.0, "xi_decay": 0.9},
    },
    "cases_eq11_kill_switch": {
        "heuristic": CASES,
        "schedule": {"kill_switch_bad_episodes": 2, "bad_return": -250.0, "xi_decay": 0.95},
    },
    "sarsa_epsilon": {"learner": {"algorithm": "sarsa", "alpha": 0.2, "epsilon": 0.1}},
    "cases_euclidean_eta_decay": {
        "heuristic": {**CASES, "similarity": "euclidean", "threshold": 0.08},
        "schedule": {"eta": 2.0, "eta_decay": 0.7},
    },
    "cases_gaussian_cutoff": {
        "heuristic": {**CASES, "similarity": "gaussian", "threshold": 0.2},
        "schedule": {"cutoff_episode": 3},
    },
    "cases_adaptive_credit": {
        "heuristic": CASES,
        "schedule": {
            "credit": "deviation",
            "deviation": 0.2,
            "credit_rate": 0.2,
            "credit_tolerance": 0.5,
            "kill_switch_bad_episodes": None,
        },
    },
    "case_seeded_values": {"heuristic": {**CASES, "use": "values", "value_scale": 2.0, "value_margin": 0.5}},
    "case_seeded_values_matched": {"heuristic": {**CASES, "use": "values", "value_projections": "matched"}},
    "case_seeded_values_scope": {"heuristic": {**CASES, "use": "values", "value_reach": "scope"}},
    "case_seeded_values_matched_scope": {
        "heuristic": {**CASES, "use": "values", "value_projections": "matched", "value_reach": "scope"}
    },
    "case_seeded_values_and_choice": {"heuristic": {**CASES, "use": "both"}, "schedule": {"xi_decay": 0.9}},
    "case_seeded_values_gaussian": {
        "heuristic": {**CASES, "use": "values", "similarity": "gaussian", "threshold": 0.2}
    },
    "value_transfer": {"transfer": VALUE_TRANSFER},
    "value_transfer_with_cases": {"transfer": VALUE_TRANSFER, "heuristic": CASES},
}


@pytest.mark.parametrize("name", list(CONFIGS))
def test_engine_equals_lockstep_runner(name):
    j = job(**CONFIGS[name])
    cb = case_base()
    options = j.domain_options
    if j.heuristic.type == "cases":
        cb.scopes = np.broadcast_to([0.3, 0.03], cb.problems.shape).copy()

        def retriever(states, projections=j.heuristic.projections, threshold=j.heuristic.threshold):
            return retrieve(cb, states, similarity=j.heuristic.similarity, threshold=threshold, projections=projections)
    else:
        retriever = None
    reference = execute(j, make_domain(j.domain, j.trials, j.seed, **options), retriever=retriever, mapping=MAPPING)
    env = make_domain(j.domain, j.trials, j.seed, **options)
    assert supports(env)
    batch = execute_batch(j, env, case_base=cb, mapping=MAPPING, threads=2)
    for key in ("returns", "steps", "xi", "heuristic_fraction"):
        np.testing.assert_array_equal(getattr(batch.curves, key), getattr(reference.curves, key), err_msg=key)
    np.testing.assert_array_equal(batch.agent.theta, reference.agent.theta)
    steers = j.heuristic.steers_choice
    if steers:
        assert batch.curves.heuristic_fraction.max() > 0  # the heuristic did steer
    if j.transfer.method != "none":  # the prior did steer
        without = job(**{k: v for k, v in CONFIGS[name].items() if k != "transfer"})
        plain = execute_batch(
            without, make_domain(j.domain, j.trials, j.seed, **options), case_base=cb, mapping=MAPPING
        )
        assert not np.array_equal(plain.agent.theta, batch.agent.theta)  # (the capped returns may agree)
    if j.heuristic.seeds_values:  # the seeded values did steer (with use: values, nothing of H was used)
        plain = execute_batch(job(), make_domain(j.domain, j.trials, j.seed, **options))
        assert not np.array_equal(plain.agent.theta, batch.agent.theta)
        if not steers:
            assert batch.curves.heuristic_fraction.max() == 0 and batch.curves.cases is None
        else:  # use: both, the values acted beside the heuristic
            choice = job(**{**CONFIGS[name], "heuristic": {**CONFIGS[name]["heuristic"], "use": "choice"}})
            alone = execute_batch(choice, make_domain(j.domain, j.trials, j.seed, **options), case_base=cb,
                                  mapping=MAPPING)  # fmt: skip
            assert not np.array_equal(alone.agent.theta, batch.agent.theta)
        if j.heuristic.value_reach == "nearest":  # the level beyond the scope acted
            scope = job(**{**CONFIGS[name], "heuristic": {**CONFIGS[name]["heuristic"], "value_reach": "scope"}})
            within = execute_batch(scope, make_domain(j.domain, j.trials, j.seed, **options), case_base=cb,
                                   mapping=MAPPING)  # fmt: skip
            assert not np.array_equal(within.agent.theta, batch.agent.theta)
    if steers and j.heuristic.type == "cases":
        ours, theirs = batch.curves.cases, reference.curves.cases
        k = len(theirs.uses)  # the runner's arrays stop at the largest case it retrieved
        assert ours.uses.sum() > 0 and (ours.uses[k:] == 0).all()
        for key in ("uses", "episodes_used", "mean_return_after_use", "credit", "weight"):
            np.testing.assert_array_equal(getattr(ours, key)[:k], getattr(theirs, key), err_msg=key)
        if j.schedule.credit != "none":
            assert np.nanmin(ours.weight) < 1.0 and np.isfinite(ours.credit).sum() > 0  # some case was tested


def test_engine_results_do_not_depend_on_threads_and_report_progress():
    j = job(heuristic=CASES, episodes=30)
    seen = []
    one = execute_batch(j, make_domain(j.domain, j.trials, j.seed, **j.domain_options), case_base=case_base(),
                        mapping=MAPPING, threads=1)  # fmt: skip
    two = execute_batch(j, make_domain(j.domain, j.trials, j.seed, **j.domain_options), case_base=case_base(),
                        mapping=MAPPING, threads=2, on_episodes=seen.append)  # fmt: skip
    np.testing.assert_array_equal(one.curves.returns, two.curves.returns)
    rows = np.concatenate([b.trials for b in seen])
    cols = np.concatenate([b.episodes for b in seen])
    assert sorted(zip(rows.tolist(), cols.tolist(), strict=True)) == [(i, e) for i in range(4) for e in range(30)]
    np.testing.assert_array_equal(np.concatenate([b.returns for b in seen]), two.curves.returns[rows, cols])


def test_engine_stops_when_asked_and_needs_a_case_base_for_cases():
    j = job(episodes=100)
    calls = []
    out = execute_batch(j, make_domain(j.domain, j.trials, j.seed, **j.domain_options),
                        should_stop=lambda: calls.append(1) or len(calls) > 1)  # fmt: skip
    assert (out.curves.steps[:, :25] > 0).all() and (out.curves.steps[:, 25:] == 0).all()
    with pytest.raises(ValueError, match="case retriever and an action mapping"):
        execute_batch(job(heuristic=CASES), make_domain("mountain_car_3d", 4, 3), mapping=MAPPING)


@pytest.mark.parametrize("use", ["choice", "values"])
def test_a_case_base_per_trial_is_each_trials_own(use):
    """``heuristic.per_trial``: trial t queries the t-th case base. Expected from the one-base
    path alone: trial t run by itself (a one-trial job at ``first_trial`` t, the shards' rule
    for the same streams) on case base t gives row t, in the engine and the lockstep runner."""
    import dataclasses

    spec = {**CASES, "case_base": "cb", "use": use}
    j = job(heuristic={**spec, "per_trial": True})
    bases = [dataclasses.replace(case_base(seed=t), name=f"cb-trial{t}") for t in range(j.trials)]
    for cb in bases:
        cb.scopes = np.broadcast_to([0.3, 0.03], cb.problems.shape).copy()

    def retriever_of(cb):
        def retriever(states, projections=j.heuristic.projections, threshold=0.1):
            return retrieve(cb, states, similarity="manhattan", threshold=threshold, projections=projections)

        return retriever

    def env_of(jb):
        return make_domain(jb.domain, jb.trials, jb.seed, first_trial=jb.first_trial, **jb.domain_options)

    batch = execute_batch(j, env_of(j), case_base=bases, mapping=MAPPING, threads=2)
    runner = execute(j, env_of(j), retriever=[retriever_of(cb) for cb in bases], mapping=MAPPING)
    np.testing.assert_array_equal(batch.curves.returns, runner.curves.returns)
    np.testing.assert_array_equal(batch.agent.theta, runner.agent.theta)
    for t, cb in enumerate(bases):
        alone = job(heuristic=spec, trials=1, first_trial=t)
        one = execute_batch(alone, env_of(alone), case_base=cb, mapping=MAPPING)
        np.testing.assert_array_equal(batch.curves.returns[t], one.curves.returns[0], err_msg=f"trial {t}")
        np.testing.assert_array_equal(batch.agent.theta[t], one.agent.theta[0], err_msg=f"trial {t}")
    shared = execute_batch(job(heuristic=spec), env_of(j), case_base=bases[0], mapping=MAPPING)
    assert not np.array_equal(shared.agent.theta[1:], batch.agent.theta[1:])  # the trials' own bases acted
    assert np.array_equal(shared.agent.theta[0], batch.agent.theta[0])
