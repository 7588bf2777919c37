"""Mapper node: learns the target->source action mapping with the Hebbian network.

Learning (Algorithm 4) drives two simulator nodes through their services: each batch steps
``parallel`` cars of the source and of the target domain with random actions and measures
the velocity changes (Eq. 10). It is an action: the node answers ``map``, ``get_table`` and
its parameter services while a goal runs (a multi-threaded executor; the learning has a
callback group of its own), and a cancelled goal stops after the batch in flight.

Peers are named relative to the graph namespace, the parent of this node's namespace (node
``/l3/mapper`` finds ``/l3/source``); absolute names work too.

Actions (relative to the node's namespace):
    learn (l3_msgs/action/LearnMapping): learn a mapping (one goal at a time; a second is
        aborted with FAILED_PRECONDITION). Feedback: iterations done; result: the table and
        weights, or the Status saying why there is none. The goal's ``overrides_yaml`` sets
        learning_rate, bias, iterations, activation or parallel for that goal; what it leaves
        out takes the parameter of that name.

    learn_state_mapping (l3_msgs/action/LearnStateMapping): learn which target variables each
        case is compared with and which target actions take cases, by regression scoring over
        random-action episodes of both simulators (``l3_mapper.core.state_mapping``; the goal
        names the domains, their options, the transitions of each, the models' degree, the
        copies stepped at once and the seed). One learning (of either kind) at a time.
        Feedback: transitions done of both tasks; result: the projections, each target action's
        projection, the action maps, the scores and the transitions used, or the Status saying
        why there are none.

Services (relative to the node's namespace):
    map (l3_msgs/srv/MapAction): the source action of one target action.
    get_table (l3_msgs/srv/GetMappingTable): the learned mapping with its weights.

Topics: none (besides the action's own feedback and status).

Parameters (all take effect at the next goal):
    learning_rate (double, 0.9): alpha of Eq. 5.
    bias (double, -0.01): beta_0 of Eq. 6 (authors' code; the paper says 0.01).
    iterations (int, 500000): random action pairs (code; the paper says 100000), 1..1e8.
    activation (string, "code"): "code" (y = +1 iff sum > 0) or "paper" (sum >= 0, Eq. 7).
    parallel (int, 1000): cars stepped per batch in each domain, 1..MAX_TRIALS.
    source_sim (string, "source"): namespace of the source simulator node.
    target_sim (string, "target"): namespace of the target simulator node.
    source_consequences (int[], [1]): source state indices whose change measures an action.
    target_consequences (int[], [1, 3]): target state indices whose change measures an action.
    after_reset (string, "pre_reset"): what the first change after a car's reset is measured
        against: "pre_reset" (map2Dto3D.cpp: the velocity before the reset) or "start".
    peer_wait_s (double, 5.0): how long a goal waits for each simulator's services to appear
        before it is aborted with UNAVAILABLE.
    service_introspection (string, "off"): off | metadata | contents: publish each service's
        request/response events on <service>/_service_event (recorded to the bag).
"""

from __future__ import annotations

import threading
import time

from rclpy.node import Node

from l3_common.caller import ServiceCaller, graph_namespace
from l3_common.clients import SimClient
from l3_common.lifecycle import spin_node
from l3_common.limits import MAX_MAPPING_ITERATIONS, MAX_TRIALS
from l3_common.parameters import Spec, declare, namespace_name
from l3_common.service import cancellable_action_server, declare_service_introspection, failure_status, guarded
from l3_mapper.conversions import (
    MAX_DEGREE,
    MAX_TRANSITIONS,
    domain_options,
    hebbian_settings,
    mapping_message,
    state_mapping_result,
)
from l3_mapper.core import ACTIVATIONS, AFTER_RESET, VelocityChangeProbe, learn_mapping
from l3_mapper.core.state_mapping import learn_state_mapping
from l3_msgs.action import LearnMapping, LearnStateMapping
from l3_msgs.msg import Status
from l3_msgs.srv import GetMappingTable, MapAction

FEEDBACK_PERIOD_S = 0.2


def _indices_problem(value) -> str | None:
    return None if len(value) else "at least one state index is needed"


