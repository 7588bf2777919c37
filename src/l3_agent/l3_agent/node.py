"""Agent node: runs L3 learning stages by driving the simulator, case-base and mapper nodes.

A START request carries one learning job (YAML: ``experiment``, ``stage`` source|target,
``job``: the LearningJob settings). The job runs in a worker thread with its own client
node: every lockstep tick is one ``step`` call to the stage's simulator (N trials at once;
the learners' weight updates run while it is out) and, for CB-HARL, one batched ``query`` to
the case base. A source job ends by sampling the
learned Q and calling the case base's ``build`` for each requested construction. Results
(per-trial episode curves; ``learning_s``, the wall time of the job's learning, and for a
source job its Q sampling; the case bases built) are returned by STATUS once the job is done.

Services (relative to the node's namespace):
    control (l3_msgs/srv/ExperimentControl): START a job, CANCEL it, or poll its STATUS.

Topics (published):
    episode_stats (l3_msgs/msg/EpisodeStats): the episodes that ended, per tick (reliable).
    status (l3_msgs/msg/ExperimentStatus): progress, at most every progress_period_s (reliable).

Peers are named relative to the graph namespace, the parent of this node's namespace (node
``/l3/agent`` finds ``/l3/source``); absolute names work too.

Parameters:
    source_sim (string, "source"): namespace of the source-domain simulator node.
    target_sim (string, "target"): namespace of the target-domain simulator node.
    casebase (string, "casebase"): namespace of the case-base node.
    mapper (string, "mapper"): namespace of the mapper node.
    call_timeout_s (double, 30.0): how long a peer may take to answer one call.
    progress_period_s (double, 1.0): period of the status topic while a job runs.
    service_introspection (string, "off"): off | metadata | contents: publish each service's
        request/response events on <service>/_service_event (recorded to the bag).
"""

from __future__ import annotations

import json
import threading
import time

import numpy as np
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

from l3_agent.conversions import build_request, parse_start, stats_message
from l3_agent.core.job import LearningJob, execute
from l3_common.caller import ServiceCaller, graph_namespace
from l3_common.clients import CaseRetriever, SimClient
from l3_common.lifecycle import spin_node
from l3_common.service import declare_service_introspection, guarded
from l3_msgs.msg import EpisodeStats, ExperimentStatus, Status
from l3_msgs.srv import BuildCaseBase, ExperimentControl, GetMappingTable

EVENTS_QOS = QoSProfile(depth=1000, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE)


