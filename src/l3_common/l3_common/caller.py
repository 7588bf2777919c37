"""Fast, bounded service calls and action goals: ``call_async``/``send_goal_async`` plus a
private executor's ``spin_once`` loop.

(``spin_until_future_complete`` costs ~13 ms per call with rclpy 7.1 here; this loop ~0.3 ms.)
A ``ServiceCaller`` owns a node of its own, so it can be used from a worker thread or from
inside another node's callback without re-entering that node's executor.
"""

from __future__ import annotations

import time

from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

from l3_common.service import PeerUnavailable, RemoteError
from l3_msgs.msg import Status


class PendingCall:
    """A request on its way: ``result()`` spins the caller's executor until the response is in.

    With ``resend_s``, a request still unanswered after ``resend_s`` is sent again, then after
    twice that, four times, ... until the timeout, and the first answer to any copy is the
    response (see ``ServiceCaller.send``).
    """

    def __init__(self, executor: SingleThreadedExecutor, client, request, timeout_s: float, check: bool,
                 resend_s: float | None = None):  # fmt: skip
        self._executor, self._client, self._request = executor, client, request
        self._futures = [client.call_async(request)]
        now = time.monotonic()
        self._deadline = now + timeout_s
        self._resend_s = resend_s
        self._next_send = now + resend_s if resend_s else float("inf")
        self._timeout_s, self._check = timeout_s, check

    def _answered(self):
        return next((f for f in self._futures if f.done()), None)

    def _forget(self, keep=None) -> None:
        for future in self._futures:
            if future is not keep:
                self._client.remove_pending_request(future)

    def result(self):
        """The response; raise PeerUnavailable (no answer in time) or RemoteError (non-OK status)."""
        client = self._client
        while (future := self._answered()) is None:
            now = time.monotonic()
            if now > self._deadline:
                self._forget()
                raise PeerUnavailable(f"service {client.srv_name} did not answer within {self._timeout_s:g} s")
            if now >= self._next_send:
                self._futures.append(client.call_async(self._request))
                self._resend_s *= 2
                self._next_send = now + self._resend_s
            self._executor.spin_once(timeout_sec=min(0.1, max(0.0, self._next_send - now)))
        self._forget(keep=future)
        response = future.result()
        if response is None:
            raise PeerUnavailable(f"service {client.srv_name} returned no response")
        status = getattr(response, "status", None)
        if self._check and status is not None and status.code != 0:
            raise RemoteError(client.srv_name, status)
        return response


class PendingGoal:
    """An accepted action goal: ``result()`` spins until it ends, ``cancel()`` asks it to stop.

    While waiting, ``feedback`` (if given) gets each feedback message; if the action server
    leaves the graph for longer than ``lost_s`` the wait ends with ``PeerUnavailable``.
    """

    def __init__(self, caller: ServiceCaller, client, name: str, goal_handle, lost_s: float):
        self._caller, self._client, self.name, self._handle, self._lost_s = caller, client, name, goal_handle, lost_s
        self._result = goal_handle.get_result_async()

    def cancel(self) -> None:
        self._caller.spin_until(self._handle.cancel_goal_async(), self._lost_s, f"cancel of {self.name}")

    def result(self, *, check: bool = True):
        """The result message; with ``check``, raise RemoteError when its status is not OK."""
        name = self.name
        seen = time.monotonic()
        while not self._result.done():
            self._caller.executor.spin_once(timeout_sec=0.1)
            now = time.monotonic()
            if self._client.server_is_ready():
                seen = now
            elif now - seen > self._lost_s:
                raise PeerUnavailable(f"action server {name} left the graph while its goal ran")
        result = self._result.result().result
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
        reaches no live server is lost, and the call would wait out its timeout: the first of a
        new client before the server has matched it, or one sent while a killed server (its
        replacement not matched yet) stays in the graph for its DDS lease.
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

    def spin_until(self, future, timeout_s: float, what: str):
        """Spin until ``future`` is done and return its result; PeerUnavailable after ``timeout_s``."""
        deadline = time.monotonic() + timeout_s
        while not future.done():
            if time.monotonic() > deadline:
                raise PeerUnavailable(f"{what} got no answer within {timeout_s:g} s")
            self.executor.spin_once(timeout_sec=0.1)
        return future.result()

    def _action_client(self, action_type, name: str):
        from rclpy.action import ActionClient

        if name not in self._action_clients:
            self._action_clients[name] = ActionClient(self.node, action_type, name)
        return self._action_clients[name]

    def wait_for_action(self, action_type, name: str, timeout_s: float | None = None):
        """Wait up to ``timeout_s`` for action server ``name``; return its client."""
        client = self._action_client(action_type, name)
        self._wait_until_ready(client.server_is_ready, f"action server {name}", timeout_s)
        return client

    def send_goal(self, action_type, name: str, goal, *, feedback=None, timeout_s: float | None = None) -> PendingGoal:
        """Send an action goal and wait until it is accepted; ``timeout_s`` bounds the wait for
        the server and for its answers (the goal itself may run for as long as it takes)."""
        timeout = self.timeout_s if timeout_s is None else timeout_s
        client = self.wait_for_action(action_type, name, timeout)
        handle = self.spin_until(client.send_goal_async(goal, feedback_callback=feedback), timeout, f"goal to {name}")
        if not handle.accepted:
            raise RemoteError(name, Status(code=Status.FAILED_PRECONDITION, message="goal rejected"))
        return PendingGoal(self, client, name, handle, timeout)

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
