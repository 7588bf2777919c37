"""The graph backend: the L3 nodes as processes, driven over DDS by an orchestrator.

``launch_graph`` starts the simulator (source and target), case-base, mapper and agent node
executables in one namespace; ``GraphClient`` drives them (agent ``control``, mapper
``learn``, case-base ``list``) and ``run_graph`` runs an experiment's stages through them.
Processes are stopped with SIGINT (then SIGKILL) and the Fast DDS shared-memory files that no
living process owns are removed.
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from l3_agent.core.job import LearningJob, job_to_dict
from l3_agent.core.runner import LearningCurves
from l3_casebase.core import CaseBase
from l3_common.caller import ServiceCaller
from l3_common.lifecycle import PARENT_PID_ENV
from l3_common.shm import clean_stale_shm
from l3_msgs.srv import DescribeCaseBase, ExperimentControl, LearnMapping, ListCases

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

    def stop(self, timeout_s: float = 10.0) -> None:
        for proc in self.processes:
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
        deadline = time.monotonic() + timeout_s
        for proc in self.processes:
            try:
                proc.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
        for log in self.logs:
            log.close()
        clean_stale_shm()

    def __enter__(self) -> Graph:
        return self

    def __exit__(self, *exc) -> None:
        self.stop()


def mapper_parameters(mapping: dict) -> dict:
    """The mapper node's parameters for an experiment's ``mapping`` settings that its ``learn``
    request does not carry (how consequences are measured, Eq. 10)."""
    keys = ("source_consequences", "target_consequences", "after_reset")
    return {k: mapping[k] for k in keys if k in mapping}


def launch_graph(namespace: str, log_dir: Path, *, parameters: dict[str, dict] | None = None) -> Graph:
    """Start every L3 node as a process under ``/<namespace>``; logs go to ``log_dir``."""
    log_dir.mkdir(parents=True, exist_ok=True)
    clean_stale_shm()
    graph = Graph(namespace=namespace)
    try:
        for package, exe, sub, node in NODES:
            args = [_executable(package, exe), "--ros-args", "-r", f"__ns:=/{namespace}/{sub}", "-r", f"__node:={node}"]
            for key, value in (parameters or {}).get(sub, {}).items():
                args += ["-p", f"{key}:={value}"]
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
        """Block until every node's first service is discoverable; return their names."""
        wanted = [
            (ExperimentControl, "agent", "control"),
            (LearnMapping, "mapper", "learn"),
            (ListCases, "casebase", "list"),
        ]
        from l3_msgs.srv import ResetDomain

        wanted += [(ResetDomain, "source", "reset"), (ResetDomain, "target", "reset")]
        for srv, sub, name in wanted:
            self.caller.wait_for(srv, self.service(sub, name), timeout_s)
        return [self.service(sub, name) for _, sub, name in wanted]

    def run_job(self, experiment: str, stage: str, job: LearningJob, progress=None, poll_s: float = 0.2) -> dict:
        settings = yaml.safe_dump(
            {"experiment": experiment, "stage": stage, "job": job_to_dict(job)}, allow_unicode=True
        )
        control = self.service("agent", "control")
        self.caller.call(ExperimentControl, control, ExperimentControl.Request(command=0, settings_yaml=settings))
        done = 0
        while True:
            r = self.caller.call(ExperimentControl, control, ExperimentControl.Request(command=2))
            if progress is not None and r.episodes_done > done:
                progress(r.episodes_done - done)
                done = r.episodes_done
            if r.state == "done":
                return json.loads(r.result_json)
            if r.state in ("cancelled", "idle"):
                raise RuntimeError(f"agent job {job.label or stage} ended as {r.state}")
            time.sleep(poll_s)

    def learn_mapping(self, settings: dict, source_domain: str, target_domain: str, seed: int):
        request = LearnMapping.Request(
            source_domain=source_domain,
            target_domain=target_domain,
            iterations=int(settings["iterations"]),
            learning_rate=float(settings.get("learning_rate", math.nan)),
            bias=float(settings.get("bias", math.nan)),
            activation=settings.get("activation", ""),
            parallel=int(settings.get("parallel", 0)),
            seed=seed,
        )
        return self.caller.call(LearnMapping, self.service("mapper", "learn"), request, timeout_s=600).mapping

    def insert_case_base(self, cb: CaseBase) -> None:
        """Put an in-process case base into the case-base node (under its own name)."""
        from l3_casebase.conversions import case_messages
        from l3_msgs.srv import InsertCases

        request = InsertCases.Request(name=cb.name, source_domain=cb.source_domain, state_names=list(cb.state_names),
                                      action_names=list(cb.action_names), cases=case_messages(cb))  # fmt: skip
        self.caller.call(InsertCases, self.service("casebase", "insert"), request)

    def case_base(self, name: str) -> CaseBase:
        info = self.caller.call(
            DescribeCaseBase, self.service("casebase", "describe"), DescribeCaseBase.Request(name=name)
        ).case_bases[0]
        listed = self.caller.call(ListCases, self.service("casebase", "list"), ListCases.Request(name=name))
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

    def destroy(self) -> None:
        self.caller.destroy()


def curves_of(result: dict) -> LearningCurves:
    return LearningCurves.from_dict(result["curves"])
