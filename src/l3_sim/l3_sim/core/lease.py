"""Who controls a simulator: one owner at a time, so two clients never reset each other's run.

``reset`` takes the lease (``take``), every ``step`` uses it (``use``), ``release`` gives it
up. Another owner may take it once the holder released it or left it idle for ``timeout_s``
(a controller that died frees its simulator after that long). Refusals are ``RuntimeError``
(a service answers FAILED_PRECONDITION) naming the holder and when the lease frees.
"""

from __future__ import annotations

import time
from collections.abc import Callable


class Lease:
    def __init__(self, timeout_s: float, clock: Callable[[], float] = time.monotonic):
        self.timeout_s = timeout_s
        self._clock = clock
        self.holder: str | None = None
        self._last_used = 0.0

    def _idle_s(self) -> float:
        return self._clock() - self._last_used

    def _refuse(self, owner: str, doing: str) -> None:
        idle = self._idle_s()
        raise RuntimeError(
            f"{doing} refused for owner {owner!r}: the simulator is leased to {self.holder!r} "
            f"(last used {idle:.1f} s ago; it frees on release or after {self.timeout_s:g} s idle)"
        )

    def take(self, owner: str) -> None:
        """Hold the lease for ``owner`` (a reset); refuse while another owner's lease is live."""
        if self.holder not in (None, owner) and self._idle_s() < self.timeout_s:
            self._refuse(owner, "reset")
        self.holder, self._last_used = owner, self._clock()

    def use(self, owner: str) -> None:
        """A step by ``owner``: allowed for the holder, or for anyone while nobody holds it."""
        if self.holder is not None and owner != self.holder:
            self._refuse(owner, "step")
        self._last_used = self._clock()

    def release(self, owner: str) -> None:
        """Give the lease up; releasing a free lease is a no-op, another owner's is refused."""
        if self.holder is not None and owner != self.holder:
            self._refuse(owner, "release")
        self.holder = None
