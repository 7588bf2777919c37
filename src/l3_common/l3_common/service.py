"""Service and action callbacks that never crash their node.

``guarded(node, name)`` wraps a service callback ``(request, response) -> response``: a
``ValueError``/``TypeError`` becomes INVALID_ARGUMENT, ``KeyError``/``FileNotFoundError``
NOT_FOUND, ``FileExistsError``/``RuntimeError`` FAILED_PRECONDITION, ``PeerUnavailable``
UNAVAILABLE, anything else INTERNAL; the message names the problem and is logged.
``failure_status`` is the same mapping for an action's result.
"""

from __future__ import annotations

import functools
import traceback

from l3_msgs.msg import Status


class PeerUnavailable(RuntimeError):
    """A node this one depends on did not answer."""


STATUS_NAMES = {getattr(Status, name): name for name in
                ("OK", "INVALID_ARGUMENT", "NOT_FOUND", "FAILED_PRECONDITION", "UNAVAILABLE", "INTERNAL")}  # fmt: skip


class RemoteError(RuntimeError):
    """A peer answered with a non-OK status: ``service``, ``code`` (and its ``code_name``) and
    the peer's ``message``; ``str()`` is one line naming all three."""

    def __init__(self, service: str, status: Status):
        self.service, self.code, self.message = service, status.code, status.message
        self.code_name = STATUS_NAMES.get(status.code, str(status.code))
        super().__init__(f"{service}: {self.code_name}: {status.message}")


def _code_for(exc: BaseException) -> int:
    if isinstance(exc, PeerUnavailable):
        return Status.UNAVAILABLE
    if isinstance(exc, RemoteError):
        return exc.code
    if isinstance(exc, (ValueError, TypeError)):
        return Status.INVALID_ARGUMENT
    if isinstance(exc, (KeyError, FileNotFoundError, LookupError)):
        return Status.NOT_FOUND
    if isinstance(exc, (FileExistsError, RuntimeError)):
        return Status.FAILED_PRECONDITION
    return Status.INTERNAL


def failure_status(node, name: str, exc: Exception) -> Status:
    """The Status for ``exc`` raised while serving ``name``, logged (with the traceback when
    the failure is INTERNAL, i.e. not a documented error)."""
    message = exc.args[0] if isinstance(exc, KeyError) and exc.args else str(exc)
    status = Status(code=_code_for(exc), message=f"{name}: {message}")
    # (rclpy ties a severity to each logging call site: one call per level)
    if status.code == Status.INTERNAL:
        node.get_logger().error(f"{status.message}\n{traceback.format_exc()}")
    else:
        node.get_logger().warning(status.message)
    return status


def guarded(node, name: str):
    """Decorator for a service callback of ``node`` serving ``name``."""

    def wrap(callback):
        @functools.wraps(callback)
        def serve(request, response):
            try:
                return callback(request, response)  # (a response's default status is OK)
            except Exception as exc:
                response.status = failure_status(node, name, exc)
                return response

        return serve

    return wrap


def cancellable_action_server(node, action_type, name: str, execute):
    """An action server of ``node`` for long work: its goals run in a reentrant callback group
    (the node's services answer meanwhile on a multi-threaded executor) and every cancel request
    is accepted (``execute`` sees ``goal_handle.is_cancel_requested`` and stops)."""
    from rclpy.action import ActionServer, CancelResponse
    from rclpy.callback_groups import ReentrantCallbackGroup

    return ActionServer(node, action_type, name, execute, callback_group=ReentrantCallbackGroup(),
                        cancel_callback=lambda _request: CancelResponse.ACCEPT)  # fmt: skip


INTROSPECTION_MODES = ("off", "metadata", "contents")
_RCLPY_SERVICE_PACKAGES = ("rcl_interfaces", "type_description_interfaces")


def declare_service_introspection(node) -> str:
    """Declare ``service_introspection`` and apply it, now and on every later set, to each
    service the node created.

    Jazzy service introspection: with ``metadata`` or ``contents`` each service publishes its
    request/response events on ``<service>/_service_event`` (``<pkg>/srv/<Srv>_Event``), which
    the recorder writes to the bag like any topic; ``off`` stops them. Call at the end of the
    node's ``__init__`` (after its services exist).
    """
    from l3_common.parameters import Spec, declare

    spec = Spec(
        "service_introspection",
        "off",
        "publish each service's request/response events on <service>/_service_event",
        choices=INTROSPECTION_MODES,
    )
    declare(node, [spec])
    mode = node.get_parameter(spec.name).value
    _configure_introspection(node, mode)
    node.add_post_set_parameters_callback(
        lambda params: [_configure_introspection(node, p.value) for p in params if p.name == spec.name]
    )
    return mode


def _configure_introspection(node, mode: str) -> None:
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rclpy.service_introspection import ServiceIntrospectionState

    state = getattr(ServiceIntrospectionState, mode.upper())
    # reliable, keep-last 1000 (as episode_stats): the events are for the record, and a recorder
    # that falls behind on a busy machine must not lose them (the services' default keeps 10)
    qos = QoSProfile(depth=1000, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.VOLATILE)  # fmt: skip
    for service in node.services:  # the node's own; rclpy's built-in ones stay as they are
        if not service.srv_type.__module__.startswith(_RCLPY_SERVICE_PACKAGES):
            service.configure_introspection(node.get_clock(), qos, state)
