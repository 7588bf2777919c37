"""Transfer metrics on curves whose values are known by construction."""

from __future__ import annotations

import numpy as np
import pytest

from l3_bringup.metrics import t_test, time_to_threshold, trailing_mean, transfer_metrics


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
