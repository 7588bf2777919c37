"""The paper's value-transfer baselines (Tables 2-3), resolved from an experiment's settings.

A learner with ``transfer: timrla`` or ``transfer: master`` adds the source Q-values read
through mappings to its own Q at every step (``l3_agent.core.value_transfer``); this module
chooses the mappings from the experiment's ``value_transfer`` section (``mountain_car.yaml``):

- both sample ``transitions`` random one-step transitions of each task (states uniform over
  the box, uniform actions; this exploration is not counted in the learning curves, as the
  paper's MASTER curve did not show it either) and fit the source one-step model
  (``l3_mapper.core.regression``);
- **TiMRLA** (value addition over given mappings): the mappings are ``timrla_projections``
  ((x, x_dot) and (y, y_dot)), each with the stage-2 Hebbian action mapping; each target
  action's mappings are weighted by 1 / prediction error, normalised to sum to 1;
- **MASTER** (learned mapping): the projections and per-projection action mappings of least
  prediction error (``master_mapping``), each with weight ``master_weight`` (1: the prior is
  the sum of the projections' source values; the 3D car needs both axes at the goal, so the
  sum is on the scale of its returns).

The source weights are the case-build trial's (``source.case_trial``; with ``per_trial``, trial 0's).
"""

from __future__ import annotations

from dataclasses import asdict

import numpy as np

from l3_agent.core.job import LearningJob
from l3_bringup.experiments.errors import UsageError
from l3_mapper.core.regression import (
    TransitionModel,
    candidate_projections,
    mapping_errors,
    master_mapping,
    sample_transitions,
    timrla_weights,
)
from l3_sim.core import make_domain


def baseline_transfers(settings: dict, source_job: LearningJob, source_weights: np.ndarray,
                       target_to_source: np.ndarray) -> tuple[dict[str, dict], dict]:  # fmt: skip
    """The ``transfer`` settings of each baseline (``LearningJob.transfer``) and a record of the
    chosen mappings and their errors (for ``metrics.json``)."""
    vt = settings["value_transfer"]
    seed = int(vt.get("seed", 0))
    src = make_domain(settings["source"]["domain"], 1, seed, **(settings["source"].get("domain_options") or {}))
    tgt = make_domain(settings["target"]["domain"], 1, seed, **(settings["target"].get("domain_options") or {}))
    if not (callable(getattr(src, "transitions", None)) and callable(getattr(tgt, "transitions", None))):
        raise UsageError("the value-transfer baselines need domains with a one-step model (compiled physics)")
    count = int(vt.get("transitions", 2000))
    model = TransitionModel.fit(sample_transitions(src, count, seed), len(src.action_names), int(vt.get("degree", 5)))
    target = sample_transitions(tgt, count, seed + 1)
    candidates = candidate_projections(len(tgt.state_names), len(src.state_names))
    errors = mapping_errors(model, target, candidates, len(tgt.action_names), tgt.state_high - tgt.state_low)
    common = {
        "method": "value_addition",
        "source_tile_coding": asdict(source_job.tile_coding),
        "source_weights": [float(v) for v in source_weights],
    }
    given = [tuple(int(v) for v in p) for p in vt["timrla_projections"]]
    unknown = [p for p in given if p not in candidates]
    if unknown:
        raise UsageError(f"value_transfer.timrla_projections: {unknown} are not projections of the target state")
    action_map = np.asarray(target_to_source, dtype=np.int64)
    timrla = timrla_weights(errors[[candidates.index(p) for p in given]], action_map)
    learned = master_mapping(errors, candidates)
    weight = float(vt.get("master_weight", 1.0))
    transfers = {
        "timrla": {**common, "name": "timrla", "projections": [list(p) for p in given],
                   "action_maps": [action_map.tolist()] * len(given), "weights": timrla.tolist()},
        "master": {**common, "name": "master", "projections": [list(p) for p in learned.projections],
                   "action_maps": learned.action_maps.tolist(),
                   "weights": [[weight] * len(tgt.action_names)] * len(learned.projections)},
    }  # fmt: skip
    names = [list(tgt.state_names), list(tgt.action_names), list(src.action_names)]
    record = {
        "transitions_per_task": count,
        "target_state_names": names[0],
        "timrla": {"projections": transfers["timrla"]["projections"], "weights": transfers["timrla"]["weights"]},
        "master": {
            "projections": transfers["master"]["projections"],
            "action_maps": {
                str(list(p)): {names[1][a]: names[2][b] for a, b in enumerate(row)}
                for p, row in zip(learned.projections, learned.action_maps, strict=True)
            },
            "errors": learned.scores,
        },
    }
    return transfers, record
