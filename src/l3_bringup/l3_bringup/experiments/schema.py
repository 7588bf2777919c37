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


def _doc(schema: dict, text: str) -> dict:
    """``schema`` with its ``description`` (the settings reference's text, ``settings_reference``)."""
    return {**schema, "description": text}


def _section(properties: dict, required: tuple[str, ...] = (), text: str = "") -> dict:
    out = {"type": "object", "properties": properties, "additionalProperties": False, "required": list(required)}
    return _doc(out, text) if text else out


JOB_SECTIONS = "(a job section: the keys of its table below)"


def _stage(extra: dict, text: str) -> dict:
    return _section(
        {
            "domain": _doc(
                {"type": "string", "minLength": 1},
                "a registered domain (`mountain_car_2d`, `mountain_car_3d`, `acrobot`, `humanoid`) or `gym:<id>`",
            ),
            "domain_options": _doc(
                _OPTIONAL_OBJECT, "the domain's own settings, checked when it is made ([reference](reference.md))"
            ),
            "episodes": _doc(_COUNT, "episodes per trial"),
            "learner": _doc(_OBJECT, f"the TD learner {JOB_SECTIONS}"),
            "tile_coding": _doc(_OBJECT, f"the tile coder {JOB_SECTIONS}"),
            "backend": _doc(
                {"enum": list(BACKENDS)},
                "with `l3 run --backend graph`, `inprocess` runs this stage on the cores beside the graph",
            ),
            **extra,
        },
        ("domain", "episodes", "learner", "tile_coding"),
        text,
    )


