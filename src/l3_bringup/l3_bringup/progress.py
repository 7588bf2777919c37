"""Progress bars for long runs (tqdm on stderr, one line per learner)."""

from __future__ import annotations

import os
import sys
from pathlib import Path

from tqdm import tqdm

_TOLD: list[str] = []  # the cold-cache notice, once per process


def cold_cache_notice(environ: dict | None = None) -> str | None:
    """The line the first progress bar of a process prints when numba's on-disk cache
    (``NUMBA_CACHE_DIR``) holds no compiled kernel yet: the first episodes then wait for the
    kernels to compile. None when a kernel is cached or no on-disk cache is configured."""
    environ = os.environ if environ is None else environ
    cache = environ.get("NUMBA_CACHE_DIR")
    if not cache or any(Path(cache).rglob("*.nbi")):
        return None
    return (f"l3: compiling the learning kernels (numba, once for this checkout: a few minutes on a first run, "
            f"the progress bars wait meanwhile); cached in {cache}")  # fmt: skip


class EpisodeProgress:
    """Counts finished episodes; ``update`` accepts an ``EpisodeBatch`` from the runner."""

    def __init__(self, label: str, total: int, *, enabled: bool = True, position: int = 0):
        notice = cold_cache_notice() if enabled and not _TOLD else None
        if notice:  # said when the work starts: a run refused for its settings compiles nothing
            _TOLD.append(notice)
            print(notice, file=sys.stderr, flush=True)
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
