"""A stateful property test of the live node graph (issue 37): hypothesis' ``RuleBasedStateMachine``.

Rules lease, reset, step and release the source simulator, build, insert, query, describe,
export and import case bases, map target actions, cancel a RunJob goal of the agent (which then
runs the next one to its end), kill the target simulator under a running RunJob (the goal must
end, failed with UNAVAILABLE; the simulator started again, the next goal runs to its end), and
kill the case-base node (SIGKILL, then started again on the same database), kill the case-base or
mapper node under a running L3 RunJob (the goal must run to its end as plain RL while the peer
is gone, every outage it lists that peer's; the node started again), in generated orders
with generated payloads, valid ones and broken ones. ``GraphModel`` is what the graph must hold
by then — who holds the lease, the simulator's domain and trial count, every stored case base's
size, every exported file — and each rule checks the answer against it (OK exactly where the
model says the request is valid, the documented refusal where it says not); after every rule,
every node process is alive. Every answer is a documented Status code (never INTERNAL, never
none: a hang raises).

The payloads are drawn mostly valid for the model's current state (the lease holder steps with
one in-range action per trial), so most ``step`` and ``map`` requests get past their
preconditions and reach the code behind them; the tally counts how many did.

    python tests/graph_states.py --requests 10000    # the long run: that many requests per service
                                                     # (the faults in one sequence in 25, drawn: --fault-every)

``tests/test_graph_states.py`` runs a short seed-fixed slice in the suite.
"""

from __future__ import annotations

import json
import signal
import subprocess
import time
from dataclasses import dataclass, field

import numpy as np
from hypothesis import strategies as st
from hypothesis.stateful import RuleBasedStateMachine, initialize, invariant, precondition, rule

from l3_casebase.core import required_samples
from l3_msgs.msg import Case, Status

DOCUMENTED = {0, 1, 2, 3, 4}  # OK, INVALID_ARGUMENT, NOT_FOUND, FAILED_PRECONDITION, UNAVAILABLE
OWNERS = ("alice", "bob")
DOMAINS = {"mountain_car_2d": (2, 3), "mountain_car_3d": (4, 5)}  # name: (dimension, actions)
CASE_NAMES = ("cb1", "cb2", "cb3")
FILES = ("out/a.csv", "out/b.json", "../outside.csv", "/etc/l3.csv")
PEERS = ("casebase", "mapper")  # the L3 job's peers a fault kills, in turn
TARGET_ACTIONS = ("neutral", "west", "east", "south", "north")  # the 3D car's, the mapper's target
CB_FIELDS = {"source_domain": "mountain_car_2d", "state_names": ["x", "x_dot"],
             "action_names": ["left", "neutral", "right"]}  # fmt: skip


@dataclass
class GraphModel:
    """What the graph holds, as the requests so far must have left it."""

    holder: str | None = None
    domain: str = "mountain_car_2d"
    trials: int = 1
    cases: dict[str, int] = field(default_factory=dict)  # stored case base -> its number of cases
    files: dict[str, int] = field(default_factory=dict)  # exported file -> its number of cases
    tally: dict[str, dict[str, int]] = field(default_factory=dict)  # service -> {"ok": n, "refused": m}
    faults: dict[str, int] = field(default_factory=dict)  # fault injected mid-job -> how often

    def count(self, service: str, code: int) -> None:
        entry = self.tally.setdefault(service, {"ok": 0, "refused": 0})
        entry["ok" if code == Status.OK else "refused"] += 1

    def injected(self, fault: str) -> None:
        self.faults[fault] = self.faults.get(fault, 0) + 1


