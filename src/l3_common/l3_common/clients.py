"""Peers as if they were in-process cores: a simulator and a case base over services.

``SimClient`` implements the ``l3_sim.core.domain`` interface (reset/step, names, bounds), and
``step_async``, with which the lockstep runner overlaps its weight updates with the remote step;
``CaseRetriever`` is a callable returning a retrieval like ``l3_casebase.core.retrieve``.
Both speak one batched request per call (N trials / N problems).
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import yaml

from l3_common.arrays import flat, int32s, rows
from l3_common.caller import ServiceCaller
from l3_common.service import PeerUnavailable, RemoteError
from l3_msgs.srv import QueryCases, ReleaseDomain, ResetDomain, StepDomain


@dataclass(frozen=True)
class _Reset:
    states: np.ndarray


@dataclass(frozen=True)
class _Step:
    states: np.ndarray
    final_states: np.ndarray
    rewards: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray


class SimClient:
    """A simulator node (``<namespace>/reset``, ``<namespace>/step``) as a Domain.

    ``owner`` names this client in the simulator's lease (``reset`` takes it, ``release``
    gives it up); by default the fully qualified name of the caller's node.
    """

    def __init__(
        self,
        caller: ServiceCaller,
        namespace: str,
        domain: str,
        num_trials: int,
        seed: int,
        options: dict | None = None,
        owner: str | None = None,
    ):
        self.caller = caller
        self.owner = caller.node.get_fully_qualified_name() if owner is None else owner
        self.prefix = namespace.rstrip("/") + "/" if namespace else ""
        self.name, self.num_trials, self.seed = domain, num_trials, seed
        self.options = options or {}
        self._configured = False

    def wait(self, timeout_s: float) -> None:
        """Wait up to ``timeout_s`` for the simulator's ``reset`` and ``step`` services; raise
        ``PeerUnavailable`` naming the one that did not appear."""
        self.caller.wait_for(ResetDomain, self.prefix + "reset", timeout_s)
        self.caller.wait_for(StepDomain, self.prefix + "step", timeout_s)

    def reset(self, seed: int | None = None) -> _Reset:
        request = ResetDomain.Request(
            owner=self.owner,
            domain=self.name,
            num_trials=self.num_trials,
            reseed=True,
            seed=self.seed if seed is None else seed,
            options_yaml=yaml.safe_dump(self.options) if self.options else "",
        )
        response = self.caller.call(ResetDomain, self.prefix + "reset", request)
        self.state_names = tuple(response.state_names)
        self.action_names = tuple(response.action_names)
        self.state_low = np.asarray(response.state_low)
        self.state_high = np.asarray(response.state_high)
        self.dimension = int(response.dimension)
        self._configured = True
        return _Reset(rows(response.states, self.dimension, "states", count=self.num_trials))

    def release(self, timeout_s: float = 2.0) -> None:
        """Give the simulator's lease up, for a cleanup path: a simulator that is gone, or whose
        lease another owner took meanwhile, is left as it is."""
        with contextlib.suppress(PeerUnavailable, RemoteError):
            request = ReleaseDomain.Request(owner=self.owner)
            self.caller.call(ReleaseDomain, self.prefix + "release", request, timeout_s=timeout_s)

    def step(self, actions: np.ndarray) -> _Step:
        return self.step_async(actions)()

    def step_async(self, actions: np.ndarray) -> Callable[[], _Step]:
        """Send the step now; the returned callable waits for and checks its result."""
        if not self._configured:
            raise RuntimeError("SimClient.step before reset")
        pending = self.caller.send(
            StepDomain, self.prefix + "step", StepDomain.Request(owner=self.owner, actions=int32s(actions))
        )

        def result() -> _Step:
            r = pending.result()
            d, n = self.dimension, self.num_trials
            return _Step(
                rows(r.states, d, "states", count=n),
                rows(r.final_states, d, "final_states", count=n),
                np.asarray(r.rewards),
                np.asarray(r.terminated, dtype=bool),
                np.asarray(r.truncated, dtype=bool),
            )

        return result


@dataclass(frozen=True)
class RemoteRetrieval:
    found: np.ndarray
    case_index: np.ndarray
    action: np.ndarray
    expected_return: np.ndarray
    score: np.ndarray
    projection_index: np.ndarray


class CaseRetriever:
    """Batched queries to a case-base node's ``query`` service."""

    def __init__(
        self,
        caller: ServiceCaller,
        service: str,
        case_base: str,
        *,
        similarity: str,
        threshold: float,
        projections: np.ndarray | None,
    ):
        self.caller, self.service, self.case_base = caller, service, case_base
        self.similarity, self.threshold = similarity, float(threshold)
        self.projections = None if projections is None else np.asarray(projections, dtype=np.int64)

    def __call__(self, states: np.ndarray) -> RemoteRetrieval:
        states = np.asarray(states, dtype=np.float64)
        request = QueryCases.Request(
            name=self.case_base,
            dimension=states.shape[1],
            problems=flat(states),
            similarity=self.similarity,
            use_threshold=True,
            threshold=self.threshold,
        )
        if self.projections is not None:
            request.projection = [int(v) for v in self.projections.ravel()]
            request.projection_width = int(self.projections.shape[1])
        r = self.caller.call(QueryCases, self.service, request)
        index = np.asarray(r.case_index, dtype=np.int64)
        return RemoteRetrieval(
            index >= 0,
            index,
            np.asarray(r.action, dtype=np.int64),
            np.asarray(r.expected_return),
            np.asarray(r.score),
            np.asarray(r.projection_index, dtype=np.int64),
        )