SCHEMA = _section(
    {
        "experiment": _doc({"type": "string"}, "the experiment's name: run folders and case bases are named by it"),
        "base": _doc({"type": "string"}, "a packaged experiment or YAML file these settings override"),
        "seed": _doc(
            {"type": "integer", "minimum": 0},
            "the experiment seed: source +0, target +1, mapping +2, case samples +1000",
        ),
        "trials": _doc(_COUNT, "independent trials of every stage and learner"),
        "source": _stage(
            {
                "case_trial": _doc(
                    {"anyOf": [_INT, {"const": "per_trial"}]},
                    "whose weights build the case base: a source trial's index (−1: the last), or "
                    "`per_trial`: a base per target trial, each from the source trial of its "
                    "index",
                ),
            },
            "Stage 1: the source task learned, its case bases built",
        ),
        "target": _stage(
            {
                "projections": _doc(
                    {"anyOf": [*_PROJECTIONS["anyOf"], {"const": "auto"}]},
                    "Eq. 11: the target state variables each case is compared "
                    "with, one list per projection (null: the whole state; `auto`: learned, `state_mapping`)",
                ),
                "action_projection": _doc(
                    {"anyOf": [{"type": "null"}, {"type": "array", "items": {"type": "integer"}}, {"const": "auto"}]},
                    "per target action, the projection whose case may favour it (−1: none; `auto`: learned)",
                ),
                "restart_return": _doc(
                    {"enum": list(RESTART_RETURNS)},
                    "after a restart inside an episode: `episode` (the return goes on: bootstrap "
                    "at the new start) or `attempt` (the restart ends the learner's attempt)",
                ),
                "schedule": _doc(_OPTIONAL_OBJECT, f"ξ and η over episodes, every learner's {JOB_SECTIONS}"),
            },
            "Stage 3: the target task, the settings every learner starts from",
        ),
        "casebase": _section(
            {
                "num_cases": _doc(_COUNT, "cases per case base"),
                "construction": _doc(
                    {"enum": list(CONSTRUCTIONS)},
                    "the case of a sampled state: its best action "
                    "(`argmax`), a random one but its worst (`non_worst`), the best action of "
                    "the states of highest max-Q (`best_q`), its worst (`argmin`)",
                ),
                "best_q_variant": _doc(
                    {"enum": list(BEST_Q_VARIANTS)},
                    "`best_q`: the N best of N·1000 samples (`paper`) or the best of 500 per case (`code`)",
                ),
                "similarity": _doc({"enum": list(METRICS)}, "the retrieval's metric (Eq. 14 for `gaussian`)"),
                "threshold": _doc(
                    {"type": "number", "minimum": 0},
                    "a case answers within this distance (or at this similarity and above)",
                ),
                "scope": _doc(
                    {"anyOf": [{"type": "null"}, {"type": "array", "items": {"type": "number", "minimum": 0}}]},
                    "per attribute, the scope radius τ of every case (Eq. 14; null: unbounded)",
                ),
            },
            text="the case bases of stage 1 and their retrieval in stage 3",
        ),
        "mapping": _section(
            {
                "learning_rate": _doc({"type": "number", "exclusiveMinimum": 0}, "the Hebbian rate (Eq. 6)"),
                "bias": _doc(_NUMBER, "the output's bias β₀ (Eq. 7)"),
                "iterations": _doc(_COUNT, "random actions in each domain (Algorithm 4)"),
                "activation": _doc({"enum": list(ACTIVATIONS)}, "`code`: fires iff the sum > 0; `paper`: ≥ 0 (Eq. 7)"),
                "parallel": _doc(_COUNT, "simulated instances per batch while mapping"),
                "source_consequences": _doc(
                    _INDICES, "the source state variables whose change is an action's consequence (Eq. 10)"
                ),
                "target_consequences": _doc(_INDICES, "the target state variables read the same way"),
                "after_reset": _doc(
                    {"enum": list(AFTER_RESET)},
                    "after an instance restarts, the change is "
                    "measured from the velocity before it (`pre_reset`) or from the new start",
                ),
            },
            text="Stage 2: the Hebbian action mapping target → source",
        ),
        "schedules": _doc(
            {"type": "object", "additionalProperties": _OPTIONAL_OBJECT},
            "named schedules a learner takes with `schedule: {preset: NAME}`",
        ),
        "state_mapping": _section(
            {
                "transitions": _doc(_COUNT, "random-action transitions of each task (target ones: the stage's cost)"),
                "degree": _doc(_COUNT, "the one-step models' polynomial degree"),
                "seed": _doc({"type": "integer", "minimum": 0}, "the transitions' seed (default: experiment seed + 3)"),
            },
            text="the state-mapping stage for `auto` projections (l3_mapper.core.state_mapping)",
        ),
        "value_transfer": _section(
            {
                "transitions": _doc(_COUNT, "target transitions the regression models are fitted on"),
                "degree": _doc(_COUNT, "the models' polynomial degree"),
                "timrla_projections": _doc(_PROJECTIONS, "TiMRLA's given mappings, one per projection"),
                "master_weight": _doc(_NUMBER, "the weight of each of MASTER's projections in its prior"),
                "seed": _doc({"type": "integer", "minimum": 0}, "the transitions' seed"),
            },
            text="the value-transfer baselines (TiMRLA, MASTER)",
        ),
        "algorithms": _doc(
            {
                "type": "object",
                "minProperties": 1,
                "additionalProperties": {
                    "anyOf": [
                        {"type": "null"},
                        _section(
                            {
                                "heuristic": _doc(_OBJECT, f"H: none, hand-coded rules or cases {JOB_SECTIONS}"),
                                "schedule": _doc(_OBJECT, f"over `target.schedule` {JOB_SECTIONS}"),
                                "case_base": _section(
                                    {
                                        "construction": _doc(
                                            {"enum": list(CONSTRUCTIONS)}, "over `casebase.construction`"
                                        )
                                    },
                                    text="its own case base",
                                ),
                                "transfer": _doc(
                                    {"enum": list(TRANSFERS)}, "a value-transfer baseline instead of cases"
                                ),
                                "learner": _doc(_OBJECT, "over `target.learner`"),
                                "tile_coding": _doc(_OBJECT, "over `target.tile_coding`"),
                                "domain_options": _doc(_OPTIONAL_OBJECT, "over `target.domain_options`"),
                                "episodes": _doc(_COUNT, "over `target.episodes`"),
                                "restart_return": _doc({"enum": list(RESTART_RETURNS)}, "over `target.restart_return`"),
                                "max_trials": _doc(_COUNT, "at most this many of the trials (the first ones)"),
                                "backend": _doc(
                                    {"enum": list(BACKENDS)},
                                    "with `l3 run --backend graph`, "
                                    "`inprocess` runs this learner on the cores beside the graph",
                                ),
                            },
                            text="a learner, by its label",
                        ),
                    ]
                },
            },
            "the target learners, each under its label (`--set algorithms=[A, B]` runs only A and B)",
        ),
        "baseline": _doc({"type": ["string", "null"]}, "the no-transfer learner the metrics compare with"),
        "metrics": _section(
            {
                "asymptote_window": _doc(_COUNT, "the last episodes averaged for the asymptote"),
                "smoothing_window": _doc(_COUNT, "the plots' moving average"),
                "significance_window": _doc(_COUNT, "episodes in a row not significant that end the significance"),
                "thresholds": _doc({"type": "array", "items": _NUMBER}, "returns for the time to threshold"),
                "confidence": _doc(
                    {"type": "number", "exclusiveMinimum": 0, "exclusiveMaximum": 1}, "the t-test's level"
                ),
                "curve": _doc(
                    {"enum": ["return", "goals"]},
                    "what the curves count: the return, or the humanoid's goals per episode",
                ),
            },
            text="the report's metrics",
        ),
        "recording": _section(
            {
                "service_introspection": _doc(
                    {"enum": ["off", "metadata", "contents"]}, "what the graph's bag keeps of every service call"
                )
            },
            text="the graph's recorder",
        ),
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


def _allowed(node: dict) -> str:
    """A sub-schema's type and range in words, for the settings reference."""
    if "anyOf" in node:
        return " or ".join(_allowed(s) for s in node["anyOf"])
    if "enum" in node:
        return ", ".join(f"`{v}`" for v in node["enum"])
    if "const" in node:
        return f"`{node['const']}`"
    kinds = node.get("type", "any")
    kind = " or ".join(kinds) if isinstance(kinds, list) else kinds
    if kind == "array":
        kind = f"list of {_allowed(node.get('items', {}))}"
    bounds = [
        f"≥ {node['minimum']}" if "minimum" in node else "",
        f"> {node['exclusiveMinimum']}" if "exclusiveMinimum" in node else "",
        f"< {node['exclusiveMaximum']}" if "exclusiveMaximum" in node else "",
    ]
    bounds = [b for b in bounds if b]
    return kind + (f" ({', '.join(bounds)})" if bounds else "")


def _rows(properties: dict, prefix: str) -> list[str]:
    rows = []
    for key, node in properties.items():
        rows.append(
            f"| `{prefix}{key}` | {_allowed(node) if 'properties' not in node else 'section'} | "
            f"{node.get('description', '')} |"
        )
        if "properties" in node:
            rows.extend(_rows(node["properties"], f"{prefix}{key}."))
    return rows


def settings_reference() -> str:
    """The settings reference (``docs/settings.md``) rendered from ``SCHEMA`` and the job
    dataclasses (``l3_agent.core.job``): every setting with its type, range and meaning, every
    job section's keys with their defaults. ``python -m l3_bringup.experiments.schema`` prints it;
    a test holds the committed page equal to it."""
    from dataclasses import MISSING, fields

    from l3_agent.core.job import HeuristicSpec
    from l3_agent.core.schedule import HeuristicSchedule
    from l3_agent.core.td import TDSettings
    from l3_agent.core.tile_coding import TileCoderSpec

    out = [
        "# Experiment settings",
        "",
        "<!-- generated by `python -m l3_bringup.experiments.schema > docs/settings.md`: edit",
        "src/l3_bringup/l3_bringup/experiments/schema.py, not this page (tests/test_settings_schema.py",
        "holds them equal) -->",
        "",
        "An experiment is a YAML file (`src/l3_bringup/config/`) with `--set KEY=VALUE` over it; `l3 run`,",
        "`reproduce` and `sweep` check the whole of it against this schema before any stage runs, one",
        "line per problem naming the setting and, for an unknown key, the nearest known one (exit 2).",
        "",
        "| setting | allowed | meaning |",
        "|---|---|---|",
        *_rows({k: v for k, v in SCHEMA["properties"].items() if k != "algorithms"}, ""),
        "",
        "## Learners (`algorithms.<label>`)",
        "",
        SCHEMA["properties"]["algorithms"]["description"].capitalize() + "; each is null (the target",
        "settings as they are) or:",
        "",
        "| setting | allowed | meaning |",
        "|---|---|---|",
        *_rows(SCHEMA["properties"]["algorithms"]["additionalProperties"]["anyOf"][1]["properties"], ""),
        "",
        "## Job sections",
        "",
        "`learner`, `tile_coding`, `heuristic` and `schedule` (in `source`, `target` and a learner) are",
        "checked by the classes that run them; their keys and defaults:",
    ]
    for section, cls in (
        ("learner", TDSettings),
        ("tile_coding", TileCoderSpec),
        ("heuristic", HeuristicSpec),
        ("schedule", HeuristicSchedule),
    ):
        out += ["", f"### `{section}` (`{cls.__module__}.{cls.__name__}`)", "", "| key | default |", "|---|---|"]
        for f in fields(cls):
            if f.name.startswith("_"):
                continue
            default = (
                "required"
                if f.default is MISSING and f.default_factory is MISSING
                else (repr(f.default) if f.default is not MISSING else repr(f.default_factory()))
            )
            out.append(f"| `{'lambda' if f.name == 'lam' else f.name}` | `{default}` |")
    return "\n".join(out) + "\n"


if __name__ == "__main__":
    print(settings_reference(), end="")