class GraphRig:
    """The running graph the machine talks to: its processes, a caller, the model."""

    def __init__(self, graph, client, ns: str, fault_every: int = 1, progress=None):
        self.graph, self.client, self.ns = graph, client, ns
        self.model = GraphModel()
        self.fault_every = fault_every  # faults (kills, cancels) in one sequence in n (drawn)
        self.progress = progress  # a tqdm bar of sequences, or None

    def sequence_started(self) -> None:
        if self.progress is not None:
            self.progress.update(1)
            self.progress.set_postfix(requests=sum(sum(t.values()) for t in self.model.tally.values()),
                                      faults=sum(self.model.faults.values()), refresh=False)  # fmt: skip

    def call(self, srv, sub: str, request):
        """The answer of ``/<ns>/<sub>`` to ``request`` (a documented code, counted)."""
        response = self.client.caller.call(srv, f"/{self.ns}/{sub}", request, check=False, timeout_s=30.0)
        code = response.status.code
        assert code in DOCUMENTED, f"{sub}: {code} {response.status.message}"
        self.model.count(sub, code)
        return response

    def restart(self, index: int, *, wait_answer: bool = True) -> None:
        """SIGKILL node process ``index`` and start it again with the same arguments and log
        (``wait_answer``: until the case-base node answers)."""
        proc = self.graph.processes[index]
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        log = self.graph.logs[index]
        self.graph.processes[index] = subprocess.Popen(proc.args, stdout=log, stderr=subprocess.STDOUT,
                                                       start_new_session=True)  # fmt: skip
        if wait_answer:
            self.wait_for_casebase()

    def wait_for_casebase(self) -> None:
        """Until the (restarted) case-base node answers."""
        from l3_msgs.srv import DescribeCaseBase

        self._answered(DescribeCaseBase, "casebase/describe", DescribeCaseBase.Request())

    def relearn_mapping(self) -> None:
        """Until the restarted mapper answers (it keeps no mapping across a restart), then its
        mapping learned again as at the start: the source simulator's lease given up by its
        holder, the learning (``parallel`` 2D cars), then the simulator brought back to the
        model's start (``source_to_start``)."""
        from l3_msgs.srv import MapAction, ReleaseDomain

        self._answered(MapAction, "mapper/map", MapAction.Request(target_action=TARGET_ACTIONS[0]))
        if self.model.holder is not None:
            self.call(ReleaseDomain, "source/release", ReleaseDomain.Request(owner=self.model.holder))
        self.client.learn_mapping(MAPPING_SETTINGS, "mountain_car_2d", "mountain_car_3d", 0)
        self.source_to_start()

    def source_to_start(self) -> None:
        """The source simulator at the model's start: the 2D car, one trial, no lease."""
        from l3_msgs.srv import ReleaseDomain, ResetDomain

        start = self.call(ResetDomain, "source/reset", ResetDomain.Request(owner="setup", domain="mountain_car_2d",
                                                                            num_trials=1))  # fmt: skip
        assert start.status.code == Status.OK, start.status.message
        done = self.call(ReleaseDomain, "source/release", ReleaseDomain.Request(owner="setup"))
        assert done.status.code == Status.OK, done.status.message
        self.model.holder, self.model.domain, self.model.trials = None, "mountain_car_2d", 1

    def build_job_cases(self, num_cases: int = 40) -> None:
        """The L3 job's case base, 2D-car cases over the car's box (in the model too)."""
        from l3_msgs.srv import BuildCaseBase

        rng = np.random.default_rng(0)
        states = rng.uniform([-1.2, -0.07], [0.6, 0.07], (num_cases, 2))
        values = rng.permuted(np.tile(np.arange(3.0), (num_cases, 1)), axis=1)
        request = BuildCaseBase.Request(name=JOB_CASES, construction="argmax", num_cases=num_cases, dimension=2,
                                        sample_states=states.ravel().tolist(), sample_values=values.ravel().tolist(),
                                        overwrite=True, **CB_FIELDS)  # fmt: skip
        answer = self.call(BuildCaseBase, "casebase/build", request)
        assert answer.status.code == Status.OK, answer.status.message
        self.model.cases[JOB_CASES] = num_cases

    def wait_for_sim(self) -> None:
        """Until the restarted target simulator answers (a release by nobody: a no-op)."""
        from l3_msgs.srv import ReleaseDomain

        self._answered(ReleaseDomain, "target/release", ReleaseDomain.Request(owner="nobody"))

    def _answered(self, srv, sub: str, request, timeout_s: float = 60.0) -> None:
        self.client.wait_for_graph(timeout_s=timeout_s)
        # (a request sent before the new server matched is lost: a read is sent again; the probes
        # here are refused or idempotent, so answered twice with no harm)
        self.client.caller.read(srv, f"/{self.ns}/{sub}", request, check=False, timeout_s=timeout_s)


