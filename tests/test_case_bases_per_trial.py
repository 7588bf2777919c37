"""``source.case_trial: per_trial``: every target trial learns with a case base of its own, built
from the source trial of the same index (issue 33: the spread of the case-base draw)."""

from __future__ import annotations

import numpy as np
import pytest
from tiny import TINY

from l3_agent.core.job import case_base_names
from l3_bringup.experiments import inprocess
from l3_bringup.experiments.errors import SettingsError
from l3_bringup.experiments.settings import checked_experiment, deep_merge, load_experiment


def experiment(case_trial):
    return checked_experiment(load_experiment("mountain_car", deep_merge(TINY, {"source": {"case_trial": case_trial}})))


def test_each_trial_gets_a_case_base_from_its_own_source_trial():
    exp = experiment("per_trial")
    job = exp.source_job()
    result = inprocess.run_job(job)
    names = [build.name for build, _, _ in result.case_samples]
    assert names == ["mountain_car-argmax-trial0", "mountain_car-argmax-trial1"]
    (_, states0, values0), (_, states1, values1) = result.case_samples
    assert not np.array_equal(states0, states1)  # each drawn on a stream of its own
    for t, (states, values) in enumerate([(states0, values0), (states1, values1)]):
        np.testing.assert_array_equal(values, result.agent.q_values(states, t))  # trial t's own Q
    assert not np.array_equal(result.agent.q_values(states1, 0), values1)  # (the trials learned apart)

    source = inprocess.source_output(result.curves, result.case_samples, result.agent.theta[0], "mountain_car_2d",
                                     ("x", "x_dot"), ("left", "neutral", "right"))  # fmt: skip
    first, second = (source.case_bases[n] for n in names)
    assert not (np.array_equal(first.problems, second.problems) and np.array_equal(first.actions, second.actions))
    target = exp.target_job("L3-SARSA(λ)")
    assert target.heuristic.per_trial and case_base_names(target) == names
    assert [cb.name for cb in inprocess.job_case_bases(target, source.case_bases)] == names
    assert not exp.target_job("SARSA(λ)").heuristic.per_trial


def test_the_shared_case_base_is_unchanged_and_a_bad_case_trial_is_refused():
    job = experiment(-1).source_job()
    assert [b.name for b in job.build_cases] == ["mountain_car-argmax"] and job.build_cases[0].trial == -1
    with pytest.raises(SettingsError, match=r"source\.case_trial"):
        experiment("per-trial")


def test_a_missing_trial_case_base_is_named():
    exp = experiment("per_trial")
    with pytest.raises(ValueError, match="mountain_car-argmax-trial1"):
        inprocess.job_case_bases(exp.target_job("L3-SARSA(λ)"), {"mountain_car-argmax-trial0": object()})
