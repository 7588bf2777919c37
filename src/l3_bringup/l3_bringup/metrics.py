"""Transfer metrics (Taylor & Stone 2009, as the paper computes them for Tables 2-3).

All inputs are per-trial learning curves ``returns`` of shape (trials, episodes).

* jumpstart: mean first-episode return minus the no-transfer learner's (± std over trials
  of the method's first-episode return);
* asymptotic performance: per trial the mean of the last ``window`` episodes; mean ± std
  over trials;
* total reward: sum over episodes of the mean curve;
* transfer ratio (paper convention): TotalReward(no transfer) / TotalReward(transfer);
* time to threshold: first 0-based episode whose trailing ``smoothing``-episode moving
  average of the mean curve reaches the threshold (None if never);
* per-episode two-sample Student t-test (scipy), with the two-sided 99 % critical value.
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


def total_reward(returns: np.ndarray) -> float:
    return float(returns.mean(axis=0).sum())


def t_test(a: np.ndarray, b: np.ndarray, confidence: float = 0.99) -> tuple[np.ndarray, float]:
    """|T| per episode of two sets of curves and the two-sided critical value.

    Episodes where both samples are constant (e.g. every trial capped) give T = 0.
    """
    constant = (a.std(axis=0) == 0) & (b.std(axis=0) == 0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        t, _ = stats.ttest_ind(a, b, axis=0)
    t = np.where(constant, 0.0, t)
    df = a.shape[0] + b.shape[0] - 2
    return np.abs(np.nan_to_num(t)), float(stats.t.ppf(0.5 + confidence / 2, df))


def transfer_metrics(
    curves: dict[str, np.ndarray],
    baseline: str,
    *,
    asymptote_window: int = 100,
    smoothing_window: int = 25,
    thresholds: list[float] = (),
) -> dict[str, dict]:
    if baseline not in curves:
        raise ValueError(f"baseline {baseline!r} is not among the algorithms {list(curves)}")
    base = curves[baseline]
    base_first = float(base[:, 0].mean())
    base_total = total_reward(base)
    out: dict[str, dict] = {}
    for label, returns in curves.items():
        returns = np.asarray(returns, dtype=np.float64)
        mean, std = asymptotic(returns, asymptote_window)
        total = total_reward(returns)
        entry = {
            "jumpstart": None if label == baseline else float(returns[:, 0].mean() - base_first),
            "jumpstart_std": None if label == baseline else float(returns[:, 0].std()),
            "asymptotic_performance": mean,
            "asymptotic_performance_std": std,
            "total_reward": total,
            "transfer_ratio": None if label == baseline else float(base_total / total),
            "time_to_threshold": {str(int(t)): time_to_threshold(returns, t, smoothing_window) for t in thresholds},
            "trials": int(returns.shape[0]),
            "episodes": int(returns.shape[1]),
        }
        if label != baseline:
            t_abs, critical = t_test(returns, base)
            above = np.flatnonzero(t_abs > critical)
            entry["significant_until_episode"] = int(above[-1]) if len(above) else None
        out[label] = entry
    return out


def _pm(value, std, scale=1.0, digits=0) -> str:
    if value is None:
        return "–"
    text = f"{value / scale:.{digits}f}"
    return text if std is None else f"{text} ± {std / scale:.{digits}f}"


def format_table2(metrics: dict[str, dict], paper: dict[str, dict] | None = None) -> str:
    """Tables 2 and 3 side by side with the paper's numbers (if given)."""
    thresholds = list(next(iter(metrics.values()))["time_to_threshold"])
    head = ["Algorithm", "Jumpstart", "Asymptotic", "Total (×10³)", "Transfer ratio", *(f"ToT {t}" for t in thresholds)]
    rows = [head]
    for label, m in metrics.items():
        rows.append(
            [
                label,
                _pm(m["jumpstart"], m["jumpstart_std"]),
                _pm(m["asymptotic_performance"], m["asymptotic_performance_std"]),
                _pm(m["total_reward"], None, 1000.0),
                _pm(m["transfer_ratio"], None, digits=2),
                *("–" if m["time_to_threshold"][t] is None else str(m["time_to_threshold"][t]) for t in thresholds),
            ]
        )
        if paper and label in paper:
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
    return "\n".join(lines)


# Paper (AIJ 2015) Tables 2 and 3, for side-by-side printing.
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
