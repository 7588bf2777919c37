"""Per-trial schedule of the heuristic's influence (paper Sec. 3 and Fig. 7).

``xi`` (Eq. 3) and ``eta`` (Eq. 4) are multiplied by their decay factors at the end of every
episode. The heuristic is switched off for a trial from ``cutoff_episode`` on (Fig. 7c) and,
with ``kill_switch_bad_episodes`` set, once that many of its episodes returned
``<= bad_return`` (the authors' learn3D safeguard: 100 episodes at <= -4990, absent from the
paper).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit


@dataclass(frozen=True)
class HeuristicSchedule:
    xi: float = 1.0
    xi_decay: float = 0.999999  # code; paper's "decay of 1e-4" read as 0.9999
    eta: float = 1.0
    eta_decay: float = 1.0
    cutoff_episode: int | None = None
    kill_switch_bad_episodes: int | None = 100
    bad_return: float = -4990.0

    def rule(self) -> ScheduleRule:
        return ScheduleRule(
            float(self.xi_decay),
            float(self.eta_decay),
            -1 if self.cutoff_episode is None else int(self.cutoff_episode),
            -1 if self.kill_switch_bad_episodes is None else int(self.kill_switch_bad_episodes),
            float(self.bad_return),
        )


class ScheduleRule(NamedTuple):
    """``HeuristicSchedule`` for the kernels (-1: no cutoff, no kill switch)."""

    xi_decay: float
    eta_decay: float
    cutoff: int
    kill: int
    bad_return: float


class ScheduleArrays(NamedTuple):
    """Per-trial schedule state."""

    xi: np.ndarray
    eta: np.ndarray
    bad_episodes: np.ndarray
    episodes: np.ndarray


@njit(cache=True, inline="always")
def heuristic_on(i, st, rule):
    """Whether trial i still uses its heuristic (cutoff and kill switch not reached)."""
    if rule.cutoff >= 0 and st.episodes[i] >= rule.cutoff:
        return False
    return not (rule.kill >= 0 and st.bad_episodes[i] >= rule.kill)


@njit(cache=True, inline="always")
def end_episode(i, episode_return, st, rule):
    """Decay xi and eta of trial i, count a bad episode, advance its episode count."""
    st.xi[i] *= rule.xi_decay
    st.eta[i] *= rule.eta_decay
    if episode_return <= rule.bad_return:
        st.bad_episodes[i] += 1
    st.episodes[i] += 1


@njit(cache=True)
def _enabled_all(st, rule, out):
    for i in range(out.shape[0]):
        out[i] = heuristic_on(i, st, rule)


@njit(cache=True)
def _end_all(ended, returns, st, rule):
    for i in range(ended.shape[0]):
        if ended[i]:
            end_episode(i, returns[i], st, rule)


class ScheduleState:
    def __init__(self, schedule: HeuristicSchedule, num_trials: int):
        self.schedule = schedule
        self.rule = schedule.rule()
        self.arrays = ScheduleArrays(
            np.full(num_trials, float(schedule.xi)),
            np.full(num_trials, float(schedule.eta)),
            np.zeros(num_trials, dtype=np.int64),
            np.zeros(num_trials, dtype=np.int64),
        )

    @property
    def xi(self) -> np.ndarray:
        return self.arrays.xi

    @property
    def eta(self) -> np.ndarray:
        return self.arrays.eta

    @property
    def enabled(self) -> np.ndarray:
        out = np.empty(len(self.arrays.xi), dtype=np.bool_)
        _enabled_all(self.arrays, self.rule, out)
        return out

    def end_episodes(self, ended: np.ndarray, returns: np.ndarray) -> None:
        _end_all(np.asarray(ended, dtype=np.bool_), np.asarray(returns, dtype=np.float64), self.arrays, self.rule)
