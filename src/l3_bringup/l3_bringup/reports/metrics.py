"""Transfer metrics (Taylor & Stone 2009, as the paper computes them for Tables 2-3).

All inputs are per-trial learning curves ``returns`` of shape (trials, episodes).

* jumpstart: mean first-episode return minus the no-transfer learner's (± std over trials
  of the method's first-episode return);
* asymptotic performance: per trial the mean of the last ``window`` episodes; mean ± std
  over trials;
* total reward: sum over episodes of the mean curve;
* transfer ratio, > 1 when transfer helped: TotalReward(no transfer) / TotalReward(transfer)
  for the paper's negative (steps-to-goal) curves, TotalReward(transfer) / TotalReward(no
  transfer) for positive ones (goals per episode, Fig. 8);
* time to threshold: first 0-based episode whose trailing ``smoothing``-episode moving
  average of the mean curve reaches the threshold (None if never);
* per-episode two-sample Student t-test (scipy), with the two-sided 99 % critical value;
* asymptote against the baseline: Student's two-sample test of the per-trial asymptotes,
  one-sided ("is the method's asymptote worse?"), ``worse`` when p < 1 - confidence;
* significance horizon (what the paper reads off Figs. 4 and 9, "L3 is better than SARSA(λ)
  until episode 750"): the last significant episode before the first run of ``window``
  consecutive episodes whose |T| all stay at or below the critical value, never an episode
  that was not significant (``significant_until``). Taking
  the *last* crossing instead lets chance crossings late in a long run decide: at 99 % a
  1000-episode run of two equal learners crosses about 10 times.
"""

from __future__ import annotations

import warnings

import numpy as np
from scipy import stats


def trailing_mean(curve: np.ndarray, window: int) -> np.ndarray:
    c = np.cumsum(np.insert(np.asarray(curve, dtype=np.float64), 0, 0.0))
    idx = np.arange(1, len(curve) + 1)
    lo = np.maximum(idx - window, 0)
    return (c[idx] - c[lo]) / (idx - lo)


def time_to_threshold(returns: np.ndarray, threshold: float, window: int = 25) -> int | None:
    smooth = trailing_mean(returns.mean(axis=0), window)
    hit = np.flatnonzero(smooth >= threshold)
    return int(hit[0]) if len(hit) else None


def asymptotic(returns: np.ndarray, window: int = 100) -> tuple[float, float]:
    per_trial = returns[:, -window:].mean(axis=1)
    return float(per_trial.mean()), float(per_trial.std())


def asymptote_worse(method: np.ndarray, baseline: np.ndarray, window: int = 100, confidence: float = 0.99) -> dict:
    """One-sided Student t-test of the per-trial asymptotes: is ``method``'s lower (worse)?"""
    a, b = method[:, -window:].mean(axis=1), baseline[:, -window:].mean(axis=1)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # constant samples: t is nan or inf
        t, p = stats.ttest_ind(a, b, alternative="less")
    p = float(p) if np.isfinite(p) else (0.0 if a.mean() < b.mean() else 1.0)
    return {"t": float(t), "p": p, "worse": p < 1.0 - confidence, "confidence": confidence}


def total_reward(returns: np.ndarray) -> float:
    return float(returns.mean(axis=0).sum())


