"""Pure conversions between the mapper core and l3_msgs."""

from __future__ import annotations

import numpy as np
import yaml

from l3_common.arrays import flat
from l3_mapper.core import ActionMapping, HebbianSettings
from l3_mapper.core.state_mapping import StateMapping
from l3_msgs.action import LearnStateMapping
from l3_msgs.msg import ActionMapping as ActionMappingMsg


def mapping_message(mapping: ActionMapping, source_domain: str, target_domain: str) -> ActionMappingMsg:
    return ActionMappingMsg(
        source_domain=source_domain,
        target_domain=target_domain,
        source_actions=list(mapping.source_actions),
        target_actions=list(mapping.target_actions),
        target_to_source=[int(v) for v in mapping.target_to_source],
        weights=flat(mapping.weights),
        bias=float(mapping.bias),
        iterations=int(mapping.iterations),
    )


_NUMBER, _INTEGER, _STRING = ((int, float), "a number"), ((int,), "an integer"), ((str,), "a string")
OVERRIDABLE = {"learning_rate": _NUMBER, "bias": _NUMBER, "iterations": _INTEGER, "activation": _STRING,
               "parallel": _INTEGER}  # fmt: skip


def hebbian_settings(parameters: dict, overrides_yaml: str) -> HebbianSettings:
    """The settings of one LearnMapping goal: the node's ``parameters`` with the goal's
    ``overrides_yaml`` (a mapping of OVERRIDABLE keys) on top; errors name the key."""
    overrides = yaml.safe_load(overrides_yaml) if overrides_yaml.strip() else {}
    if not isinstance(overrides, dict):
        raise ValueError(f"overrides_yaml must be a mapping of {', '.join(OVERRIDABLE)}; got {overrides_yaml!r}")
    unknown = sorted(set(overrides) - set(OVERRIDABLE))
    if unknown:
        raise ValueError(f"overrides_yaml: unknown setting(s) {unknown}; expected some of {', '.join(OVERRIDABLE)}")
    for key, value in overrides.items():
        kinds, kind_name = OVERRIDABLE[key]
        if isinstance(value, bool) or not isinstance(value, kinds):
            raise ValueError(f"overrides_yaml: {key} must be {kind_name}, got {value!r}")
    merged = {key: parameters[key] for key in OVERRIDABLE} | overrides
    return HebbianSettings(
        learning_rate=float(merged["learning_rate"]),
        bias=float(merged["bias"]),
        iterations=int(merged["iterations"]),
        activation=merged["activation"],
        parallel=int(merged["parallel"]),
    )


def state_mapping_result(mapping: StateMapping, result: LearnStateMapping.Result) -> LearnStateMapping.Result:
    """``mapping`` into a LearnStateMapping result (projections row-major)."""
    result.source_dimension = len(mapping.projections[0])
    result.projections = [int(v) for p in mapping.projections for v in p]
    result.action_projection = [int(v) for v in mapping.action_projection]
    result.action_maps = [int(v) for v in np.asarray(mapping.action_maps).ravel()]
    result.scores = [float(v) for v in mapping.scores]
    result.target_transitions, result.source_transitions = mapping.target_transitions, mapping.source_transitions
    return result


def state_mapping_of_result(result) -> StateMapping:
    """A LearnStateMapping result as the core's ``StateMapping``."""
    width = int(result.source_dimension)
    flat_projections = [int(v) for v in result.projections]
    projections = [tuple(flat_projections[i : i + width]) for i in range(0, len(flat_projections), width)]
    actions = len(result.action_projection)
    return StateMapping(
        projections=projections,
        action_projection=[int(v) for v in result.action_projection],
        action_maps=np.asarray(result.action_maps, dtype=np.int64).reshape(len(projections), actions),
        scores=[float(v) for v in result.scores],
        target_transitions=int(result.target_transitions),
        source_transitions=int(result.source_transitions),
    )


MAX_TRANSITIONS = 10_000_000  # of each task, one LearnStateMapping goal
MAX_DEGREE = 10


def domain_options(text: str, side: str) -> dict:
    """A goal's ``<side>_options_yaml`` as the mapping a simulator's reset takes ("" = none)."""
    options = yaml.safe_load(text) if text.strip() else {}
    if not isinstance(options, dict):
        raise ValueError(f"{side}_options_yaml must be a mapping of domain settings, got {text!r}")
    return options
