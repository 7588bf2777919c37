"""Agent node: runs L3 learning stages by driving the simulator, case-base and mapper nodes.

A ``run_job`` goal carries one learning job (YAML: ``experiment``, ``stage`` source|target,
``job``: the LearningJob settings). The goal runs on a thread of the node's multi-threaded
executor with its own client node: every lockstep tick is one ``step`` call to the stage's
simulator (N trials at once; the learners' weight updates run while it is out) and, for
CB-HARL, one batched ``query`` to the case base (with ``heuristic.per_trial``, one per trial,
each to the trial's own case base). A source job ends by sampling the learned Q
and calling the case base's ``build`` for each requested construction. The job holds the
simulator's lease (owner: the job's client node) and releases it at the end.

A job stops early, with the curves so far, when its goal is cancelled (state ``cancelled``)
or when its controller vanished: the node the goal names in ``controller`` (or, if it names
none, every ``run_job`` client) has been off the graph for ``controller_timeout_s`` (state
``stopped``, goal aborted, the reason in the result, the status message and the log).

Actions (relative to the node's namespace):
    run_job (l3_msgs/action/RunJob): one job at a time (a second goal is aborted with
        FAILED_PRECONDITION). Feedback (every progress_period_s): episodes done in total and
        per trial, each trial's latest return and xi. Result: the curves, ``learning_s`` (the
        wall time of the learning and, for a source job, its Q sampling), the case bases built.

Services: none of its own (parameters only).

Topics (published):
    episode_stats (l3_msgs/msg/EpisodeStats): the episodes that ended, per tick. Reliable,
        keep-last 1000: the recorder must not lose an episode.
    curve (l3_msgs/msg/CurvePoint): the live learning curve, one point per episode index once
        every trial has finished it: the trials' mean return, steps, rewarded steps (the
        humanoid's goals), xi and heuristic share, and agent-steps per second
        (``l3_agent.core.live_curve``). Reliable, keep-last 1000, as episode_stats.
    status (l3_msgs/msg/ExperimentStatus): progress, at most every progress_period_s and at
        every state change. Reliable, transient-local, depth 1: a late joiner gets the latest.
    case_usage (l3_msgs/msg/CaseUsage): at the end of every CB-HARL job, how it used each case
        (uses, episodes, return after use, credit, weight); also sent to the case base's
        ``record_usage``. Reliable, transient-local, depth 10: the recorder gets it even if
        it joins late. A job on per-trial case bases (``heuristic.per_trial``) publishes none
        (its result's ``case_usage`` says why; its curves hold the statistics).

Peers are named relative to the graph namespace, the parent of this node's namespace (node
``/l3/agent`` finds ``/l3/source``); absolute names work too.

Parameters (at the next job; progress_period_s and controller_timeout_s at once):
    source_sim (string, "source"): namespace of the source-domain simulator node.
    target_sim (string, "target"): namespace of the target-domain simulator node.
    casebase (string, "casebase"): namespace of the case-base node.
    mapper (string, "mapper"): namespace of the mapper node.
    call_timeout_s (double, 30.0): how long a peer may take to answer one call (s).
    retrieval_timeout_s (double, 2.0): a case query (or the mapper's table) unanswered this long
        counts its node as gone: the job goes on as plain RL (no case matches, as in the paper)
        and tries it again every peer_retry_s; logged once, on the status topic, in the result.
    peer_retry_s (double, 2.0): how often a gone case base or mapper is tried again (s).
    progress_period_s (double, 1.0): period of the feedback and status messages (s).
    controller_timeout_s (double, 10.0): a job stops when its controller was off the graph for
        this long (s).
    service_introspection (string, "off"): off | metadata | contents: publish each service's
        request/response events on <service>/_service_event (recorded to the bag).
"""

from __future__ import annotations

import functools
import json
import threading
import time

import numpy as np
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from l3_agent.conversions import build_request, curve_message, parse_start, stats_message
from l3_agent.core.job import LearningJob, case_base_names, execute
from l3_agent.core.live_curve import LiveCurve
from l3_common.caller import ServiceCaller, graph_namespace
from l3_common.case_usage import usage_message
from l3_common.clients import CaseRetriever, ResilientCases, SimClient
from l3_common.lifecycle import spin_node
from l3_common.parameters import Spec, declare, namespace_name
from l3_common.service import cancellable_action_server, declare_service_introspection, failure_status
from l3_msgs.action import RunJob
from l3_msgs.msg import CaseUsage, CurvePoint, EpisodeStats, ExperimentStatus, Status
from l3_msgs.srv import BuildCaseBase, GetMappingTable, RecordCaseUsage