def t_test(a: np.ndarray, b: np.ndarray, confidence: float = 0.99) -> tuple[np.ndarray, float]:
    """|T| per episode of two sets of curves (trials, episodes) and the two-sided critical value,
    over the episodes both have (a run cut short, or read from a truncated bag, has fewer).

    T = (mean_a - mean_b) / (s_p sqrt(1/n_a + 1/n_b)) with the pooled standard deviation s_p
    (Student's two-sample test, scipy). Where both samples are constant (s_p = 0) the test is
    decided by the means: equal means give |T| = 0 (e.g. every trial capped in both), different
    means |T| = inf (certainly different).
    """
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    episodes = min(a.shape[1], b.shape[1])
    a, b = a[:, :episodes], b[:, :episodes]
    constant = (a.std(axis=0) == 0) & (b.std(axis=0) == 0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        t, _ = stats.ttest_ind(a, b, axis=0)
    differ = a.mean(axis=0) != b.mean(axis=0)
    t_abs = np.where(constant, np.where(differ, np.inf, 0.0), np.abs(np.nan_to_num(t)))
    df = a.shape[0] + b.shape[0] - 2
    return t_abs, float(stats.t.ppf(0.5 + confidence / 2, df))


def significant_until(t_abs: np.ndarray, critical: float, window: int = 25) -> int | None:
    """Last episode of the significant stretch: the last episode with |T| > ``critical`` before
    the first ``window`` consecutive episodes with |T| <= ``critical`` (a quiet stretch).

    Never an episode that was not significant: when no quiet stretch of ``window`` episodes
    occurs (the run is shorter than the window, or its quiet tail is), the stretch ends at the
    run's last significant episode. None when no episode before the first quiet stretch is
    significant (no difference at the start).
    """
    if window < 1:
        raise ValueError("window must be >= 1")
    significant = np.asarray(t_abs) > critical
    end = len(significant)
    if end >= window:
        quiet_runs = np.convolve((~significant).astype(np.int64), np.ones(window, dtype=np.int64), mode="valid")
        starts = np.flatnonzero(quiet_runs == window)
        if len(starts):
            end = int(starts[0])
    hits = np.flatnonzero(significant[:end])
    return int(hits[-1]) if len(hits) else None


def compare(a: np.ndarray, b: np.ndarray, confidence: float = 0.99, window: int = 25) -> dict:
    """How learner ``a`` differs from ``b`` per episode (curves (trials, episodes), any trial
    counts): ``until``, the ``significant_until`` episode of their |T|; ``ahead`` / ``behind``,
    how many significant episodes up to it had ``a``'s mean above / below ``b``'s."""
    t_abs, critical = t_test(a, b, confidence)
    until = significant_until(t_abs, critical, window)
    stretch = slice(0, 0 if until is None else until + 1)
    significant = (t_abs > critical)[stretch]
    episodes = len(t_abs)  # (the episodes both have)
    means = [np.asarray(c, dtype=np.float64)[:, :episodes].mean(axis=0) for c in (a, b)]
    above = (means[0] > means[1])[stretch]
    return {"until": until, "ahead": int((significant & above).sum()), "behind": int((significant & ~above).sum()),
            "critical_t": critical, "confidence": confidence, "window": int(window)}  # fmt: skip


def transfer_metrics(
    curves: dict[str, np.ndarray],
    baseline: str | None,
    *,
    asymptote_window: int = 100,
    smoothing_window: int = 25,
    thresholds: list[float] = (),
    significance_window: int = 25,
    confidence: float = 0.99,
) -> dict[str, dict]:
    """Per learner the metrics of the module docstring against ``baseline`` (no transfer).

    Non-baseline entries also carry ``significant_until_episode`` (``significant_until`` of
    their |T| curve against the baseline), the window and the critical value it used; the raw
    |T| curves are ``t_curves(curves, baseline)``. With ``baseline`` None (a bag that holds no
    episodes of it) the metrics against it (jumpstart, transfer ratio, significance) are None.
    """
    if baseline is not None and baseline not in curves:
        raise ValueError(f"baseline {baseline!r} is not among the algorithms {list(curves)}")
    base = None if baseline is None else curves[baseline]
    out: dict[str, dict] = {}
    for label, returns in curves.items():
        returns = np.asarray(returns, dtype=np.float64)
        mean, std = asymptotic(returns, asymptote_window)
        total = total_reward(returns)
        relative = base is not None and label != baseline
        entry = {
            "first_episode": float(returns[:, 0].mean()),
            "jumpstart": float(returns[:, 0].mean() - base[:, 0].mean()) if relative else None,
            "jumpstart_std": float(returns[:, 0].std()) if relative else None,
            "asymptotic_performance": mean,
            "asymptotic_performance_std": std,
            "total_reward": total,
            "transfer_ratio": float(_ratio(total_reward(base), total)) if relative else None,
            "time_to_threshold": {str(int(t)): time_to_threshold(returns, t, smoothing_window) for t in thresholds},
            "trials": int(returns.shape[0]),
            "episodes": int(returns.shape[1]),
        }
        if relative:
            t_abs, critical = t_test(returns, base, confidence)
            entry["significant_until_episode"] = significant_until(t_abs, critical, significance_window)
            entry["asymptote_vs_baseline"] = asymptote_worse(returns, base, asymptote_window, confidence)
            entry["significance"] = {
                "window": int(significance_window),
                "confidence": confidence,
                "critical_t": critical,
            }
        out[label] = entry
    return out


def _ratio(base_total: float, total: float) -> float:
    """Transfer ratio, > 1 when the transfer learner did better (see the module docstring)."""
    if base_total < 0:
        return base_total / total
    return total / base_total if base_total else float("inf") if total > 0 else 1.0


def t_curves(curves: dict[str, np.ndarray], reference: str | None, confidence: float = 0.99) -> dict[str, np.ndarray]:
    """|T| per episode of every other learner against ``reference`` (the curves of Figs. 4, 9);
    none with ``reference`` None (a run with ``baseline: null``)."""
    if reference is None:
        return {}
    return {k: t_test(v, curves[reference], confidence)[0] for k, v in curves.items() if k != reference}


def _pm(value, std, scale=1.0, digits=0) -> str:
    if value is None:
        return "–"
    text = f"{value / scale:.{digits}f}"
    return text if std is None else f"{text} ± {std / scale:.{digits}f}"


def format_table2(metrics: dict[str, dict], paper: dict[str, dict] | None = None) -> str:
    """Tables 2 and 3 side by side with the paper's numbers (if given).

    A paper row is printed under a learner only when the run has the paper's size
    (``PAPER_SIZE``: trials, episodes); otherwise a last line says what size the paper's rows
    are for instead of setting a small run's numbers beside them. Curves of counts (``curve``
    ``goals`` in the entries: the humanoid's goals per episode) print with one decimal and
    unscaled totals.
    """
    thresholds = list(next(iter(metrics.values()))["time_to_threshold"])
    counts = any(m.get("curve") == "goals" for m in metrics.values())
    scale, digits = (1.0, 1) if counts else (1000.0, 0)
    total = "Total" if counts else "Total (×10³)"
    head = ["Algorithm", "Jumpstart", "Asymptotic", total, "Transfer ratio", *(f"ToT {t}" for t in thresholds)]
    rows = [head]
    skipped = []
    for label, m in metrics.items():
        rows.append(
            [
                label,
                _pm(m["jumpstart"], m["jumpstart_std"], digits=digits),
                _pm(m["asymptotic_performance"], m["asymptotic_performance_std"], digits=digits),
                _pm(m["total_reward"], None, scale),
                _pm(m["transfer_ratio"], None, digits=2),
                *("–" if m["time_to_threshold"][t] is None else str(m["time_to_threshold"][t]) for t in thresholds),
            ]
        )
        if not (paper and label in paper):
            continue
        if (m["trials"], m["episodes"]) != PAPER_SIZE:
            skipped.append((m["trials"], m["episodes"]))
            continue
        p = paper[label]
        rows.append(
            [
                f"  paper {label}",
                p.get("jumpstart", "–"),
                p.get("asymptotic", "–"),
                p.get("total", "–"),
                p.get("transfer_ratio", "–"),
                *(str(v) for v in p.get("time_to_threshold", ["–"] * len(thresholds))),
            ]
        )
    widths = [max(len(str(r[i])) for r in rows) for i in range(len(head))]
    lines = ["  ".join(str(c).ljust(w) for c, w in zip(r, widths, strict=True)) for r in rows]
    lines.insert(1, "  ".join("-" * w for w in widths))
    if skipped:
        trials, episodes = skipped[0]
        lines.append(
            f"(paper rows not shown: the paper's are for {PAPER_SIZE[0]} trials x {PAPER_SIZE[1]} episodes, "
            f"this run has {trials} x {episodes})"
        )
    return "\n".join(lines)


# Paper (AIJ 2015) Tables 2 and 3, for side-by-side printing; they are for 30 trials x 1000 episodes.
PAPER_SIZE = (30, 1000)
PAPER_TABLE2 = {
    "SARSA(λ)": {
        "jumpstart": "–",
        "asymptotic": "-287 ± 16",
        "total": "-1091",
        "transfer_ratio": "–",
        "time_to_threshold": [33, 77, 140, 508, 868],
    },
    "HA-SARSA(λ)": {
        "jumpstart": "455 ± 397",
        "asymptotic": "-205 ± 24",
        "total": "-692",
        "transfer_ratio": "1.57",
        "time_to_threshold": [6, 17, 49, 256, 709],
    },
    "L3-SARSA(λ)": {
        "jumpstart": "4600 ± 60",
        "asymptotic": "-250 ± 27",
        "total": "-381",
        "transfer_ratio": "2.86",
        "time_to_threshold": [0, 0, 0, 0, 0],
    },
}