def machine(rig: GraphRig):
    """The state machine class over ``rig`` (the graph and its model outlive each example)."""
    from l3_msgs.srv import (
        BuildCaseBase,
        CaseBaseFile,
        DescribeCaseBase,
        InsertCases,
        MapAction,
        QueryCases,
        ReleaseDomain,
        ResetDomain,
        StepDomain,
    )

    m = rig.model

    def owner_of(who: str) -> str:
        return (m.holder or OWNERS[0]) if who == "holder" else who

    class GraphMachine(RuleBasedStateMachine):
        def __init__(self):
            super().__init__()
            rig.sequence_started()
            self._set_quiet(False)  # (a faults-sometimes machine draws it first in every sequence)

        def _set_quiet(self, quiet: bool) -> None:
            """``quiet``: a sequence without faults, none of the four below."""
            self.killed = quiet  # one kill per generated sequence at most (a restart takes seconds)
            self.cancelled = quiet  # and one cancelled job
            self.sim_killed = quiet  # and one simulator killed under a job
            self.peer_killed = quiet  # and one case base or mapper killed under an L3 job

        @rule(who=st.sampled_from(["holder", "holder", *OWNERS]),
              domain=st.sampled_from([*DOMAINS, "", "no_such_domain"]),
              trials=st.one_of(st.integers(0, 4), st.just(2**32 - 1)), seed=st.integers(-2, 3))  # fmt: skip
        def reset(self, who, domain, trials, seed):
            owner = owner_of(who)
            answer = rig.call(ResetDomain, "source/reset", ResetDomain.Request(
                owner=owner, domain=domain, num_trials=trials, reseed=seed != 0, seed=seed))  # fmt: skip
            if m.holder not in (None, owner):
                assert answer.status.code == Status.FAILED_PRECONDITION, answer.status.message
                return
            m.holder = owner  # (the lease is taken before the request's settings are checked)
            valid = domain in (*DOMAINS, "") and trials <= 4 and seed >= 0
            assert (answer.status.code == Status.OK) == valid, (domain, trials, seed, answer.status.message)
            if valid:
                m.domain, m.trials = domain or m.domain, trials or m.trials
                dim, _ = DOMAINS[m.domain]
                assert (answer.domain, answer.num_trials, len(answer.states)) == (m.domain, m.trials, m.trials * dim)

        @rule(who=st.sampled_from(["holder", "holder", "holder", *OWNERS]),
              kind=st.sampled_from(["valid", "valid", "valid", "short", "out_of_range"]), data=st.data())  # fmt: skip
        def step(self, who, kind, data):
            owner = owner_of(who)
            dim, actions = DOMAINS[m.domain]
            # (drawn the same way whatever the graph's state, which outlives an example: hypothesis
            # replays its choices; the model's trials and actions only shape what was drawn)
            drawn = data.draw(st.lists(st.integers(-1, 4), min_size=4, max_size=4))
            chosen = [v if v < 0 else v % actions for v in drawn[: m.trials]]
            if kind == "short":
                chosen = chosen[:-1]
            elif kind == "out_of_range":
                bad = data.draw(st.sampled_from(["one past the last", -2, 2**31 - 1]))
                chosen[data.draw(st.integers(0, 3)) % m.trials] = actions if isinstance(bad, str) else bad
            answer = rig.call(StepDomain, "source/step", StepDomain.Request(owner=owner, actions=chosen))
            if m.holder is not None and owner != m.holder:
                assert answer.status.code == Status.FAILED_PRECONDITION, answer.status.message
            elif kind == "valid":
                assert answer.status.code == Status.OK, answer.status.message
                assert (len(answer.states), len(answer.rewards)) == (m.trials * dim, m.trials)
            else:
                assert answer.status.code == Status.INVALID_ARGUMENT, (kind, chosen, answer.status.message)

        @rule(data=st.data())
        def step_as_the_holder(self, data):
            """The lease holder's well-formed step (the requests a running job sends)."""
            self.step("holder", "valid", data)

        @rule(who=st.sampled_from(["holder", *OWNERS]))
        def release(self, who):
            owner = owner_of(who)
            answer = rig.call(ReleaseDomain, "source/release", ReleaseDomain.Request(owner=owner))
            if m.holder not in (None, owner):
                assert answer.status.code == Status.FAILED_PRECONDITION, answer.status.message
            else:
                assert answer.status.code == Status.OK, answer.status.message
                m.holder = None

        @rule(name=st.sampled_from(CASE_NAMES), construction=st.sampled_from(["argmax", "argmin", "non_worst"]),
              num_cases=st.integers(1, 6), broken=st.sampled_from([None, None, "values", "tied", "dimension"]),
              seed=st.integers(0, 3))  # fmt: skip
        def build(self, name, construction, num_cases, broken, seed):
            rng = np.random.default_rng(seed)
            rows = required_samples(construction, num_cases)
            states = rng.uniform(-1, 1, (rows, 2))
            values = rng.permuted(np.tile(np.arange(3.0), (rows, 1)), axis=1)  # three different values a row
            if broken == "tied":
                values[:] = 1.0  # no state with a best or worst action: no case can be built
            request = BuildCaseBase.Request(
                name=name, construction=construction, num_cases=num_cases, seed=seed, dimension=2,
                sample_states=states.ravel().tolist(), sample_values=values.ravel().tolist(), overwrite=True,
                **CB_FIELDS)  # fmt: skip
            if broken == "values":
                request.sample_values = request.sample_values[:-1]
            elif broken == "dimension":
                request.dimension = 3
            answer = rig.call(BuildCaseBase, "casebase/build", request)
            assert (answer.status.code == Status.OK) == (broken is None), (broken, answer.status.message)
            if broken is None:
                assert answer.info.num_cases == num_cases
                m.cases[name] = num_cases

        @rule(name=st.sampled_from(CASE_NAMES), k=st.integers(0, 4), broken=st.sampled_from([None, None, "length"]))
        def insert(self, name, k, broken):
            cases = [Case(problem=[0.1 * j, 0.0], action=j % 3, expected_return=-float(j)) for j in range(k)]
            if broken == "length":
                cases.append(Case(problem=[0.1, 0.2, 0.3], action=0, expected_return=0.0))
            answer = rig.call(InsertCases, "casebase/insert", InsertCases.Request(name=name, cases=cases, **CB_FIELDS))
            assert (answer.status.code == Status.OK) == (broken is None), answer.status.message
            if broken is None:
                m.cases[name] = m.cases.get(name, 0) + k
                assert answer.num_cases == m.cases[name]

        @rule(name=st.sampled_from(CASE_NAMES), n=st.integers(0, 5))
        def query(self, name, n):
            problems = np.random.default_rng(n).uniform(-1, 1, (n, 2)).ravel().tolist()
            answer = rig.call(QueryCases, "casebase/query", QueryCases.Request(name=name, dimension=2,
                                                                                 problems=problems))  # fmt: skip
            stored = m.cases.get(name, 0) > 0  # (an empty case base is refused: nothing to retrieve)
            assert (answer.status.code == Status.OK) == stored, answer.status.message
            if stored:
                assert len(answer.action) == n
                assert all(0 <= i < m.cases[name] for i in answer.case_index if i >= 0)

        @rule(name=st.sampled_from(CASE_NAMES), path=st.sampled_from(FILES))
        def export(self, name, path):
            answer = rig.call(CaseBaseFile, "casebase/export", CaseBaseFile.Request(name=name, path=path,
                                                                                      overwrite=True))  # fmt: skip
            valid = name in m.cases and path.startswith("out/")
            assert (answer.status.code == Status.OK) == valid, (name, path, answer.status.message)
            if valid:
                m.files[path] = m.cases[name]

        @rule(name=st.sampled_from(CASE_NAMES), data=st.data())
        def import_(self, name, data):
            # mostly a file the graph holds (an import gets past its checks), else any of FILES
            held = sorted(m.files)
            path = data.draw(st.sampled_from(held) if held and data.draw(st.booleans()) else st.sampled_from(FILES))
            answer = rig.call(CaseBaseFile, "casebase/import", CaseBaseFile.Request(name=name, path=path,
                                                                                      overwrite=True))  # fmt: skip
            assert (answer.status.code == Status.OK) == (path in m.files), (name, path, answer.status.message)
            if path in m.files:
                m.cases[name] = m.files[path]
                assert answer.num_cases == m.files[path]

        @rule(action=st.sampled_from([*TARGET_ACTIONS, *TARGET_ACTIONS, "", "up", "x" * 300]))
        def map(self, action):
            answer = rig.call(MapAction, "mapper/map", MapAction.Request(target_action=action))
            assert (answer.status.code == Status.OK) == (action in TARGET_ACTIONS), answer.status.message

        @precondition(lambda self: not self.killed)
        @rule()
        def kill_casebase(self):
            self.killed = True
            rig.restart(CASEBASE)
            self.every_case_base_is_there()

        @precondition(lambda self: not self.cancelled)
        @rule(wait_s=st.sampled_from([0.0, 0.05, 0.3]))
        def cancel_job(self, wait_s):
            """A RunJob goal cancelled after ``wait_s``: it ends cancelled (or done, if it was
            quicker), and the agent then runs the next goal to its end."""
            self.cancelled = True
            pending = rig.client.start_job(JOB_EXPERIMENT.name, "target", CANCELLED_JOB)
            time.sleep(wait_s)
            pending.cancel()
            result = pending.result(check=False)
            assert result.state in ("cancelled", "done") and result.status.code in DOCUMENTED, result.state
            assert rig.client.run_job(JOB_EXPERIMENT.name, "target", NEXT_JOB)["curves"]

        @precondition(lambda self: not self.sim_killed)
        @rule(wait_s=st.sampled_from([0.05, 0.3, 1.0]))
        def kill_the_sim_mid_job(self, wait_s):
            """The target simulator killed ``wait_s`` into a RunJob: the goal ends (never hangs)
            failed with UNAVAILABLE, or done if it was quicker; the simulator started again, the
            agent runs the next goal to its end."""
            self.sim_killed = True
            m.injected("simulator killed under a job")
            pending = rig.client.start_job(JOB_EXPERIMENT.name, "target", CANCELLED_JOB)
            time.sleep(wait_s)
            rig.restart(TARGET_SIM, wait_answer=False)
            result = pending.result(check=False)
            assert (result.state, result.status.code) in (("failed", Status.UNAVAILABLE), ("done", Status.OK)), (
                result.state, result.status.message)  # fmt: skip
            rig.wait_for_sim()
            assert rig.client.run_job(JOB_EXPERIMENT.name, "target", NEXT_JOB)["curves"]

        @precondition(lambda self: not self.peer_killed)
        @rule(wait_s=st.sampled_from([0.05, 0.3, 1.0]))
        def kill_a_peer_mid_job(self, wait_s):
            """The case-base or mapper node (in turn: the case base first) killed ``wait_s`` into
            an L3 RunJob: the goal runs to its end (plain RL while the peer is gone: done, OK,
            every outage it lists that peer's); the node started again (the mapper then learns
            its mapping again), every case base is as the model says."""
            self.peer_killed = True
            peer = PEERS[sum(m.faults.get(f"{p} killed under an L3 job", 0) for p in PEERS) % len(PEERS)]
            m.injected(f"{peer} killed under an L3 job")
            pending = rig.client.start_job(JOB_EXPERIMENT.name, "target", L3_JOB)
            time.sleep(wait_s)
            rig.restart(CASEBASE if peer == "casebase" else MAPPER, wait_answer=False)
            result = pending.result(check=False)
            refused = (result.state, result.status.code) == ("failed", Status.FAILED_PRECONDITION)
            if peer == "mapper" and refused:  # the job asked the new mapper first: it has no mapping yet
                assert "no mapping" in result.status.message, result.status.message
            else:
                assert (result.state, result.status.code) == ("done", Status.OK), (result.state, result.status.message)
                outages = json.loads(result.result_json)["peer_outages"]
                assert all(o["peer"] == peer for o in outages), outages
            if peer == "mapper":
                rig.relearn_mapping()
            else:
                rig.wait_for_casebase()
            self.every_case_base_is_there()

        @rule()
        def describe(self):
            self.every_case_base_is_there()

        def every_case_base_is_there(self) -> None:
            answer = rig.call(DescribeCaseBase, "casebase/describe", DescribeCaseBase.Request())
            assert answer.status.code == Status.OK, answer.status.message
            assert {i.name: i.num_cases for i in answer.case_bases} == m.cases

        @invariant()
        def every_node_is_alive(self):
            dead = [p.args[0] for p in rig.graph.processes if p.poll() is not None]
            assert not dead, f"dead: {dead}"

    if rig.fault_every == 1:
        return GraphMachine

    class FaultsSometimes(GraphMachine):
        @initialize(draw=st.integers(0, rig.fault_every - 1))
        def faults(self, draw):
            """Faults in this sequence when the draw is 0: one in ``fault_every`` sequences. Drawn,
            not counted across sequences: the rules a sequence may run depend on its data alone,
            so that hypothesis can replay it (a count gave FlakyStrategyDefinition)."""
            self._set_quiet(draw != 0)

    return FaultsSometimes


