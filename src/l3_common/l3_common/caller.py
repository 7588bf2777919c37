"""Fast, bounded service calls and action goals: ``call_async``/``send_goal_async`` plus a
private executor's ``spin_once`` loop.

(``spin_until_future_complete`` costs ~13 ms per call with rclpy 7.1 here; this loop ~0.3 ms.)
A ``ServiceCaller`` owns a node of its own, so it can be used from a worker thread or from
inside another node's callback without re-entering that node's executor.
"""

from __future__ import annotations

import time
import uuid

from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

from l3_common.service import PeerUnavailable, RemoteError
from l3_msgs.msg import Status

READ_RESEND_S = 0.5
"""A read (a case query, the mapper's table) unanswered this long is sent again, then after
twice as long, ... (``ServiceCaller.send``'s ``resend_s``): a query answers in milliseconds, so
a silence this long is a request that reached no live server."""
GOAL_RESEND_S = 0.5  # (s) the first wait for a goal's answer before it is sent again (send_goal)


class _Copies:
    """Copies of one idempotent request: the first sent now; with ``resend_s``, another when
    all are still unanswered after ``resend_s``, then after twice that, four times, ...

    ``send()`` sends a copy and returns its future; ``forget(future)`` drops a copy's
    bookkeeping once another was answered.
    """

    def __init__(self, send, resend_s: float | None, forget=None):
        self._send, self._forget = send, forget
        self.futures = [send()]
        self._gap = resend_s
        self._next = time.monotonic() + resend_s if resend_s else float("inf")

    def answers(self) -> list:
        """The copies answered so far (sending the next copy first if it is due)."""
        now = time.monotonic()
        if now >= self._next:
            self.futures.append(self._send())
            self._gap *= 2
            self._next = now + self._gap
        return [f for f in self.futures if f.done()]

    def spin_s(self) -> float:
        """How long one spin may wait: 0.1 s at most, less when the next copy is due sooner."""
        return min(0.1, max(0.0, self._next - time.monotonic()))

    def close(self, keep=None) -> None:
        if self._forget is not None:
            for future in self.futures:
                if future is not keep:
                    self._forget(future)


class PendingCall:
    """A request on its way: ``result()`` spins the caller's executor until the response is in.

    With ``resend_s``, a request still unanswered after ``resend_s`` is sent again, then after
    twice that, four times, ... until the timeout, and the first answer to any copy is the
    response (see ``ServiceCaller.send``).
    """

    def __init__(self, executor: SingleThreadedExecutor, client, request, timeout_s: float, check: bool,
                 resend_s: float | None = None):  # fmt: skip
        self._executor, self._client = executor, client
        self._copies = _Copies(lambda: client.call_async(request), resend_s, client.remove_pending_request)
        self._deadline = time.monotonic() + timeout_s
        self._timeout_s, self._check = timeout_s, check

    def result(self):
        """The response; raise PeerUnavailable (no answer in time) or RemoteError (non-OK status)."""
        client, copies = self._client, self._copies
        while not (answered := copies.answers()):
            if time.monotonic() > self._deadline:
                copies.close()
                raise PeerUnavailable(f"service {client.srv_name} did not answer within {self._timeout_s:g} s")
            self._executor.spin_once(timeout_sec=copies.spin_s())
        copies.close(keep=answered[0])
        response = answered[0].result()
        if response is None:
            raise PeerUnavailable(f"service {client.srv_name} returned no response")
        status = getattr(response, "status", None)
        if self._check and status is not None and status.code != 0:
            raise RemoteError(client.srv_name, status)
        return response


