"""Per-trial schedule of the heuristic's influence (paper Sec. 3 and Fig. 7).

``xi`` (Eq. 3) and ``eta`` (Eq. 4) are multiplied by their decay factors at the end of every
episode. The heuristic is switched off for a trial from ``cutoff_episode`` on (Fig. 7c) and,
with ``kill_switch_bad_episodes`` set, once that many of its episodes returned
``<= bad_return`` (the authors' learn3D safeguard: 100 episodes at <= -4990, absent from the
paper).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class HeuristicSchedule:
    xi: float = 1.0
    xi_decay: float = 0.999999  # code; paper's "decay of 1e-4" read as 0.9999
    eta: float = 1.0
    eta_decay: float = 1.0
    cutoff_episode: int | None = None
    kill_switch_bad_episodes: int | None = 100
    bad_return: float = -4990.0


class ScheduleState:
    def __init__(self, schedule: HeuristicSchedule, num_trials: int):
        self.schedule = schedule
        self.xi = np.full(num_trials, schedule.xi)
        self.eta = np.full(num_trials, schedule.eta)
        self.bad_episodes = np.zeros(num_trials, dtype=np.int64)
        self.episodes = np.zeros(num_trials, dtype=np.int64)

    @property
    def enabled(self) -> np.ndarray:
        s = self.schedule
        on = np.ones(len(self.xi), dtype=bool)
        if s.cutoff_episode is not None:
            on &= self.episodes < s.cutoff_episode
        if s.kill_switch_bad_episodes is not None:
            on &= self.bad_episodes < s.kill_switch_bad_episodes
        return on

    def end_episodes(self, ended: np.ndarray, returns: np.ndarray) -> None:
        s = self.schedule
        self.xi[ended] *= s.xi_decay
        self.eta[ended] *= s.eta_decay
        self.bad_episodes[ended & (returns <= s.bad_return)] += 1
        self.episodes[ended] += 1
