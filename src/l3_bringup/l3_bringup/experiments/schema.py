"""The experiment settings' schema, checked as a whole before any stage runs.

``settings_problems(settings)`` validates the resolved settings (a YAML file with its ``base``
and every ``--set``; ``settings.load_experiment``) against ``SCHEMA`` (JSON Schema 2020-12,
checked by ``jsonschema``): the known keys of every section, their types, ranges and names.
``settings.checked_experiment`` then builds every job the experiment will run, so the job
sections (``learner``, ``tile_coding``, ``heuristic``, ``schedule``) are checked by the
dataclasses that run them (``l3_agent.core.job``). Every problem is one line naming the setting
by its dotted path; an unknown key names the closest known one.

The free-form parts are a domain's ``domain_options`` (checked by the domain when it is made)
and the learner labels under ``algorithms``.
"""

from __future__ import annotations

import jsonschema

from l3_agent.core.job import RESTART_RETURNS, closest_name
from l3_casebase.core.construction import BEST_Q_VARIANTS, CONSTRUCTIONS
from l3_casebase.core.index import METRICS
from l3_mapper.core.hebbian import ACTIVATIONS, AFTER_RESET

_INT = {"type": "integer"}
_COUNT = {"type": "integer", "minimum": 1}
_NUMBER = {"type": "number"}
_INDICES = {"type": "array", "items": {"type": "integer", "minimum": 0}}
_PROJECTIONS = {"anyOf": [{"type": "null"}, {"type": "array", "items": _INDICES, "minItems": 1}]}
_OBJECT = {"type": "object"}
_OPTIONAL_OBJECT = {"type": ["object", "null"]}
TRANSFERS = ("timrla", "master")
BACKENDS = ("inprocess", "graph")


def _section(properties: dict, required: tuple[str, ...] = ()) -> dict:
    return {"type": "object", "properties": properties, "additionalProperties": False, "required": list(required)}


def _stage(extra: dict) -> dict:
    return _section(
        {
            "domain": {"type": "string", "minLength": 1},
            "domain_options": _OPTIONAL_OBJECT,
            "episodes": _COUNT,
            "learner": _OBJECT,
            "tile_coding": _OBJECT,
            "backend": {"enum": list(BACKENDS)},
            **extra,
        },
        ("domain", "episodes", "learner", "tile_coding"),
    )


