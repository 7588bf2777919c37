"""Transfer metrics on curves whose values are known by construction."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from l3_bringup.reports.metrics import (
    PAPER_TABLE2,
    format_table2,
    significant_until,
    t_test,
    time_to_threshold,
    trailing_mean,
    transfer_metrics,
)


def test_trailing_mean_and_time_to_threshold():
    curve = np.array([-10.0, -8, -6, -4, -2])
    np.testing.assert_allclose(trailing_mean(curve, 2), [-10, -9, -7, -5, -3])
    returns = np.tile(curve, (3, 1))
    assert time_to_threshold(returns, -7, window=2) == 2
    assert time_to_threshold(returns, -10, window=2) == 0
    assert time_to_threshold(returns, -1, window=2) is None


def test_transfer_metrics_paper_conventions():
    base = np.full((4, 200), -1000.0)
    base[:, 0] = -5000
    fast = np.full((4, 200), -250.0)
    fast[:, 0] = [-400, -300, -500, -400]
    m = transfer_metrics({"SARSA(λ)": base, "L3": fast}, "SARSA(λ)", asymptote_window=100, thresholds=[-400])
    assert m["L3"]["jumpstart"] == pytest.approx(4600)
    assert m["L3"]["jumpstart_std"] == pytest.approx(np.std([-400, -300, -500, -400]))
    assert m["L3"]["asymptotic_performance"] == -250
    assert m["SARSA(λ)"]["total_reward"] == pytest.approx(-5000 - 199 * 1000)
    assert m["L3"]["transfer_ratio"] == pytest.approx(m["SARSA(λ)"]["total_reward"] / m["L3"]["total_reward"])
    assert m["L3"]["time_to_threshold"] == {"-400": 0}
    assert m["SARSA(λ)"]["jumpstart"] is None
    with pytest.raises(ValueError, match="baseline"):
        transfer_metrics({"L3": fast}, "SARSA(λ)")


def test_t_test_matches_scipy_and_handles_constant_episodes():
    from scipy import stats

    rng = np.random.default_rng(0)
    a, b = rng.normal(0, 1, (30, 5)), rng.normal(1, 1, (30, 5))
    a[:, 0] = b[:, 0] = -5000
    t_abs, critical = t_test(a, b)
    assert t_abs[0] == 0
    assert t_abs[1] == pytest.approx(abs(stats.ttest_ind(a[:, 1], b[:, 1]).statistic))
    assert critical == pytest.approx(stats.t.ppf(0.995, 58))


def test_constant_samples_with_different_means_are_significant():
    a, b = np.full((30, 3), -5000.0), np.full((30, 3), -5000.0)
    b[:, 1] = -400.0  # every trial of b at -400, of a at -5000: no variance, surely different
    t_abs, critical = t_test(a, b)
    assert t_abs[0] == 0 and t_abs[2] == 0
    assert t_abs[1] == np.inf > critical


def test_significant_until_reads_the_crossover_of_a_known_curve():
    critical = 2.0
    t_abs = np.zeros(100)
    t_abs[:40] = 5.0  # different for episodes 0..39
    t_abs[70] = t_abs[90] = 9.0  # two late chance crossings
    assert significant_until(t_abs, critical, window=10) == 39
    assert significant_until(t_abs, critical, window=25) == 39
    # a quiet stretch shorter than the window does not end the significant part
    gap = t_abs.copy()
    gap[20:28] = 0.0
    assert significant_until(gap, critical, window=10) == 39
    assert significant_until(gap, critical, window=5) == 19
    assert significant_until(np.zeros(50), critical) is None  # never different
    assert significant_until(np.full(50, 3.0), critical) == 49  # different to the end
    # a quiet tail shorter than the window ends the stretch at the last significant episode
    assert significant_until(np.r_[np.full(40, 3.0), np.zeros(10)], critical, window=25) == 39
    with pytest.raises(ValueError, match="window"):
        significant_until(t_abs, critical, window=0)


def test_significant_until_never_names_an_episode_that_was_not_significant():
    """The two cases of a short run: the horizon is a significant episode, not the run's end."""
    critical = 2.0
    only_first = np.r_[5.0, np.zeros(19)]  # 20 episodes, only episode 0 significant
    assert significant_until(only_first, critical, window=25) == 0
    early = np.r_[np.full(16, 5.0), np.zeros(24)]  # 40 episodes, significant in 0-15 only
    assert significant_until(early, critical, window=25) == 15
    assert significant_until(np.zeros(20), critical, window=25) is None


def test_significant_until_a_long_run_ends_where_the_difference_ends():
    """400 episodes of 30 trials (Fig. 9's size): two learners whose means differ by 2 std
    until episode 349 and are equal after it. The horizon lands at the end of the difference,
    unless a chance crossing follows within the window (then the stretch runs on to it: a
    significant episode, never one that was not)."""
    rng = np.random.default_rng(3)
    gap = np.where(np.arange(400) < 350, 2.0, 0.0)
    found = []
    for _ in range(20):
        a, b = rng.normal(gap, 1.0, (30, 400)), rng.normal(0.0, 1.0, (30, 400))
        t_abs, critical = t_test(a, b, 0.99)
        until = significant_until(t_abs, critical, window=25)
        assert until >= 349 and t_abs[until] > critical
        found.append(until)
    assert found.count(349) >= 16, found  # at 99 %, a crossing within 25 episodes is rare