def _jobs():
    """Plain SARSA(λ) on the 3D car (the agent's target simulator): one job to cancel, one to
    finish; and an L3-SARSA(λ) job on the case base ``JOB_CASES`` (the mapping asked of the mapper)."""
    from dataclasses import replace

    from l3_bringup.experiments.settings import Experiment, load_experiment

    small = {"trials": 2, "target": {"episodes": 30, "domain_options": {"max_steps": 300}}}
    exp = Experiment(load_experiment("demo", small))
    job = exp.target_job("SARSA(λ)")
    l3 = exp.target_job("L3-SARSA(λ)")
    l3 = replace(l3, episodes=10, heuristic=replace(l3.heuristic, case_base=JOB_CASES, mapping=None))
    return exp, job, replace(job, episodes=1), l3


JOB_CASES = "jobcases"  # the L3 job's case base: built at the start, touched by no rule but kills
JOB_EXPERIMENT, CANCELLED_JOB, NEXT_JOB, L3_JOB = _jobs()
TARGET_SIM, CASEBASE, MAPPER = 1, 2, 3  # node indices in graph.NODES (sim source, sim target, casebase, mapper, agent)
MAPPING_SETTINGS = {"iterations": 100_000, "parallel": 5000}
GRAPH_PARAMETERS = {"source": {"lease_timeout_s": 3600.0}}


