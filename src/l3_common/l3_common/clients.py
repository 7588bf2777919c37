"""Peers as if they were in-process cores: a simulator and a case base over services.

``SimClient`` implements the ``l3_sim.core.domain`` interface (reset/step, names, bounds), and
``step_async``, with which the lockstep runner overlaps its weight updates with the remote step;
``CaseRetriever`` is a callable returning a retrieval like ``l3_casebase.core.retrieve``.
Both speak one batched request per call (N trials / N problems). ``ResilientCases`` wraps a
retriever (and the mapper's table) so that a job goes on as plain RL while either is gone.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import yaml

from l3_common.arrays import flat, int32s, rows
from l3_common.caller import ServiceCaller
from l3_common.retrieval import RetrievalArrays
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
        first_trial: int = 0,
    ):
        self.caller = caller
        self.owner = caller.node.get_fully_qualified_name() if owner is None else owner
        self.prefix = namespace.rstrip("/") + "/" if namespace else ""
        self.name, self.num_trials, self.seed = domain, num_trials, seed
        self.options = options or {}
        self.first_trial = first_trial  # the experiment's index of trial 0 (l3_sim's make_domain)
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
            first_trial=self.first_trial,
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


RemoteRetrieval = RetrievalArrays  # a case-base node's answer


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

    def __call__(
        self,
        states: np.ndarray,
        timeout_s: float | None = None,
        projections: np.ndarray | None = None,
        case_base: str | None = None,
        threshold: float | None = None,
    ) -> RemoteRetrieval:
        """The most similar case per state; ``timeout_s`` (default: the caller's) bounds the wait;
        ``projections`` (P, width) replaces the retriever's own Eq. 11 read-outs for this query,
        ``case_base`` its case base (a trial's own, ``heuristic.per_trial``), ``threshold`` its
        threshold."""
        states = np.asarray(states, dtype=np.float64)
        request = QueryCases.Request(
            name=self.case_base if case_base is None else case_base,
            dimension=states.shape[1],
            problems=flat(states),
            similarity=self.similarity,
            use_threshold=True,
            threshold=self.threshold if threshold is None else float(threshold),
        )
        projections = self.projections if projections is None else np.asarray(projections, dtype=np.int64)
        if projections is not None:
            request.projection = [int(v) for v in projections.ravel()]
            request.projection_width = int(projections.shape[1])
        r = self.caller.read(QueryCases, self.service, request, timeout_s=timeout_s)
        index = np.asarray(r.case_index, dtype=np.int64)
        return RemoteRetrieval(
            index >= 0,
            index,
            np.asarray(r.action, dtype=np.int64),
            np.asarray(r.expected_return),
            np.asarray(r.score),
            np.asarray(r.projection_index, dtype=np.int64),
        )


def no_cases(n: int) -> RemoteRetrieval:
    """A retrieval in which none of ``n`` problems matched a case."""
    none = np.full(n, -1, dtype=np.int64)
    return RemoteRetrieval(np.zeros(n, dtype=bool), none, none.copy(), np.zeros(n), np.zeros(n), none.copy())


class ResilientCases:
    """Case retrieval for a job that must go on when its case base or mapper goes away.

    While the case base does not answer (a query gets no answer within ``timeout_s``; the
    first query may take the caller's own timeout: the case base loads and indexes its cases
    then) or the mapping is not known yet (``fetch_mapping`` raised ``PeerUnavailable``),
    every problem gets "no case": CB-HARL is then plain RL, as the paper's learner is where no
    case matches. Every ``retry_s`` the missing peer is tried again (the query only once its
    service is back on the graph); ``on_change(peer, up, reason)`` is told when one goes away
    and when it is back. ``mapping`` is the int64 array the case heuristic reads (Eq. 12's
    target -> source actions): filled in place once fetched.
    """

    def __init__(
        self,
        retriever: CaseRetriever,
        mapping: np.ndarray | None,
        fetch_mapping: Callable[[], np.ndarray],
        num_target_actions: int,
        *,
        timeout_s: float,
        retry_s: float,
        on_change: Callable[[str, bool, str], None],
        clock: Callable[[], float] = time.monotonic,
    ):
        self.timeout_s, self._answered = timeout_s, False
        self.retriever, self.fetch_mapping, self.retry_s, self.on_change = retriever, fetch_mapping, retry_s, on_change
        self._clock = clock
        self.mapping = np.zeros(num_target_actions, dtype=np.int64)
        self.mapping_known = mapping is not None
        if mapping is not None:
            self.mapping[:] = mapping
        self._down: dict[str, float] = {}  # peer -> when to try it again
        if not self.mapping_known:
            self._try_mapping()

    def _failed(self, peer: str, exc: Exception) -> None:
        if peer not in self._down:
            self.on_change(peer, False, str(exc))
        self._down[peer] = self._clock() + self.retry_s

    def _back(self, peer: str) -> None:
        if self._down.pop(peer, None) is not None:
            self.on_change(peer, True, "")

    def _due(self, peer: str) -> bool:
        return self._clock() >= self._down.get(peer, 0.0)

    def _try_mapping(self) -> None:
        try:
            self.mapping[:] = self.fetch_mapping()
        except PeerUnavailable as exc:
            self._failed("mapper", exc)
            return
        except RemoteError:  # a mapper that came back without a mapping: wait for one
            if "mapper" not in self._down:
                raise  # (at the start, "no mapping learned" fails the job: nothing to wait for)
            self._down["mapper"] = self._clock() + self.retry_s
            return
        self.mapping_known = True
        self._back("mapper")

    def __call__(
        self,
        states: np.ndarray,
        projections: np.ndarray | None = None,
        case_base: str | None = None,
        threshold: float | None = None,
    ) -> RemoteRetrieval:
        """The retriever's answer (``projections``, ``case_base``, ``threshold``: its overrides),
        or "no case" while a peer is gone."""
        if not self.mapping_known:
            if self._due("mapper"):
                self._try_mapping()
            if not self.mapping_known:
                return no_cases(len(states))
        if "casebase" in self._down:
            if not self._due("casebase"):
                return no_cases(len(states))
            client = self.retriever.caller.client(QueryCases, self.retriever.service)
            if not client.service_is_ready():
                self._down["casebase"] = self._clock() + self.retry_s
                return no_cases(len(states))
        try:
            found = self.retriever(states, self.timeout_s if self._answered else None, projections, case_base,
                                   threshold)  # fmt: skip
        except PeerUnavailable as exc:
            self._failed("casebase", exc)
            return no_cases(len(states))
        self._answered = True
        self._back("casebase")
        return found
