"""Progress bars for long runs (tqdm on stderr, one line per learner)."""

from __future__ import annotations

import sys

from tqdm import tqdm


class EpisodeProgress:
    """Counts finished episodes; ``update`` accepts an ``EpisodeBatch`` from the runner."""

    def __init__(self, label: str, total: int, *, enabled: bool = True, position: int = 0):
        self._bar = tqdm(
            total=total,
            desc=label,
            unit="ep",
            position=position,
            leave=True,
            disable=not enabled,
            file=sys.stderr,
            dynamic_ncols=True,
            mininterval=0.5,
        )

    def update(self, batch) -> None:
        self._bar.update(len(batch.trials))
        if len(batch.returns):
            self._bar.set_postfix(last_return=f"{float(batch.returns.mean()):.0f}", refresh=False)

    def advance(self, episodes: int, last_return: float | None = None) -> None:
        self._bar.update(episodes)
        if last_return is not None:
            self._bar.set_postfix(last_return=f"{last_return:.0f}", refresh=False)

    def close(self) -> None:
        self._bar.close()

    def __enter__(self) -> EpisodeProgress:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
