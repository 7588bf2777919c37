"""Trial shards (l3_bringup.experiments.shards): any split of a job's trials, run apart and
joined in trial order, is the whole job's run to the bit; the store keeps shards for a resume."""

from __future__ import annotations

import numpy as np
import pytest

from l3_agent.core.td import TDAgent, TDSettings
from l3_agent.core.tile_coding import TileCoderSpec
from l3_bringup.experiments.shards import (
    Shard,
    ShardStore,
    join,
    kept_trial,
    run_shard,
    shard_job,
    split_trials,
)
from l3_sim.core import make_domain


def mountain_car_experiment():
    from l3_bringup.experiments.settings import Experiment, load_experiment

    return Experiment(load_experiment("mountain_car", {
        "trials": 5, "seed": 7,
        "source": {"episodes": 8, "domain_options": {"max_steps": 1500}},
        "casebase": {"num_cases": 60},
        "mapping": {"iterations": 50_000, "parallel": 500},
        "target": {"episodes": 5, "domain_options": {"max_steps": 800}},
    }))  # fmt: skip


def test_split_trials_gives_consecutive_blocks_whose_sizes_differ_by_at_most_one():
    assert split_trials(7, 3) == [Shard(0, 3), Shard(3, 2), Shard(5, 2)]
    assert split_trials(2, 5) == [Shard(0, 1), Shard(1, 1)]  # never an empty shard
    assert split_trials(4, 1) == [Shard(0, 4)]
    with pytest.raises(ValueError, match=">= 1"):
        split_trials(0, 2)


@pytest.mark.parametrize("name", ["mountain_car_3d", "acrobot", "humanoid", "gym:CartPole-v1"])
def test_a_domain_of_trials_k_on_moves_as_those_trials_of_the_whole_domain(name):
    """Random actions on 4 trials, and on worlds of trials 0-1, 2 and 3: the same states and
    rewards at every step (the humanoid's robots stand at their places in the whole world)."""
    whole = make_domain(name, 4, 11)
    parts = [make_domain(name, 2, 11), make_domain(name, 1, 11, first_trial=2), make_domain(name, 1, 11, first_trial=3)]
    rng = np.random.default_rng(0)
    for _ in range(150 if name == "humanoid" else 400):
        actions = rng.integers(0, len(whole.action_names), 4)
        full = whole.step(actions)
        split = [parts[0].step(actions[:2]), parts[1].step(actions[2:3]), parts[2].step(actions[3:])]
        np.testing.assert_array_equal(np.concatenate([s.states for s in split]), full.states)
        np.testing.assert_array_equal(np.concatenate([s.rewards for s in split]), full.rewards)
    for env in (whole, *parts):
        getattr(env, "close", lambda: None)()


def test_first_trial_is_checked():
    with pytest.raises(ValueError, match="first_trial"):
        make_domain("acrobot", 2, 0, first_trial=-1)


def test_learners_of_trials_k_on_start_as_those_of_the_whole_agent():
    """Random initial weights and the per-trial xorshift streams of learners 3..5 are rows
    3..5 of a 6-learner agent's."""
    spec = TileCoderSpec(num_tilings=4, tile_widths=(0.5, 0.5), num_actions=3, memory_size=512)
    settings = TDSettings(initial_weight_noise=0.1)
    whole, part = TDAgent(spec, settings, 6, 5), TDAgent(spec, settings, 3, 5, first_trial=3)
    np.testing.assert_array_equal(part.theta, whole.theta[3:])
    np.testing.assert_array_equal(part.learners.rng, whole.learners.rng[3:])
    assert np.unique(whole.theta[:, 0]).size == 6  # the rows differ: the check above can fail


def test_shard_job_keeps_only_the_case_builds_whose_trial_it_holds():
    exp = mountain_car_experiment()
    job = exp.source_job(exp.constructions())
    assert kept_trial(job) == 4  # the last trial builds the cases (trial -1)
    head, tail = shard_job(job, Shard(0, 3)), shard_job(job, Shard(3, 2))
    assert head.build_cases == () and (head.trials, head.first_trial) == (3, 0)
    assert [b.trial for b in tail.build_cases] == [1] * len(job.build_cases) and tail.first_trial == 3
    with pytest.raises(ValueError, match="not within"):
        shard_job(job, Shard(3, 3))


@pytest.mark.parametrize("count", [1, 2, 3])
def test_a_source_job_in_shards_joins_into_the_whole_run(count):
    """Curves, the case samples (states and Q of the case trial) and the kept weights."""
    from l3_bringup.experiments.inprocess import run_job

    exp = mountain_car_experiment()
    job = exp.source_job(exp.constructions())
    whole = run_job(job, workers=1)
    joined = join(job, [run_shard(job, shard) for shard in reversed(split_trials(job.trials, count))])
    for key in ("returns", "steps", "xi", "heuristic_fraction"):
        np.testing.assert_array_equal(getattr(joined.curves, key), getattr(whole.curves, key))
    assert len(joined.case_samples) == len(whole.case_samples) >= 1
    for (b1, s1, v1), (b2, s2, v2) in zip(joined.case_samples, whole.case_samples, strict=True):
        assert b1 == b2
        np.testing.assert_array_equal(s1, s2)
        np.testing.assert_array_equal(v1, v2)
    np.testing.assert_array_equal(joined.weights, whole.agent.theta[-1])


