"""The graph backend: the L3 nodes as processes, driven over DDS by an orchestrator.

``launch_graph`` starts the simulator (source and target), case-base, mapper and agent node
executables in one namespace; ``GraphClient`` drives them (the agent's ``run_job`` and the
mapper's ``learn`` actions, case-base services) and ``stages.run_graph`` runs an experiment's
stages through them.
Processes are stopped with SIGINT (then SIGKILL) and the Fast DDS shared-memory files that no
living process owns are removed.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from l3_agent.core.job import LearningJob, job_to_dict
from l3_agent.core.runner import LearningCurves
from l3_casebase.core import CaseBase
from l3_common.caller import ServiceCaller
from l3_common.lifecycle import PARENT_PID_ENV, STACKS_SIGNAL
from l3_common.shm import clean_stale_shm
from l3_msgs.action import LearnMapping, LearnStateMapping, RunJob
from l3_msgs.srv import DescribeCaseBase, ListCases, ResetDomain

NODES = (  # (package, executable, namespace below the graph's, node name)
    ("l3_sim", "sim_node", "source", "sim"),
    ("l3_sim", "sim_node", "target", "sim"),
    ("l3_casebase", "casebase_node", "casebase", "casebase"),
    ("l3_mapper", "mapper_node", "mapper", "mapper"),
    ("l3_agent", "agent_node", "agent", "agent"),
)


def _executable(package: str, name: str) -> str:
    from ament_index_python.packages import get_package_prefix

    path = Path(get_package_prefix(package)) / "lib" / package / name
    if not path.exists():
        raise FileNotFoundError(f"{path} is not installed; run `make build`")
    return str(path)


@dataclass
class Graph:
    namespace: str
    processes: list[subprocess.Popen] = field(default_factory=list)
    logs: list = field(default_factory=list)
    stuck: list[str] = field(default_factory=list)  # nodes killed after SIGINT did not stop them

    def stop(self, timeout_s: float = 10.0) -> None:
        """SIGINT every node, wait up to ``timeout_s`` for all; a node still running then is
        asked for its threads' stacks (``STACKS_SIGNAL``, into its log), named in ``stuck``
        and on stderr, and killed."""
        for proc in self.processes:
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
        deadline = time.monotonic() + timeout_s
        for index, proc in enumerate(self.processes):  # (launch_graph starts NODES in order, a log each)
            try:
                proc.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                with contextlib.suppress(ProcessLookupError):
                    proc.send_signal(STACKS_SIGNAL)
                    time.sleep(1.0)
                sub = NODES[index][2] if index < len(NODES) else f"pid {proc.pid}"
                self.stuck.append(sub)
                log = self.logs[index].name if index < len(self.logs) else "its log"
                print(f"l3: node {sub} (pid {proc.pid}) had not stopped {timeout_s:g} s after SIGINT; "
                      f"killed, its threads' stacks are in {log}", file=sys.stderr, flush=True)  # fmt: skip
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
        for log in self.logs:
            log.close()
        clean_stale_shm()

    def __enter__(self) -> Graph:
        return self

    def __exit__(self, *exc) -> None:
        self.stop()


MAPPER_KEYS = ("learning_rate", "bias", "iterations", "activation", "parallel", "source_consequences",
               "target_consequences", "after_reset")  # fmt: skip


def node_parameters(settings: dict) -> dict[str, dict]:
    """Each node's parameters, by its namespace below the graph's, for an experiment's settings.

    The simulators start on the experiment's source and target domains, the mapper's
    parameters are the experiment's ``mapping`` settings (so a ``learn`` goal without overrides
    learns the experiment's mapping), and every node records its service events as
    ``recording.service_introspection`` says (default ``contents``). ``launch_graph`` passes
    them as ``-p``; ``params_file_text`` writes them for ``ros2 launch``.
    """
    introspection = settings.get("recording", {}).get("service_introspection", "contents")
    introspection = "off" if introspection is False else str(introspection)  # (YAML 1.1 reads a bare off as false)
    out: dict[str, dict] = {sub: {"service_introspection": introspection} for _, _, sub, _ in NODES}
    out["source"]["domain"] = settings["source"]["domain"]
    out["target"]["domain"] = settings["target"]["domain"]
    out["mapper"].update({k: settings["mapping"][k] for k in MAPPER_KEYS if k in settings["mapping"]})
    return out


def params_file_text(experiment: str, parameters: dict[str, dict]) -> str:
    """A ROS 2 parameter file (``--params-file``) of ``parameters``: one section per node, its
    namespace matched below any graph namespace (``/**/source/sim``)."""
    doc = {f"/**/{sub}/{node}": {"ros__parameters": parameters[sub]} for _, _, sub, node in NODES}
    header = f"# The L3 nodes' parameters for experiment {experiment}: `l3 params {experiment}` writes this file.\n"
    return header + yaml.safe_dump(doc, sort_keys=False, default_flow_style=None)


def ros_argument_value(value) -> str:
    """``value`` as the YAML a ``-p key:=value`` argument needs (strings quoted where YAML would
    read them as something else: ``off`` is a string here, not false)."""
    return yaml.safe_dump(value, default_flow_style=True, width=2**20).removesuffix("\n...\n").strip()


def launch_graph(namespace: str, log_dir: Path, *, parameters: dict[str, dict] | None = None) -> Graph:
    """Start every L3 node as a process under ``/<namespace>``; logs go to ``log_dir``."""
    log_dir.mkdir(parents=True, exist_ok=True)
    clean_stale_shm()
    graph = Graph(namespace=namespace)
    try:
        for package, exe, sub, node in NODES:
            args = [_executable(package, exe), "--ros-args", "-r", f"__ns:=/{namespace}/{sub}", "-r", f"__node:={node}"]
            for key, value in (parameters or {}).get(sub, {}).items():
                args += ["-p", f"{key}:={ros_argument_value(value)}"]
            log = open(log_dir / f"{sub}.log", "w")  # noqa: SIM115 - closed by Graph.stop
            graph.logs.append(log)
            env = {**os.environ, PARENT_PID_ENV: str(os.getpid())}  # the node ends when this process dies
            graph.processes.append(
                subprocess.Popen(args, stdout=log, stderr=subprocess.STDOUT, start_new_session=True, env=env)
            )
    except Exception:
        graph.stop()
        raise
    return graph


class GraphClient:
    """Drives the nodes of one graph namespace (in-process nodes or processes alike)."""

    def __init__(self, namespace: str, *, context=None, timeout_s: float = 60.0):
        self.ns = "/" + namespace.strip("/") if namespace.strip("/") else ""
        self.caller = ServiceCaller("l3_orchestrator", context=context, timeout_s=timeout_s)

    def service(self, sub: str, name: str) -> str:
        return f"{self.ns}/{sub}/{name}"

    def wait_for_graph(self, timeout_s: float = 30.0) -> list[str]:
        """Block until every node's first service or action is discoverable; return their names."""
        services = [(ListCases, "casebase", "list"), (ResetDomain, "source", "reset"), (ResetDomain, "target", "reset")]
        actions = [(RunJob, "agent", "run_job"), (LearnMapping, "mapper", "learn"),
                   (LearnStateMapping, "mapper", "learn_state_mapping")]  # fmt: skip
        for srv, sub, name in services:
            self.caller.wait_for(srv, self.service(sub, name), timeout_s)
        for action, sub, name in actions:
            self.caller.wait_for_action(action, self.service(sub, name), timeout_s)
        return [self.service(sub, name) for _, sub, name in services + actions]

    @staticmethod
    def job_settings(experiment: str, stage: str, job: LearningJob) -> str:
        """A ``run_job`` goal's ``settings_yaml`` for ``job``."""
        return yaml.safe_dump({"experiment": experiment, "stage": stage, "job": job_to_dict(job)}, allow_unicode=True)

    def start_job(self, experiment: str, stage: str, job: LearningJob, progress=None):
        """Send the agent a ``run_job`` goal; returns the accepted ``PendingGoal``.

        ``progress(k)`` is told each time k more episodes have ended (from the feedback)."""
        settings = self.job_settings(experiment, stage, job)
        done = [0]

        def on_feedback(message) -> None:
            now = int(message.feedback.episodes_done)
            if progress is not None and now > done[0]:
                progress(now - done[0])
            done[0] = max(done[0], now)

        goal = RunJob.Goal(settings_yaml=settings, controller=self.caller.node.get_fully_qualified_name())
        return self.caller.send_goal(RunJob, self.service("agent", "run_job"), goal, feedback=on_feedback)

    def run_job(self, experiment: str, stage: str, job: LearningJob, progress=None) -> dict:
        """Run one job through the agent and return its outputs (curves, learning_s, ...)."""
        result = self.start_job(experiment, stage, job, progress).result()
        if result.state != "done":
            raise RuntimeError(f"agent job {job.label or stage} ended as {result.state}: {result.status.message}")
        return json.loads(result.result_json)

    def learn_mapping(self, settings: dict, source_domain: str, target_domain: str, seed: int):
        """Learn the mapping through the mapper's ``learn`` action; ``settings``' Hebbian keys
        (learning_rate, bias, iterations, activation, parallel) override its parameters."""
        from l3_mapper.conversions import OVERRIDABLE

        overrides = {k: settings[k] for k in OVERRIDABLE if k in settings}
        goal = LearnMapping.Goal(
            source_domain=source_domain,
            target_domain=target_domain,
            seed=seed,
            overrides_yaml=yaml.safe_dump(overrides) if overrides else "",
        )
        return self.caller.send_goal(LearnMapping, self.service("mapper", "learn"), goal).result().mapping

    def learn_state_mapping(self, source_domain: str, target_domain: str, source_options: dict,
                            target_options: dict, transitions: int, degree: int, seed: int, copies: int):  # fmt: skip
        """The state mapping learned by the mapper's ``learn_state_mapping`` action (the mapper
        steps both simulator nodes), as the core's ``StateMapping``; the arguments are
        ``outputs.learn_here``'s."""
        from l3_mapper.conversions import state_mapping_of_result

        goal = LearnStateMapping.Goal(
            source_domain=source_domain,
            target_domain=target_domain,
            source_options_yaml=yaml.safe_dump(source_options) if source_options else "",
            target_options_yaml=yaml.safe_dump(target_options) if target_options else "",
            transitions=transitions,
            degree=degree,
            copies=copies,
            seed=seed,
        )
        return state_mapping_of_result(
            self.caller.send_goal(LearnStateMapping, self.service("mapper", "learn_state_mapping"), goal).result()
        )

    def insert_case_base(self, cb: CaseBase) -> None:
        """Put an in-process case base into the case-base node (under its own name)."""
        from l3_casebase.conversions import case_messages
        from l3_msgs.srv import InsertCases

        request = InsertCases.Request(name=cb.name, source_domain=cb.source_domain, state_names=list(cb.state_names),
                                      action_names=list(cb.action_names), cases=case_messages(cb))  # fmt: skip
        self.caller.call(InsertCases, self.service("casebase", "insert"), request)

    def describe(self, name: str):
        """The case-base node's ``CaseBaseInfo`` of case base ``name``."""
        request = DescribeCaseBase.Request(name=name)
        return self.caller.read(DescribeCaseBase, self.service("casebase", "describe"), request).case_bases[0]

    def case_base(self, name: str) -> CaseBase:
        info = self.describe(name)
        listed = self.caller.read(ListCases, self.service("casebase", "list"), ListCases.Request(name=name))
        return CaseBase(
            name,
            info.source_domain,
            tuple(info.state_names),
            tuple(info.action_names),
            np.array([c.problem for c in listed.cases]).reshape(-1, info.dimension),
            [c.action for c in listed.cases],
            [c.expected_return for c in listed.cases],
            construction=info.construction,
            metadata=json.loads(info.metadata_json or "{}"),
            created=info.created,
        )

    def case_usage(self, name: str, label: str = "") -> list:
        """The case base's usage records (``l3_msgs/msg/CaseUsage``), one learner's or all."""
        from l3_msgs.srv import GetCaseUsage

        request = GetCaseUsage.Request(name=name, label=label)
        return list(self.caller.read(GetCaseUsage, self.service("casebase", "usage"), request).usage)

    def destroy(self) -> None:
        self.caller.destroy()


def curves_of(result: dict) -> LearningCurves:
    return LearningCurves.from_dict(result["curves"])