SCHEMA = _section(
    {
        "experiment": {"type": "string"},
        "base": {"type": "string"},
        "seed": {"type": "integer", "minimum": 0},
        "trials": _COUNT,
        "source": _stage({"case_trial": {"anyOf": [_INT, {"const": "per_trial"}]}}),
        "target": _stage(
            {
                "projections": _PROJECTIONS,
                "action_projection": {"anyOf": [{"type": "null"}, {"type": "array", "items": {"type": "integer"}}]},
                "restart_return": {"enum": list(RESTART_RETURNS)},
                "schedule": _OPTIONAL_OBJECT,
            }
        ),
        "casebase": _section(
            {
                "num_cases": _COUNT,
                "construction": {"enum": list(CONSTRUCTIONS)},
                "best_q_variant": {"enum": list(BEST_Q_VARIANTS)},
                "similarity": {"enum": list(METRICS)},
                "threshold": {"type": "number", "minimum": 0},
                "scope": {"anyOf": [{"type": "null"}, {"type": "array", "items": {"type": "number", "minimum": 0}}]},
            }
        ),
        "mapping": _section(
            {
                "learning_rate": {"type": "number", "exclusiveMinimum": 0},
                "bias": _NUMBER,
                "iterations": _COUNT,
                "activation": {"enum": list(ACTIVATIONS)},
                "parallel": _COUNT,
                "source_consequences": _INDICES,
                "target_consequences": _INDICES,
                "after_reset": {"enum": list(AFTER_RESET)},
            }
        ),
        "schedules": {"type": "object", "additionalProperties": _OPTIONAL_OBJECT},
        "value_transfer": _section(
            {
                "transitions": _COUNT,
                "degree": _COUNT,
                "timrla_projections": _PROJECTIONS,
                "master_weight": _NUMBER,
                "seed": {"type": "integer", "minimum": 0},
            }
        ),
        "algorithms": {
            "type": "object",
            "minProperties": 1,
            "additionalProperties": {
                "anyOf": [
                    {"type": "null"},
                    _section(
                        {
                            "heuristic": _OBJECT,
                            "schedule": _OBJECT,
                            "case_base": _section({"construction": {"enum": list(CONSTRUCTIONS)}}),
                            "transfer": {"enum": list(TRANSFERS)},
                            "learner": _OBJECT,
                            "tile_coding": _OBJECT,
                            "domain_options": _OPTIONAL_OBJECT,
                            "episodes": _COUNT,
                            "restart_return": {"enum": list(RESTART_RETURNS)},
                            "max_trials": _COUNT,
                            "backend": {"enum": list(BACKENDS)},
                        }
                    ),
                ]
            },
        },
        "baseline": {"type": ["string", "null"]},
        "metrics": _section(
            {
                "asymptote_window": _COUNT,
                "smoothing_window": _COUNT,
                "significance_window": _COUNT,
                "thresholds": {"type": "array", "items": _NUMBER},
                "confidence": {"type": "number", "exclusiveMinimum": 0, "exclusiveMaximum": 1},
                "curve": {"enum": ["return", "goals"]},
            }
        ),
        "recording": _section({"service_introspection": {"enum": ["off", "metadata", "contents"]}}),
    },
    ("source", "casebase", "mapping", "target", "algorithms", "trials", "seed"),
)


def _path(parts) -> str:
    return ".".join(str(p) for p in parts) or "(the settings)"


def _schema_at(schema: dict, parts) -> dict:
    """The sub-schema that describes the setting at ``parts`` (for the known keys there)."""
    node = schema
    for part in parts:
        if "anyOf" in node:
            node = next((s for s in node["anyOf"] if s.get("type") == "object"), node)
        props = node.get("properties", {})
        node = props[part] if part in props else node.get("additionalProperties") or {}
        if not isinstance(node, dict):
            return {}
    if "anyOf" in node:
        node = next((s for s in node["anyOf"] if s.get("type") == "object"), node)
    return node


def _unknown_key_lines(error: jsonschema.ValidationError) -> list[str]:
    known = sorted(_schema_at(SCHEMA, error.absolute_path).get("properties", {}))
    extra = sorted(set(error.instance) - set(known))
    lines = []
    for key in extra:
        close = closest_name(key, known)
        hint = f"did you mean {_path([*error.absolute_path, close])!r}?" if close else f"known: {known}"
        lines.append(f"{_path([*error.absolute_path, key])}: unknown setting ({hint})")
    return lines


def _error_lines(error: jsonschema.ValidationError) -> list[str]:
    if error.validator == "additionalProperties" and isinstance(error.instance, dict):
        return _unknown_key_lines(error)
    if error.validator == "anyOf" and error.context:  # the object branch's own errors say more
        inner = [e for e in error.context if e.validator != "type"]
        if inner:
            return [line for e in inner for line in _error_lines(e)]
    if error.validator == "enum":
        return [f"{_path(error.absolute_path)}: {error.instance!r} is not one of {list(error.validator_value)}"]
    if error.validator == "required":
        return [f"{_path(error.absolute_path)}: {error.message.split(' is a required')[0]} is required"]
    return [f"{_path(error.absolute_path)}: {error.message}"]


def settings_problems(settings: dict) -> list[str]:
    """Every problem of ``settings`` against ``SCHEMA``, one line each (none: an empty list)."""
    validator = jsonschema.Draft202012Validator(SCHEMA)
    lines: list[str] = []
    for error in sorted(validator.iter_errors(settings), key=lambda e: list(map(str, e.absolute_path))):
        lines.extend(_error_lines(error))
    return lines