EVENTS_QOS = QoSProfile(depth=1000, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE)
STATUS_QOS = QoSProfile(
    depth=1,
    history=HistoryPolicy.KEEP_LAST,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
USAGE_QOS = QoSProfile(
    depth=10,
    history=HistoryPolicy.KEEP_LAST,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
CONTROLLER_CHECK_S = 0.5  # how often a running job looks for its action clients

PARAMETERS = (
    Spec("source_sim", "source", "namespace of the source-domain simulator node", check=namespace_name),
    Spec("target_sim", "target", "namespace of the target-domain simulator node", check=namespace_name),
    Spec("casebase", "casebase", "namespace of the case-base node", check=namespace_name),
    Spec("mapper", "mapper", "namespace of the mapper node", check=namespace_name),
    Spec("call_timeout_s", 30.0, "how long a peer may take to answer one call (s)", low=0.01, high=3600.0),
    Spec("progress_period_s", 1.0, "period of the feedback and status messages (s)", low=0.01, high=3600.0),
    Spec(
        "retrieval_timeout_s",
        2.0,
        "a case query unanswered this long: the case base is gone (s)",
        low=0.01,
        high=3600.0,
    ),
    Spec("peer_retry_s", 2.0, "how often a gone case base or mapper is tried again (s)", low=0.01, high=3600.0),
    Spec(
        "controller_timeout_s",
        10.0,
        "a job stops when its controller was off the graph this long (s)",
        low=0.5,
        high=86400.0,
    ),
)


class JobProgress:
    """What a running job has done: episodes per trial, each trial's latest return and xi."""

    def __init__(self, trials: int, episodes: int):
        self.total = trials * episodes
        self.trial_episodes = np.zeros(trials, dtype=np.int64)
        self.latest_returns = np.full(trials, np.nan)
        self.xi = np.full(trials, np.nan)

    @property
    def done(self) -> int:
        return int(self.trial_episodes.sum())

    def add(self, batch) -> None:
        trials = np.asarray(batch.trials, dtype=np.int64)
        self.trial_episodes[trials] += 1
        self.latest_returns[trials] = batch.returns
        self.xi[trials] = batch.xi

    def feedback(self) -> RunJob.Feedback:
        return RunJob.Feedback(
            episodes_done=self.done,
            episodes_total=self.total,
            trial_episodes=[int(v) for v in self.trial_episodes],
            latest_returns=[float(v) for v in self.latest_returns],
            xi=[float(v) for v in self.xi],
        )


class AgentNode(Node):
    def __init__(self, **kwargs):
        super().__init__("agent", **kwargs)
        declare(self, PARAMETERS)
        self.stats_pub = self.create_publisher(EpisodeStats, "episode_stats", EVENTS_QOS)
        self.curve_pub = self.create_publisher(CurvePoint, "curve", EVENTS_QOS)
        self._curve = LiveCurve(1, time.monotonic())
        self.status_pub = self.create_publisher(ExperimentStatus, "status", STATUS_QOS)
        self.usage_pub = self.create_publisher(CaseUsage, "case_usage", USAGE_QOS)
        self._busy = threading.Lock()  # one job at a time
        self._stop = threading.Event()  # set by destroy_node: a running job ends
        self._state, self._message, self._experiment, self._label, self._stage = "idle", "", "", "", ""
        self._progress = JobProgress(0, 0)
        self._last_status = 0.0
        self._run_job = cancellable_action_server(self, RunJob, "run_job", self._on_run_job)
        self._feedback_topic = self.resolve_topic_name("run_job") + "/_action/feedback"
        declare_service_introspection(self)
        self._publish_status(force=True)

    # -- run_job (action) ------------------------------------------------------------------
    def _on_run_job(self, goal_handle) -> RunJob.Result:
        result = RunJob.Result(state="failed")
        if not self._busy.acquire(blocking=False):
            result.status = Status(
                code=Status.FAILED_PRECONDITION, message=f"run_job: a job is running ({self._experiment}/{self._label})"
            )
            goal_handle.abort()
            return result
        try:
            experiment, stage, job = parse_start(goal_handle.request.settings_yaml)
            self._experiment, self._label, self._stage = experiment, job.label or stage, stage
            self._progress = JobProgress(job.trials, job.episodes)
            self._curve = LiveCurve(job.trials, time.monotonic())
            self._set_state("running")
            stop = self._stopper(goal_handle)
            outputs = self._execute(stage, job, goal_handle, stop)
            result.learning_s = outputs["learning_s"]
            result.case_bases = outputs["case_bases"]
            result.result_json = json.dumps(outputs)
            if not stop():
                result.state = "done"
                goal_handle.succeed()
            else:  # cancelled on request, or stopped (its controller vanished, the node stopping)
                done, total = self._progress.done, self._progress.total
                result.state = "cancelled" if goal_handle.is_cancel_requested else "stopped"
                self._message = self._message or f"{result.state} after {done} of {total} episodes"
                result.status.message = f"run_job: {self._message}"
                (goal_handle.canceled if goal_handle.is_cancel_requested else goal_handle.abort)()
        except Exception as exc:
            if not self.context.ok():  # a stop signal shut the context down under the job
                return result
            result.status = failure_status(self, "run_job", exc)
            self._message = result.status.message
            goal_handle.abort()
        finally:
            result.episodes_done, result.episodes_total = self._progress.done, self._progress.total
            self._set_state(result.state)
            self._busy.release()
        return result

    def _controller_present(self, controller: str) -> bool:
        if not controller:
            return self.count_subscribers(self._feedback_topic) > 0  # (every action client subscribes)
        nodes = self.get_node_names_and_namespaces()
        return any(f"{ns.rstrip('/')}/{name}" == controller for name, ns in nodes)

    def _stopper(self, goal_handle):
        """``should_stop`` of a job: its goal cancelled, the node stopping, or its controller gone
        (once true, it stays true)."""
        seen = [time.monotonic()]
        checked = [0.0]
        stopped = [False]
        controller = goal_handle.request.controller

        def stop() -> bool:
            if stopped[0] or goal_handle.is_cancel_requested or self._stop.is_set() or not self.context.ok():
                stopped[0] = True
                return True
            now = time.monotonic()
            if now - checked[0] >= CONTROLLER_CHECK_S:
                checked[0] = now
                if self._controller_present(controller):
                    seen[0] = now
                elif now - seen[0] > self.get_parameter("controller_timeout_s").value:
                    who = controller or "no run_job client"
                    self._message = f"stopped: {who} off the graph for {now - seen[0]:.1f} s (its controller vanished)"
                    self.get_logger().warning(f"job {self._label}: {self._message}")
                    stopped[0] = True
            return stopped[0]

        return stop

    def _peer(self, name: str, service: str) -> str:
        prefix = self.get_parameter(name).value
        return f"{prefix.rstrip('/')}/{service}" if prefix else service

    def _execute(self, stage: str, job: LearningJob, goal_handle, stop) -> dict:
        caller = ServiceCaller(
            "agent_worker",
            namespace=graph_namespace(self.get_namespace()),
            context=self.context,
            timeout_s=float(self.get_parameter("call_timeout_s").value),
        )
        sim = self.get_parameter("source_sim" if stage == "source" else "target_sim").value
        env = SimClient(caller, sim, job.domain, job.trials, job.seed, job.domain_options,
                        first_trial=job.first_trial)  # fmt: skip
        try:
            retriever = mapping = None
            outages: list[dict] = []
            if job.heuristic.type == "cases":
                cases = self._resilient_cases(caller, job, env, outages)
                mapping = cases.mapping
                retriever = cases
                if job.heuristic.per_trial:  # each trial queries its own case base
                    retriever = [functools.partial(cases, case_base=name) for name in case_base_names(job)]
            started = time.perf_counter()
            result = execute(
                job,
                env,
                retriever=retriever,
                mapping=mapping,
                on_episodes=lambda batch: self._on_episodes(batch, goal_handle),
                should_stop=stop,
            )
            learning_s = time.perf_counter() - started
            built = []
            if not stop():  # (a stopped source job's half-learned Q builds no case base)
                for build, states, values in result.case_samples:
                    request = build_request(build, env, states, values, job.domain)
                    built.append(caller.call(BuildCaseBase, self._peer("casebase", "build"), request).info.name)
            usage = None
            if result.curves.cases is not None and job.heuristic.per_trial:  # (no one case base holds them)
                usage = {
                    "case_base": job.heuristic.case_base,
                    "recorded": False,
                    "reason": "per-trial case bases: the statistics are per case index over every trial's base",
                }
            elif result.curves.cases is not None:
                usage = self._record_usage(caller, usage_message(result.curves.cases, self._experiment, self._label,
                                                                 job.heuristic.case_base))  # fmt: skip
            return {
                "label": job.label,
                "case_usage": usage,
                "curves": result.curves.to_dict(),
                "learning_s": learning_s,
                "case_bases": built,
                "mapping": None if mapping is None else [int(v) for v in mapping],
                "peer_outages": outages,
            }
        finally:
            if self.context.ok():  # (a stop signal shut the context down under the job: nothing to tell)
                env.release()
                caller.destroy()

    def _record_usage(self, caller: ServiceCaller, msg: CaseUsage) -> dict:
        """Publish a job's case usage and store it in the case base; a case base that does not
        take it costs the job nothing (its result says why, and still holds the statistics)."""
        self.usage_pub.publish(msg)
        try:
            caller.call(RecordCaseUsage, self._peer("casebase", "record_usage"), RecordCaseUsage.Request(usage=msg),
                        timeout_s=self.get_parameter("retrieval_timeout_s").value)  # fmt: skip
        except Exception as exc:  # a gone or refusing case base
            self.get_logger().warning(f"job {self._label}: case usage not stored in the case base: {exc}")
            return {"case_base": msg.case_base, "recorded": False, "reason": str(exc)}
        return {"case_base": msg.case_base, "recorded": True, "reason": ""}

    def _resilient_cases(
        self, caller: ServiceCaller, job: LearningJob, env: SimClient, outages: list
    ) -> ResilientCases:
        """The job's case retrieval, going on as plain RL while the case base or mapper is gone
        (each outage is logged, put on the status topic and listed in the result)."""
        h = job.heuristic
        p = self.get_parameter
        retriever = CaseRetriever(
            caller,
            self._peer("casebase", "query"),
            h.case_base,
            similarity=h.similarity,
            threshold=h.threshold,
            projections=None if h.projections is None else np.asarray(h.projections),
        )

        def fetch_mapping() -> np.ndarray:
            request = GetMappingTable.Request()
            table = caller.read(GetMappingTable, self._peer("mapper", "get_table"), request,
                                timeout_s=p("retrieval_timeout_s").value)  # fmt: skip
            return np.asarray(table.mapping.target_to_source)

        def on_change(peer: str, up: bool, reason: str) -> None:
            done = self._progress.done
            if up:
                outages[-1]["back_at_episodes_done"] = done
                self._message = f"{peer} answers again at {done} episodes: cases are used again"
                self.get_logger().info(f"job {self._label}: {self._message}")
            else:
                outages.append({"peer": peer, "reason": reason, "down_at_episodes_done": done})
                self._message = f"{peer} gone at {done} episodes ({reason}): plain RL until it answers"
                self.get_logger().warning(f"job {self._label}: {self._message}")
            self._publish_status(force=True)

        if h.mapping is None:
            env.reset()  # (the action names; the job's own reset restarts the same streams)
        return ResilientCases(
            retriever,
            None if h.mapping is None else np.asarray(h.mapping),
            fetch_mapping,
            len(h.mapping) if h.mapping is not None else len(env.action_names),
            timeout_s=p("retrieval_timeout_s").value,
            retry_s=p("peer_retry_s").value,
            on_change=on_change,
        )

    def _on_episodes(self, batch, goal_handle) -> None:
        stamp = self.get_clock().now().to_msg()
        self.stats_pub.publish(stats_message(batch, self._experiment, self._label, stamp))
        for point in self._curve.add(batch, time.monotonic()):
            self.curve_pub.publish(curve_message(point, self._experiment, self._label, stamp))
        self._progress.add(batch)
        if self._publish_status():
            goal_handle.publish_feedback(self._progress.feedback())

    def _set_state(self, state: str) -> None:
        self._state = state
        if state == "running":
            self._message = ""
        self._publish_status(force=True)

    def _publish_status(self, force: bool = False) -> bool:
        """Publish the status if ``progress_period_s`` passed (or ``force``); say whether it did."""
        now = time.monotonic()
        if not force and now - self._last_status < float(self.get_parameter("progress_period_s").value):
            return False
        self._last_status = now
        msg = ExperimentStatus(
            experiment=self._experiment,
            algorithm=self._label,
            stage=self._stage,
            state=self._state,
            episodes_done=self._progress.done,
            episodes_total=self._progress.total,
            message=self._message,
        )
        msg.header.stamp = self.get_clock().now().to_msg()
        if self.context.ok():
            self.status_pub.publish(msg)
        return True

    def destroy_node(self) -> None:
        self._stop.set()
        if self._busy.acquire(timeout=10.0):  # the running job (if any) sees the stop within a tick
            self._busy.release()
        self._run_job.destroy()
        super().destroy_node()


def main(args=None) -> None:
    spin_node(AgentNode, args, threads=4)


if __name__ == "__main__":
    main()