def test_significance_is_not_decided_by_late_chance_crossings():
    """Two learners that differ only in episodes 0-99 of 1000 (the issue's simulation): the
    horizon lands near 100, not where the last chance crossing happens to fall (~920)."""
    rng = np.random.default_rng(7)
    found = []
    for _ in range(200):
        a = rng.normal(0.0, 1.0, (30, 1000))
        b = rng.normal(0.0, 1.0, (30, 1000))
        b[:, :100] += 2.0
        m = transfer_metrics({"base": a, "L3": b}, "base")
        found.append(m["L3"]["significant_until_episode"])
    found = np.array(found)
    assert np.median(found) == pytest.approx(99, abs=3)
    assert (found < 200).mean() >= 0.95
    assert m["L3"]["significance"]["window"] == 25
    assert m["L3"]["significance"]["critical_t"] == pytest.approx(stats.t.ppf(0.995, 58))


def _metrics(trials: int, episodes: int) -> dict:
    base = np.full((trials, episodes), -1000.0)
    fast = np.full((trials, episodes), -250.0)
    return transfer_metrics(
        {"SARSA(λ)": base, "L3-SARSA(λ)": fast}, "SARSA(λ)", thresholds=[-4000, -3000, -2000, -1000, -400]
    )


def test_paper_rows_only_beside_a_run_of_the_papers_size():
    small = format_table2(_metrics(5, 100), PAPER_TABLE2)
    assert "paper L3-SARSA(λ)" not in small and "2.86" not in small
    assert small.splitlines()[-1] == (
        "(paper rows not shown: the paper's are for 30 trials x 1000 episodes, this run has 5 x 100)"
    )
    full = format_table2(_metrics(30, 1000), PAPER_TABLE2)
    assert "paper L3-SARSA(λ)" in full and "2.86" in full and "not shown" not in full


def test_transfer_ratio_is_above_one_when_transfer_helps_for_positive_and_negative_curves():
    steps_base, steps_fast = np.full((3, 10), -1000.0), np.full((3, 10), -250.0)
    goals_base, goals_more = np.full((3, 10), 2.0), np.full((3, 10), 5.0)
    negative = transfer_metrics({"base": steps_base, "L3": steps_fast}, "base")
    positive = transfer_metrics({"base": goals_base, "L3": goals_more}, "base")
    assert negative["L3"]["transfer_ratio"] == pytest.approx(4.0)  # the paper's -1091 / -381 form
    assert positive["L3"]["transfer_ratio"] == pytest.approx(2.5)  # 50 goals / 20 goals


def test_asymptote_worse_is_a_one_sided_test_of_the_per_trial_asymptotes():
    from l3_bringup.reports.metrics import asymptote_worse

    rng = np.random.default_rng(0)
    base = rng.normal(-285, 50, (30, 200))
    worse = rng.normal(-372, 10, (30, 200))
    a, b = worse[:, -100:].mean(axis=1), base[:, -100:].mean(axis=1)
    expected = stats.ttest_ind(a, b, alternative="less").pvalue
    out = asymptote_worse(worse, base, 100)
    assert out["p"] == pytest.approx(expected) and out["worse"]
    assert not asymptote_worse(base, worse, 100)["worse"]  # better is not worse
    capped = np.full((5, 10), -5000.0)
    assert not asymptote_worse(capped, capped.copy(), 5)["worse"]  # equal constants: p = 1
    assert asymptote_worse(capped, capped + 1, 5)["worse"]  # constant and lower: certainly worse


def test_the_goals_tables_say_what_the_jumpstart_is():
    """The jumpstart is the lead over the baseline's first episode, not the first episode: a
    learner that scores 113.6 in its first episode over a baseline's 14.6 jumps 99.0."""
    from l3_bringup.commands.reproduce import _goals_table
    from l3_bringup.reports.metrics import transfer_metrics
    from l3_bringup.reports.results import _learner_table

    curves = {"Q-learning": np.array([[14.0, 40.0], [15.2, 44.0]]), "L3": np.array([[113.0, 120.0], [114.2, 118.0]])}
    metrics = transfer_metrics(curves, "Q-learning", asymptote_window=1)
    for m in metrics.values():
        m["curve"] = "goals"
    assert metrics["L3"]["first_episode"] == pytest.approx(113.6) and metrics["L3"]["jumpstart"] == pytest.approx(99.0)
    doc = {**metrics, "run": {"algorithms": list(curves), "baseline": "Q-learning"}}
    for table in (_goals_table(doc), _learner_table(doc)):
        head, _, *rows = table.splitlines()
        assert "first-episode goals" in head and "jumpstart (over Q-learning's first episode)" in head
        l3 = [c.strip() for c in rows[1].split("|")]
        assert "113.6" in l3[2] or "113.6" in l3[3]
        assert any(c.startswith(("+99.0", "99.0")) for c in l3)