PARAMETERS = (
    Spec("learning_rate", 0.9, "alpha of Eq. 5"),
    Spec("bias", -0.01, "beta_0 of Eq. 6 (authors' code; the paper says 0.01)"),
    Spec("iterations", 500_000, "random action pairs (Algorithm 4)", low=1, high=MAX_MAPPING_ITERATIONS),
    Spec("activation", "code", "code: y = +1 iff sum > 0; paper: sum >= 0 (Eq. 7)", choices=ACTIVATIONS),
    Spec("parallel", 1000, "cars stepped per batch in each domain", low=1, high=MAX_TRIALS),
    Spec("source_sim", "source", "namespace of the source simulator node", check=namespace_name),
    Spec("target_sim", "target", "namespace of the target simulator node", check=namespace_name),
    Spec(
        "source_consequences",
        [1],
        "source state indices whose change measures an action (Eq. 10)",
        low=0,
        high=1023,
        check=_indices_problem,
    ),
    Spec(
        "target_consequences",
        [1, 3],
        "target state indices whose change measures an action (Eq. 10)",
        low=0,
        high=1023,
        check=_indices_problem,
    ),
    Spec(
        "after_reset", "pre_reset", "what the first change after a car's reset is measured against", choices=AFTER_RESET
    ),
    Spec("peer_wait_s", 5.0, "how long a goal waits for each simulator's services (s)", low=0.0, high=3600.0),
)


class _Cancelled(Exception):
    pass