def run(ns: str, tmp, *, examples: int, steps: int, derandomize: bool, context=None,
        fault_every: int = 1, progress: bool = False) -> GraphModel:  # fmt: skip
    """Launch a graph under ``/ns`` (its data in ``tmp``), learn a mapping, bring the source
    simulator to the model's start (the 2D car, one trial, no lease), run ``examples`` generated
    rule sequences of up to ``steps`` rules each (``derandomize``: the same ones on every run;
    the kills and the cancel in one sequence in ``fault_every``, drawn, each taking seconds); the
    model at the end. ``progress``: a bar of the sequences on stderr."""
    from pathlib import Path

    from hypothesis import HealthCheck, settings
    from hypothesis.stateful import run_state_machine_as_test
    from tqdm import tqdm

    from l3_bringup.experiments.graph import NODES, GraphClient, launch_graph

    assert NODES[CASEBASE][2] == "casebase" and NODES[TARGET_SIM][2] == "target" and NODES[MAPPER][2] == "mapper"
    tmp = Path(tmp)
    parameters = {**GRAPH_PARAMETERS, "casebase": {"data_directory": str(tmp / "data"),
                                                   "database": str(tmp / "cases.sqlite")}}  # fmt: skip
    graph = launch_graph(ns, tmp / "logs", parameters=parameters)
    client = GraphClient(ns, context=context, timeout_s=30)
    try:
        client.wait_for_graph(timeout_s=60)
        client.learn_mapping(MAPPING_SETTINGS, "mountain_car_2d", "mountain_car_3d", 0)
        bar = tqdm(total=examples, unit="sequence", desc="generated sequences") if progress else None
        rig = GraphRig(graph, client, ns, fault_every, bar)
        rig.build_job_cases()
        rig.source_to_start()
        rig.model.tally.clear()
        rig.model.faults.clear()
        run_state_machine_as_test(machine(rig), settings=settings(
            max_examples=examples, stateful_step_count=steps, deadline=None, database=None,
            derandomize=derandomize, suppress_health_check=list(HealthCheck)))  # fmt: skip
        return rig.model
    finally:
        if progress:
            bar.close()
        client.destroy()
        graph.stop()