class PendingGoal:
    """An accepted action goal: ``result()`` spins until it ends, ``cancel()`` asks it to stop.

    While waiting, ``feedback`` (if given) gets each feedback message; if the action server
    leaves the graph for longer than ``lost_s`` the wait ends with ``PeerUnavailable``. The
    result request and the cancel request are reads of the goal's state, asked again while
    unanswered (``resend_s``, as ``ServiceCaller.send`` does): an answer can be lost as the
    goal's can (``ServiceCaller.send_goal``).
    """

    def __init__(self, caller: ServiceCaller, client, name: str, goal_handle, lost_s: float,
                 resend_s: float | None = None):  # fmt: skip
        self._caller, self._client, self.name, self._handle, self._lost_s = caller, client, name, goal_handle, lost_s
        self._resend_s = resend_s
        self._results = _Copies(goal_handle.get_result_async, resend_s)

    def cancel(self) -> None:
        copies = _Copies(self._handle.cancel_goal_async, self._resend_s)
        deadline = time.monotonic() + self._lost_s
        while not copies.answers():
            if time.monotonic() > deadline:
                raise PeerUnavailable(f"cancel of {self.name} got no answer within {self._lost_s:g} s")
            self._caller.executor.spin_once(timeout_sec=copies.spin_s())

    def result(self, *, check: bool = True, timeout_s: float | None = None):
        """The result message; with ``check``, raise RemoteError when its status is not OK.

        ``timeout_s`` (none by default: a goal runs as long as it takes) bounds the whole wait.
        """
        name = self.name
        seen = start = time.monotonic()
        while not (answered := self._results.answers()):
            self._caller.executor.spin_once(timeout_sec=self._results.spin_s())
            now = time.monotonic()
            if self._client.server_is_ready():
                seen = now
            elif now - seen > self._lost_s:
                raise PeerUnavailable(f"action server {name} left the graph while its goal ran")
            if timeout_s is not None and now - start > timeout_s:
                raise PeerUnavailable(f"the goal of {name} did not end within {timeout_s:g} s")
        result = answered[0].result().result
        status = getattr(result, "status", None)
        if check and status is not None and status.code != 0:
            raise RemoteError(name, status)
        return result


