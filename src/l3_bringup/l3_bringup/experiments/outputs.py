"""What a run of an experiment produces (``RunOutputs``), however its stages ran: in this
process (``stages.run_inprocess``), through the node graph (``stages.run_graph``) or as shards
on a Ray cluster (``cluster.run_on_ray``); and the value-transfer learners' settings, which
every backend computes from the source stage the same way. Below ``stages`` and ``cluster``,
so that neither imports the other for them."""

from __future__ import annotations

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


def assemble_outputs(exp: Experiment, source, mapping, jobs: list, curves: dict[str, LearningCurves],
                     timings: dict[str, float], record: dict) -> RunOutputs:  # fmt: skip
    """The ``RunOutputs`` of a run whose stages ran in process or as shards (``cluster``):
    ``source`` an ``inprocess.SourceOutput``, ``mapping`` an ``ActionMapping``, ``curves`` per
    target label."""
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
    )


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