class MapperNode(Node):
    def __init__(self, **kwargs):
        super().__init__("mapper", **kwargs)
        declare(self, PARAMETERS)
        self.mapping = None
        self._domains = ("", "")
        self._busy = threading.Lock()  # one learning at a time
        self._caller = ServiceCaller(
            "mapper_client", namespace=graph_namespace(self.get_namespace()), context=self.context
        )
        self.create_service(MapAction, "map", guarded(self, "map")(self._on_map))
        self.create_service(GetMappingTable, "get_table", guarded(self, "get_table")(self._on_table))
        self._learn = cancellable_action_server(self, LearnMapping, "learn", self._on_learn)
        self._learn_state = cancellable_action_server(
            self, LearnStateMapping, "learn_state_mapping", self._on_learn_state
        )
        declare_service_introspection(self)

    # -- learn and learn_state_mapping (actions) ---------------------------------------------
    def _run_goal(self, goal_handle, name: str, result, fill, cancelled: str):
        """One learning goal of either action, one at a time (``_busy``): ``fill(goal_handle,
        result)`` does the work; a cancel ends it with OK and ``cancelled`` said, an error with
        its Status."""
        if not self._busy.acquire(blocking=False):
            result.status = Status(code=Status.FAILED_PRECONDITION, message=f"{name}: a mapping is being learned")
            goal_handle.abort()
            return result
        try:
            fill(goal_handle, result)
            goal_handle.succeed()
        except _Cancelled:
            result.status = Status(code=Status.OK, message=f"{name}: {cancelled}")
            goal_handle.canceled()
        except Exception as exc:
            result.status = failure_status(self, name, exc)
            goal_handle.abort()
        finally:
            self._busy.release()
        return result

    def _progress(self, goal_handle, feedback):
        """A core's ``progress(done, total)`` for a goal: raises ``_Cancelled`` once a cancel is
        asked (or the node is shutting down), publishes ``feedback(done, total)`` at most every
        ``FEEDBACK_PERIOD_S`` and at the end."""
        last = [0.0]

        def progress(done: int, total: int) -> None:
            if goal_handle.is_cancel_requested or not self.context.ok():
                raise _Cancelled
            now = time.monotonic()
            if now - last[0] >= FEEDBACK_PERIOD_S or done == total:
                last[0] = now
                goal_handle.publish_feedback(feedback(done, total))

        return progress

    def _on_learn(self, goal_handle) -> LearnMapping.Result:
        def fill(handle, result):
            result.mapping = self._learn_goal(handle)

        return self._run_goal(goal_handle, "learn", LearnMapping.Result(), fill,
                              "cancelled; the previous mapping is kept")  # fmt: skip

    def _learn_goal(self, goal_handle):
        goal = goal_handle.request
        if not goal.source_domain or not goal.target_domain:
            raise ValueError("source_domain and target_domain are required")
        p = self.get_parameter
        settings = hebbian_settings({k: p(k).value for k in ("learning_rate", "bias", "iterations", "activation",
                                                              "parallel")}, goal.overrides_yaml)  # fmt: skip
        seed = int(goal.seed)
        source = SimClient(self._caller, p("source_sim").value, goal.source_domain, settings.parallel, seed)
        target = SimClient(self._caller, p("target_sim").value, goal.target_domain, settings.parallel, seed + 1)
        for sim in (source, target):  # both there, or UNAVAILABLE now
            sim.wait(p("peer_wait_s").value)
        after_reset = p("after_reset").value
        progress = self._progress(goal_handle, lambda done, total: LearnMapping.Feedback(
            iterations_done=done, iterations_total=total))  # fmt: skip

        try:
            mapping = learn_mapping(
                VelocityChangeProbe(source, list(p("source_consequences").value), after_reset),
                VelocityChangeProbe(target, list(p("target_consequences").value), after_reset),
                settings,
                seed=seed,
                progress=progress,
            )
        finally:
            for sim in (source, target):
                sim.release()
        self.mapping = mapping
        self._domains = (goal.source_domain, goal.target_domain)
        self.get_logger().info(f"learned mapping {mapping.table()}")
        return mapping_message(mapping, *self._domains)

    def _on_learn_state(self, goal_handle) -> LearnStateMapping.Result:
        def fill(handle, result):
            state_mapping_result(self._learn_state_goal(handle), result)

        return self._run_goal(goal_handle, "learn_state_mapping", LearnStateMapping.Result(), fill, "cancelled")

    def _learn_state_goal(self, goal_handle):
        goal = goal_handle.request
        if not goal.source_domain or not goal.target_domain:
            raise ValueError("source_domain and target_domain are required")
        transitions, degree = int(goal.transitions) or 10_000, int(goal.degree) or 5
        copies, seed = int(goal.copies) or 16, int(goal.seed)
        if transitions > MAX_TRANSITIONS or degree > MAX_DEGREE or copies > MAX_TRIALS:
            raise ValueError(f"transitions <= {MAX_TRANSITIONS}, degree <= {MAX_DEGREE} and copies <= {MAX_TRIALS}, "
                             f"got {transitions}, {degree}, {copies}")  # fmt: skip
        p = self.get_parameter
        sides = (("source", goal.source_domain, goal.source_options_yaml),
                 ("target", goal.target_domain, goal.target_options_yaml))  # fmt: skip
        sims = [SimClient(self._caller, p(f"{side}_sim").value, domain, copies, seed,
                          options=domain_options(text, side)) for side, domain, text in sides]  # fmt: skip
        for sim in sims:  # both there, or UNAVAILABLE now
            sim.wait(p("peer_wait_s").value)
        progress = self._progress(goal_handle, lambda done, total: LearnStateMapping.Feedback(
            transitions_done=done, transitions_total=total))  # fmt: skip

        try:
            learned = learn_state_mapping(sims[0], sims[1], transitions, degree, seed, progress=progress)
        finally:
            for sim in sims:
                sim.release()
        self.get_logger().info(f"learned state mapping: projections {learned.projections}, "
                               f"action projection {learned.action_projection}")  # fmt: skip
        return learned

    # -- queries (services) ----------------------------------------------------------------
    def _learned(self):
        if self.mapping is None:
            raise RuntimeError("no mapping learned yet: send a learn goal first")
        return self.mapping

    def _on_map(self, request: MapAction.Request, response: MapAction.Response):
        mapping = self._learned()
        if request.target_action:
            index = mapping.map(request.target_action)
        elif request.use_index:
            index = mapping.map(int(request.target_index))
        else:
            raise ValueError("name target_action, or set use_index with target_index")
        response.source_index = index
        response.source_action = mapping.source_actions[index]
        return response

    def _on_table(self, request: GetMappingTable.Request, response: GetMappingTable.Response):
        response.mapping = mapping_message(self._learned(), *self._domains)
        return response

    def destroy_node(self) -> None:
        self._learn.destroy()
        self._learn_state.destroy()
        self._caller.destroy()
        super().destroy_node()


def main(args=None) -> None:
    spin_node(MapperNode, args, threads=4)


if __name__ == "__main__":
    main()