class ServiceCaller:
    def __init__(self, name: str, *, namespace: str = "", context=None, timeout_s: float = 30.0):
        # use_global_arguments=False: a process-wide `-r __ns:=...` remap (ros2 run, launch) must
        # not move this helper node into the host node's namespace.
        # No parameter services, no rosout: every entity of this node is in each spin's wait set.
        self.node = Node(
            name,
            namespace=namespace,
            context=context,
            use_global_arguments=False,
            start_parameter_services=False,
            enable_rosout=False,
        )
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self.timeout_s = timeout_s
        self._clients: dict[str, object] = {}
        self._action_clients: dict[str, object] = {}
        self._goal_statuses: dict[str, dict[bytes, object]] = {}
        self._ready: set[str] = set()

    def client(self, srv_type, name: str):
        if name not in self._clients:
            self._clients[name] = self.node.create_client(srv_type, name)
        return self._clients[name]

    def _wait_until_ready(self, is_ready, what: str, timeout_s: float | None) -> None:
        """Spin until ``is_ready()``; PeerUnavailable naming ``what`` after ``timeout_s``."""
        deadline = time.monotonic() + (self.timeout_s if timeout_s is None else timeout_s)
        while not is_ready():
            if time.monotonic() > deadline:
                raise PeerUnavailable(f"{what} is not available")
            self.executor.spin_once(timeout_sec=0.05)

    def wait_for(self, srv_type, name: str, timeout_s: float | None = None) -> None:
        client = self.client(srv_type, name)
        self._wait_until_ready(client.service_is_ready, f"service {client.srv_name}", timeout_s)

    def send(self, srv_type, name: str, request, *, timeout_s: float | None = None, check: bool = True,
             resend_s: float | None = None) -> PendingCall:  # fmt: skip
        """Send a request now; ``.result()`` of the returned call waits for the response.

        ``resend_s``: for a request that may be answered more than once with no harm (a read),
        send it again when unanswered after ``resend_s``, ``2 resend_s``, ... A request that
        or an answer that never leaves its server, is lost, and the call would wait out its
        timeout: the first answers to a new client (see ``send_goal``), or a request sent while a
        killed server (its replacement not matched yet) stays in the graph for its DDS lease.
        """
        client = self.client(srv_type, name)
        if name not in self._ready:  # (a graph query: only until the service was seen once)
            self.wait_for(srv_type, name, timeout_s)
            self._ready.add(name)
        timeout = self.timeout_s if timeout_s is None else timeout_s
        return PendingCall(self.executor, client, request, timeout, check, resend_s)

    def call(self, srv_type, name: str, request, *, timeout_s: float | None = None, check: bool = True,
             resend_s: float | None = None):  # fmt: skip
        """Call and return the response; raise PeerUnavailable / RemoteError on failure."""
        return self.send(srv_type, name, request, timeout_s=timeout_s, check=check, resend_s=resend_s).result()

    def read(self, srv_type, name: str, request, *, timeout_s: float | None = None, check: bool = True):
        """``call`` for a read (answered twice with no harm): sent again while unanswered, after
        ``READ_RESEND_S``, twice that, ..."""
        return self.call(srv_type, name, request, timeout_s=timeout_s, check=check, resend_s=READ_RESEND_S)

    def _action_client(self, action_type, name: str):
        """The client of action ``name``, and beside it a subscription to the server's goal
        statuses (``<name>/_action/status``, latched): ``self._goal_statuses[name]`` maps each
        goal id the server holds to its latest ``GoalStatus``."""
        from action_msgs.msg import GoalStatusArray
        from rclpy.action import ActionClient
        from rclpy.qos import qos_profile_action_status_default

        if name not in self._action_clients:
            self._action_clients[name] = ActionClient(self.node, action_type, name)
            statuses = self._goal_statuses[name] = {}

            def on_status(msg: GoalStatusArray) -> None:
                statuses.clear()
                statuses.update((bytes(s.goal_info.goal_id.uuid), s) for s in msg.status_list)

            self.node.create_subscription(GoalStatusArray, f"{name}/_action/status", on_status,
                                          qos_profile_action_status_default)  # fmt: skip
        return self._action_clients[name]

    def wait_for_action(self, action_type, name: str, timeout_s: float | None = None):
        """Wait up to ``timeout_s`` for action server ``name``; return its client."""
        client = self._action_client(action_type, name)
        self._wait_until_ready(client.server_is_ready, f"action server {name}", timeout_s)
        return client

    def send_goal(self, action_type, name: str, goal, *, feedback=None, timeout_s: float | None = None,
                  resend_s: float | None = GOAL_RESEND_S) -> PendingGoal:  # fmt: skip
        """Send an action goal and wait until it is accepted; ``timeout_s`` bounds the wait for
        the server and for its answers (the goal itself may run for as long as it takes).

        Fast DDS sends a response only once the server has matched the client's response
        reader, and waits for that at most its writer's ``max_blocking_time`` (100 ms); then the
        response is dropped and rclpy's server goes on with a warning: the goal runs, its
        client is never told. A new client's first answers can be lost that way on a loaded
        machine. So the goal carries an id of its own and, while unanswered, the client (a)
        looks for that id in the server's status topic -- the server holds the goal: it is
        accepted -- and (b) after ``resend_s``, twice that, ... sends the goal again under the
        same id: a server takes a goal id once (rclpy rejects an id it holds), so no goal runs
        twice. ``resend_s=None`` sends it once.
        """
        from rclpy.action.client import ClientGoalHandle
        from unique_identifier_msgs.msg import UUID

        timeout = self.timeout_s if timeout_s is None else timeout_s
        client = self.wait_for_action(action_type, name, timeout)
        goal_id = UUID(uuid=list(uuid.uuid4().bytes))
        held = self._goal_statuses[name]
        copies = _Copies(lambda: client.send_goal_async(goal, feedback_callback=feedback, goal_uuid=goal_id), resend_s)
        deadline = time.monotonic() + timeout
        while True:
            answers = [f.result() for f in copies.answers()]
            handle = next((h for h in answers if h.accepted), None)
            if handle is None and (status := held.get(bytes(goal_id.uuid))) is not None:
                accepted = action_type.Impl.SendGoalService.Response(accepted=True, stamp=status.goal_info.stamp)
                handle = ClientGoalHandle(client, goal_id, accepted)
            if handle is not None:
                return PendingGoal(self, client, name, handle, timeout, resend_s)
            # the first copy's rejection is the server's word; a later copy's is the server
            # turning down the id it holds (the first copy's answer lost): its status shows it
            if copies.futures[0].done():
                raise RemoteError(name, Status(code=Status.FAILED_PRECONDITION, message="goal rejected"))
            if time.monotonic() > deadline:
                raise PeerUnavailable(f"goal to {name} got no answer within {timeout:g} s")
            self.executor.spin_once(timeout_sec=copies.spin_s())

    def destroy(self) -> None:
        for client in self._action_clients.values():
            client.destroy()
        self.executor.remove_node(self.node)
        self.node.destroy_node()
        self.executor.shutdown()


def graph_namespace(node_namespace: str) -> str:
    """The parent of a node's namespace: peers' relative names resolve there.

    Each L3 node runs in its own namespace below the graph's (``/l3/agent``, ``/l3/source``,
    ...); a peer name such as ``source`` then means ``/l3/source``.
    """
    parent = node_namespace.rstrip("/").rsplit("/", 1)[0]
    return parent or "/"