@pytest.fixture(scope="module")
def mountain_car_source():
    from l3_bringup.experiments import inprocess

    exp = mountain_car_experiment()
    source = inprocess.run_source(exp.source_job(exp.constructions()), "mountain_car_2d", progress=False, workers=1)
    s = exp.settings
    mapping = inprocess.run_mapping(s["mapping"], s["source"]["domain"], s["target"]["domain"], 9)
    return exp, source, mapping


@pytest.mark.parametrize("count", [2, 3])
def test_a_cases_target_job_in_shards_joins_into_the_whole_run_with_its_case_statistics(mountain_car_source, count):
    from l3_bringup.experiments.inprocess import run_job

    exp, source, mapping = mountain_car_source
    job = exp.target_job("L3-SARSA(λ)")
    case_base = {cb.name: cb for cb in source.case_bases.values()}[job.heuristic.case_base]
    whole = run_job(job, case_base, mapping.target_to_source, workers=1).curves
    parts = [run_shard(job, shard, case_base, mapping.target_to_source) for shard in split_trials(job.trials, count)]
    joined = join(job, parts).curves
    np.testing.assert_array_equal(joined.returns, whole.returns)
    np.testing.assert_array_equal(joined.heuristic_fraction, whole.heuristic_fraction)
    assert whole.cases is not None and whole.cases.uses.sum() > 0
    for key in ("uses", "episodes_used", "mean_return_after_use", "credit", "weight"):
        np.testing.assert_array_equal(getattr(joined.cases, key), getattr(whole.cases, key), err_msg=key)


def test_a_per_trial_cases_job_in_shards_takes_each_trials_own_case_base(mountain_car_source):
    """The shards of a job on per-trial case bases (as Ray runs it: the whole list sent, each
    shard taking its trials') join into the whole run; with the bases in another order the
    shards' trials learn otherwise (each really took its own)."""
    import dataclasses

    from l3_bringup.experiments.inprocess import run_job

    exp, source, mapping = mountain_car_source
    job = exp.target_job("L3-SARSA(λ)")
    job = dataclasses.replace(job, heuristic=dataclasses.replace(job.heuristic, per_trial=True))
    shared = {cb.name: cb for cb in source.case_bases.values()}[job.heuristic.case_base]
    own = [dataclasses.replace(shared, actions=(shared.actions + t) % 3) for t in range(job.trials)]
    whole = run_job(job, own, mapping.target_to_source, workers=1)
    parts = [run_shard(job, shard, own, mapping.target_to_source) for shard in split_trials(job.trials, 2)]
    for key in ("returns", "heuristic_fraction"):
        np.testing.assert_array_equal(getattr(join(job, parts).curves, key), getattr(whole.curves, key), err_msg=key)
    turned = run_job(job, own[::-1], mapping.target_to_source, workers=1)
    assert not np.array_equal(turned.agent.theta, whole.agent.theta)


def test_humanoid_shards_are_worlds_of_their_robots_and_join_into_the_whole_run():
    from l3_bringup.experiments.inprocess import run_job
    from l3_bringup.experiments.settings import Experiment, load_experiment

    exp = Experiment(
        load_experiment(
            "humanoid", {"trials": 3, "seed": 4, "target": {"episodes": 3, "domain_options": {"episode_s": 4.0}}}
        )
    )
    job = exp.target_job("HAQL")
    whole = run_job(job, workers=1).curves
    joined = join(job, [run_shard(job, s) for s in split_trials(3, 2)]).curves
    np.testing.assert_array_equal(joined.returns, whole.returns)
    np.testing.assert_array_equal(joined.steps, whole.steps)


def test_join_refuses_shards_that_leave_a_gap_or_overlap(mountain_car_source):
    exp, _, _ = mountain_car_source
    job = exp.target_job("SARSA(λ)")
    a, b = run_shard(job, Shard(0, 2)), run_shard(job, Shard(3, 2))
    with pytest.raises(ValueError, match="do not cover"):
        join(job, [a, b])
    with pytest.raises(ValueError, match="cover 2 of its 5"):
        join(job, [a])


def test_the_store_round_trips_a_shard_and_keys_it_by_the_job(tmp_path, mountain_car_source):
    exp, source, mapping = mountain_car_source
    job = exp.target_job("L3-SARSA(λ)")
    case_base = {cb.name: cb for cb in source.case_bases.values()}[job.heuristic.case_base]
    result = run_shard(job, Shard(1, 2), case_base, mapping.target_to_source)
    store = ShardStore(tmp_path / "shards")
    path = store.save("target", job, result)
    back = store.load("target", job, Shard(1, 2))
    np.testing.assert_array_equal(back.curves.returns, result.curves.returns)
    for key in ("uses", "episodes_used", "return_sum", "credit", "weight"):
        np.testing.assert_array_equal(getattr(back.curves.case_tallies, key), getattr(result.curves.case_tallies, key))
    other = exp.target_job("SARSA(λ)")
    assert store.load("target", other, Shard(1, 2)) is None  # another job's shard is not this one's
    path.write_bytes(b"not an npz")
    assert store.load("target", job, Shard(1, 2)) is None  # a damaged file: run the shard again


def test_compile_kernels_learns_any_experiment_at_its_smallest():
    """One trial, one episode per job: a case base taken from a later source trial, or one per
    trial, is taken from the one trial there is (the full run's kernels, the same types)."""
    from l3_bringup.experiments.settings import Experiment, load_experiment
    from l3_bringup.experiments.stages import compile_kernels

    for case_trial in (2, "per_trial"):
        compile_kernels(Experiment(load_experiment("demo", {"trials": 3, "source": {"case_trial": case_trial}})))