def main(argv: list[str] | None = None) -> int:
    import argparse
    import tempfile
    import time

    import rclpy

    parser = argparse.ArgumentParser(description="the stateful test of the node graph, long")
    parser.add_argument("--requests", type=int, default=10_000, help="about this many requests per service")
    parser.add_argument("--fault-every", type=int, default=25,
                        help="kills and cancels in one sequence in n, drawn (each takes seconds)")  # fmt: skip
    args = parser.parse_args(argv)
    rclpy.init()
    started = time.monotonic()
    rules, steps = 15, 200  # a sequence of n rules sends about n / rules requests to each service
    with tempfile.TemporaryDirectory() as tmp:
        model = run("gs", tmp, examples=max(1, args.requests * rules // steps), steps=steps, derandomize=False,
                    fault_every=max(1, args.fault_every), progress=True)  # fmt: skip
    rclpy.try_shutdown()
    print(f"{sum(sum(t.values()) for t in model.tally.values())} requests in {time.monotonic() - started:.0f} s; "
          "every answer documented, every node alive, every case base as the model says")  # fmt: skip
    print("| service | answered OK (past every precondition) | refused |\n|---|---|---|")
    for service, t in sorted(model.tally.items()):
        print(f"| `{service}` | {t['ok']} ({t['ok'] / max(1, t['ok'] + t['refused']):.0%}) | {t['refused']} |")
    print("| fault under a RunJob | times (each goal ended as documented) |\n|---|---|")
    for fault, n in sorted(model.faults.items()):
        print(f"| {fault} | {n} |")
    return 0


if __name__ == "__main__":
    import sys

    sys.exit(main())