class AgentNode(Node):
    def __init__(self, **kwargs):
        super().__init__("agent", **kwargs)
        self.declare_parameter("source_sim", "source")
        self.declare_parameter("target_sim", "target")
        self.declare_parameter("casebase", "casebase")
        self.declare_parameter("mapper", "mapper")
        self.declare_parameter("call_timeout_s", 30.0)
        self.declare_parameter("progress_period_s", 1.0)
        self.stats_pub = self.create_publisher(EpisodeStats, "episode_stats", EVENTS_QOS)
        self.status_pub = self.create_publisher(ExperimentStatus, "status", EVENTS_QOS)
        self.create_service(ExperimentControl, "control", guarded(self, "control")(self._on_control))
        self._lock = threading.Lock()
        self._worker: threading.Thread | None = None
        self._cancel = threading.Event()
        self._state, self._message, self._experiment, self._label = "idle", "", "", ""
        self._done, self._total, self._stage = 0, 0, ""
        self._result: dict = {}
        self._last_status = 0.0
        declare_service_introspection(self)

    # -- control ---------------------------------------------------------------------------
    def _on_control(self, request: ExperimentControl.Request, response: ExperimentControl.Response):
        if request.command == ExperimentControl.Request.START:
            experiment, stage, job = parse_start(request.settings_yaml)
            with self._lock:
                if self._state == "running":
                    raise RuntimeError(f"a job is already running ({self._experiment}/{self._label})")
                self._cancel.clear()
                self._state, self._message, self._result = "running", "", {}
                self._experiment, self._label, self._stage = experiment, job.label or stage, stage
                self._done, self._total = 0, job.trials * job.episodes
            self._worker = threading.Thread(target=self._run, args=(stage, job), daemon=True)
            self._worker.start()
        elif request.command == ExperimentControl.Request.CANCEL:
            self._cancel.set()
        elif request.command != ExperimentControl.Request.STATUS:
            raise ValueError(f"unknown command {request.command}; use START (0), CANCEL (1) or STATUS (2)")
        with self._lock:
            response.experiment = self._experiment
            response.state = self._state
            response.episodes_done = self._done
            response.episodes_total = self._total
            response.result_json = json.dumps(self._result) if self._state == "done" else ""
            if self._state == "failed":
                response.status = Status(code=Status.FAILED_PRECONDITION, message=f"job failed: {self._message}")
        return response

    # -- worker ----------------------------------------------------------------------------
    def _peer(self, name: str, service: str) -> str:
        prefix = self.get_parameter(name).value
        return f"{prefix.rstrip('/')}/{service}" if prefix else service

    def _run(self, stage: str, job: LearningJob) -> None:
        caller = ServiceCaller(
            "agent_worker",
            namespace=graph_namespace(self.get_namespace()),
            context=self.context,
            timeout_s=float(self.get_parameter("call_timeout_s").value),
        )
        try:
            result = self._execute(caller, stage, job)
            with self._lock:
                self._state = "cancelled" if self._cancel.is_set() else "done"
                self._result = result
        except Exception as exc:
            with self._lock:
                self._state, self._message = "failed", str(exc)
            if self.context.ok():
                self.get_logger().error(f"job {self._label} failed: {exc}")
        finally:
            if self.context.ok():  # (a stop signal shut the context down under the job: nothing to tell)
                caller.destroy()
                self._publish_status(force=True)

    def _execute(self, caller: ServiceCaller, stage: str, job: LearningJob) -> dict:
        sim = self.get_parameter("source_sim" if stage == "source" else "target_sim").value
        env = SimClient(caller, sim, job.domain, job.trials, job.seed, job.domain_options)
        retriever = mapping = None
        if job.heuristic.type == "cases":
            h = job.heuristic
            if h.mapping is not None:
                mapping = np.asarray(h.mapping)
            else:
                table = caller.call(GetMappingTable, self._peer("mapper", "get_table"), GetMappingTable.Request())
                mapping = np.asarray(table.mapping.target_to_source)
            retriever = CaseRetriever(
                caller,
                self._peer("casebase", "query"),
                h.case_base,
                similarity=h.similarity,
                threshold=h.threshold,
                projections=None if h.projections is None else np.asarray(h.projections),
            )
        started = time.perf_counter()
        result = execute(
            job,
            env,
            retriever=retriever,
            mapping=mapping,
            on_episodes=self._on_episodes,
            should_stop=self._cancel.is_set,
        )
        learning_s = time.perf_counter() - started
        built = []
        for build, states, values in result.case_samples:
            reply = caller.call(
                BuildCaseBase, self._peer("casebase", "build"), build_request(build, env, states, values, job.domain)
            )
            built.append(reply.info.name)
        return {
            "label": job.label,
            "curves": result.curves.to_dict(),
            "learning_s": learning_s,
            "case_bases": built,
            "mapping": None if mapping is None else [int(v) for v in mapping],
        }

    def _on_episodes(self, batch) -> None:
        self.stats_pub.publish(stats_message(batch, self._experiment, self._label, self.get_clock().now().to_msg()))
        with self._lock:
            self._done += len(batch.trials)
        self._publish_status()

    def _publish_status(self, force: bool = False) -> None:
        now = time.monotonic()
        if not force and now - self._last_status < float(self.get_parameter("progress_period_s").value):
            return
        self._last_status = now
        with self._lock:
            msg = ExperimentStatus(
                experiment=self._experiment,
                algorithm=self._label,
                stage=self._stage,
                state=self._state,
                episodes_done=self._done,
                episodes_total=self._total,
                message=self._message,
            )
        msg.header.stamp = self.get_clock().now().to_msg()
        self.status_pub.publish(msg)

    def destroy_node(self) -> None:
        self._cancel.set()
        if self._worker is not None:
            self._worker.join(timeout=10.0)
        super().destroy_node()


def main(args=None) -> None:
    spin_node(AgentNode, args)


if __name__ == "__main__":
    main()
