"""What a run of an experiment produces (``RunOutputs``), however its stages ran: in this
process (``stages.run_inprocess``), through the node graph (``stages.run_graph``) or as shards
on a Ray cluster (``cluster.run_on_ray``); and the value-transfer learners' settings, which
every backend computes from the source stage the same way. Below ``stages`` and ``cluster``,
so that neither imports the other for them."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from l3_agent.core.runner import LearningCurves
from l3_bringup.experiments.errors import UsageError
from l3_bringup.experiments.settings import Experiment


@dataclass
class RunOutputs:
    source_returns: np.ndarray
    case_bases: dict  # construction -> CaseBase (or None when only described)
    mapping: dict[str, str]  # target action -> source action
    target_returns: dict[str, np.ndarray]
    timings: dict[str, float] = field(default_factory=dict)
    inprocess_curves: dict = field(default_factory=dict)  # label -> LearningCurves of in-process learners
    target_steps: dict[str, np.ndarray] = field(default_factory=dict)  # label -> steps per episode
    value_transfer: dict = field(default_factory=dict)  # the value-transfer baselines' mappings
    case_base_of: dict[str, str] = field(default_factory=dict)  # label -> case base its cases came from
    execution: dict = field(default_factory=dict)  # where it ran, when not in one process (cluster, shards)
    state_mapping: dict = field(default_factory=dict)  # the learned state mapping (``auto``), its cost


def assemble_outputs(exp: Experiment, source, mapping, jobs: list, curves: dict[str, LearningCurves],
                     timings: dict[str, float], record: dict,
                     state_mapping: dict | None = None) -> RunOutputs:  # fmt: skip
    """The ``RunOutputs`` of a run whose stages ran in process or as shards (``cluster``):
    ``source`` an ``inprocess.SourceOutput``, ``mapping`` an ``ActionMapping``, ``curves`` per
    target label, ``state_mapping`` the learned one (``learned_state_mapping``)."""
    return RunOutputs(
        source.curves.returns,
        source.case_bases,
        mapping.table(),
        {k: v.returns for k, v in curves.items()},
        timings,
        curves,
        {k: v.steps for k, v in curves.items()},
        record,
        _case_bases_of(jobs),
        state_mapping=state_mapping or {},
    )


STATE_MAPPING_COPIES = 16  # lockstep copies of each task the state-mapping stage steps


def learned_state_mapping(exp: Experiment, timings: dict[str, float], learn=None) -> dict | None:
    """The state mapping of ``l3_mapper.core.state_mapping`` for an experiment with ``auto``
    projections (None without), from the ``state_mapping`` settings (``state_mapping_of``):
    its projections, action projection, action maps, scores and the transitions it took of
    each task (the target ones are target experience the curves do not count). Timed into
    ``timings`` (``state_mapping_s``); the choice is printed."""
    if not exp.learns_state_mapping:
        return None
    t0 = time.perf_counter()
    learned = state_mapping_of(exp, learn)
    timings["state_mapping_s"] = time.perf_counter() - t0
    names = learned["target_state_names"]
    read = " and ".join("(" + ", ".join(names[i] for i in p) + ")" for p in learned["projections"])
    print(f"state mapping (auto, {learned['target_transitions']} target transitions): cases read on {read}; "
          f"action projection {learned['action_projection']}", flush=True)  # fmt: skip
    return learned


def state_mapping_of(exp: Experiment, learn=None) -> dict:
    """``learned_state_mapping``'s stage itself, whether or not a learner asks for ``auto``:
    ``learn(source_domain, target_domain, source_options, target_options, transitions, degree,
    seed, copies)`` gives the ``StateMapping`` (default ``learn_here``, lockstep domains of this
    process; the graph's: ``GraphClient.learn_state_mapping``, the mapper node stepping the
    simulator nodes — the same transitions, the same mapping)."""
    from l3_sim.core import make_domain

    s = exp.settings
    sm = s.get("state_mapping") or {}
    seed = int(sm.get("seed", int(s["seed"]) + 3))
    options = [s[stage].get("domain_options") or {} for stage in ("source", "target")]
    learned = (learn or learn_here)(s["source"]["domain"], s["target"]["domain"], *options,
                                    int(sm.get("transitions", 10_000)), int(sm.get("degree", 5)), seed,
                                    STATE_MAPPING_COPIES)  # fmt: skip
    source, target = (make_domain(s[stage]["domain"], 1, seed, **o)
                      for stage, o in zip(("source", "target"), options, strict=True))  # fmt: skip
    try:
        names = {"source_state_names": list(source.state_names), "target_state_names": list(target.state_names),
                 "target_action_names": list(target.action_names)}  # fmt: skip
    finally:
        for domain in (source, target):
            getattr(domain, "close", lambda: None)()
    return {**learned.to_dict(), **names}


def learn_here(source_domain: str, target_domain: str, source_options: dict, target_options: dict,
               transitions: int, degree: int, seed: int, copies: int):  # fmt: skip
    """``learn_state_mapping`` on ``copies`` lockstep copies of each domain in this process."""
    from l3_mapper.core.state_mapping import learn_state_mapping
    from l3_sim.core import make_domain

    made = []
    try:
        for domain, options in ((source_domain, source_options), (target_domain, target_options)):
            made.append(make_domain(domain, copies, seed, **options))
        return learn_state_mapping(made[0], made[1], transitions, degree, seed)
    finally:
        for domain in made:
            getattr(domain, "close", lambda: None)()


def _case_bases_of(jobs: list) -> dict[str, str]:
    """Per CB-HARL job's label, the case base it retrieved from."""
    return {job.label: job.heuristic.case_base for job in jobs if job.heuristic.type == "cases"}


def value_baselines(exp: Experiment, source, target_to_source) -> tuple[dict | None, dict]:
    """The value-transfer learners' ``transfer`` settings and their record (none: ``None, {}``);
    ``source``: an in-process ``SourceOutput`` (its weights), or None when the source ran
    elsewhere."""
    if not exp.value_baselines():
        return None, {}
    if source is None:
        raise UsageError(f"{exp.value_baselines()} transfer the source's values: run the source stage in "
                         "process (source.backend: inprocess)")  # fmt: skip
    from l3_bringup.experiments.value_baselines import baseline_transfers

    return baseline_transfers(exp.settings, exp.source_job(exp.constructions()), source.weights,
                              np.asarray(target_to_source))  # fmt: skip
