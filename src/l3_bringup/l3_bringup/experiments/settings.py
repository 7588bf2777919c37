"""Experiment settings: one YAML per experiment, resolved into the stage jobs.

A file may name a ``base`` file (relative to itself) whose settings it overrides key by key
(``demo.yaml`` is ``mountain_car.yaml`` made small). ``load_experiment`` returns the fully
resolved settings; the run folder stores them as ``config.yaml``.
"""

from __future__ import annotations

import copy
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from l3_agent.core.job import LearningJob, closest_name, trial_case_base
from l3_casebase.core import required_samples

from .errors import SettingsError, UsageError
from .schema import TRANSFERS, settings_problems

PER_TRIAL = "per_trial"  # source.case_trial: a case base per target trial, each from its own source trial
AUTO = "auto"  # target.projections / action_projection: learned by the state-mapping stage
CASE_SEED_STRIDE = 16  # per-trial case bases: trial t samples with the shared base's seed + 16 (t + 1)
CONFIG_DIR = Path(__file__).resolve().parents[2] / "config"


class _Yaml12Loader(yaml.SafeLoader):
    """PyYAML's safe loader with YAML 1.2's booleans: only ``true`` and ``false`` (any case
    PyYAML's core schema allows). YAML 1.1, PyYAML's default, also reads ``off``, ``on``,
    ``yes``, ``no``, ``y`` and ``n`` as booleans, so ``--set recording.service_introspection=off``
    or ``service_introspection: off`` in a file arrived as ``False``."""


_BOOL = "tag:yaml.org,2002:bool"
_Yaml12Loader.yaml_implicit_resolvers = {
    first: [(tag, rx) for tag, rx in resolvers if tag != _BOOL]
    for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
_Yaml12Loader.add_implicit_resolver(_BOOL, re.compile(r"^(?:true|True|TRUE|false|False|FALSE)$"), list("tTfF"))


def read_yaml(text: str):
    """``text`` as YAML, with YAML 1.2's booleans (``_Yaml12Loader``): every settings file, sweep
    file and ``--set`` value is read so."""
    return yaml.load(text, Loader=_Yaml12Loader)  # a SafeLoader subclass


def config_path(name: str) -> Path:
    """A path as given, or the name of a packaged config (``demo``, ``mountain_car``)."""
    path = Path(name)
    if path.is_file():
        return path
    for candidate in (CONFIG_DIR / name, CONFIG_DIR / f"{name}.yaml", _share_config() / f"{name}.yaml"):
        if candidate.is_file():
            return candidate
    raise FileNotFoundError(f"no experiment config {name!r} (looked in {CONFIG_DIR})")


def _share_config() -> Path:
    try:
        from ament_index_python.packages import get_package_share_directory

        return Path(get_package_share_directory("l3_bringup")) / "config"
    except Exception:
        return CONFIG_DIR


def deep_merge(base: dict, override: dict) -> dict:
    out = copy.deepcopy(base)
    for key, value in override.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = deep_merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def set_dotted(settings: dict, key: str, value) -> None:
    """``settings[a][b][c] = value`` for ``key`` ``"a.b.c"``, making the mappings on the way."""
    node = settings
    parts = key.split(".")
    for part in parts[:-1]:
        node = node.setdefault(part, {})
        if not isinstance(node, dict):
            raise UsageError(f"setting {key!r} goes through a non-mapping setting")
    node[parts[-1]] = value


def command_line_overrides(*, trials: int | None = None, episodes: int | None = None, seed: int | None = None,
                           sets: list[str] | None = None) -> dict:  # fmt: skip
    """The overrides of ``l3``'s ``--trials``, ``--episodes`` (target), ``--seed`` and ``--set
    KEY=VALUE`` (a dotted setting and a YAML value), as one nested dict."""
    over: dict = {}
    if trials:
        over["trials"] = trials
    if episodes:
        over["target"] = {"episodes": episodes}
    if seed is not None:
        over["seed"] = seed
    for item in sets or []:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise UsageError(f"--set takes KEY=VALUE (a dotted setting and a YAML value), got {item!r}")
        set_dotted(over, key, read_yaml(value))
    return over


def select_learners(settings: dict, labels: list) -> dict:
    """``settings`` with only the learners ``labels`` of ``algorithms``, in that order (``--set
    algorithms=[A, B]``, a sweep's ``algorithms`` axis); the baseline must be one of them."""
    known = list(settings.get("algorithms") or {})
    for label in labels:
        if label not in known:
            close = closest_name(label, known)
            hint = f"did you mean {close!r}?" if close else f"learners: {known}"
            raise UsageError(f"algorithms: {label!r} is not a learner of the experiment ({hint})")
    baseline = settings.get("baseline")
    if baseline is not None and baseline not in labels:
        raise UsageError(f"algorithms: {list(labels)} must include the baseline {baseline!r} (or set baseline=null)")
    out = copy.deepcopy(settings)
    out["algorithms"] = {label: out["algorithms"][label] for label in labels}
    return out


def load_experiment(name: str, overrides: dict | None = None) -> dict:
    """The resolved settings of config ``name`` (its ``base`` files first) with ``overrides`` over
    them; an ``algorithms`` override that is a list of labels selects those learners."""
    path = config_path(name)
    data = read_yaml(path.read_text()) or {}
    if "base" in data:
        base = load_experiment(str(path.parent / data.pop("base")))
        data = deep_merge(base, data)
    overrides = dict(overrides or {})
    chosen = overrides.pop("algorithms") if isinstance(overrides.get("algorithms"), list) else None
    merged = deep_merge(data, overrides)
    return merged if chosen is None else select_learners(merged, chosen)


def tile_widths_from_bounds(stage: str, domain: str, options: dict, tile_coding: dict) -> dict:
    """``tile_coding`` with ``tiles_per_dimension`` (a number, or one per state variable) turned
    into ``tile_widths``: each variable's range (the domain's state bounds: a gymnasium
    environment's observation space, or its ``state_low``/``state_high`` settings) over its tile
    count. An unbounded variable is refused, naming it and the settings that bound it."""
    from l3_sim.core import make_domain

    out = dict(tile_coding)
    tiles = out.pop("tiles_per_dimension")
    if "tile_widths" in out:
        raise UsageError(f"{stage}.tile_coding: give tile_widths or tiles_per_dimension, not both")
    env = make_domain(domain, 1, 0, **options)
    try:
        low, high, names = np.asarray(env.state_low), np.asarray(env.state_high), list(env.state_names)
    finally:
        getattr(env, "close", lambda: None)()
    unbounded = [n for n, lo, hi in zip(names, low, high, strict=True) if not (np.isfinite(lo) and np.isfinite(hi))]
    if unbounded:
        raise UsageError(f"{stage}.tile_coding.tiles_per_dimension: {domain}'s state {unbounded} is unbounded; set "
                         f"{stage}.domain_options.state_low and state_high (or give tile_widths)")  # fmt: skip
    counts = np.broadcast_to(np.asarray(tiles, dtype=np.float64), low.shape)
    if (counts <= 0).any():
        raise UsageError(f"{stage}.tile_coding.tiles_per_dimension must be > 0")
    out["tile_widths"] = [float(w) for w in (high - low) / counts]
    return out


@dataclass(frozen=True)
class Experiment:
    settings: dict

    @property
    def name(self) -> str:
        return str(self.settings.get("experiment", "experiment"))

    @property
    def baseline(self) -> str | None:
        """The no-transfer learner the metrics compare with (None: none)."""
        return self.settings["baseline"]

    @property
    def labels(self) -> list[str]:
        return list(self.settings["algorithms"])

    @property
    def inprocess_labels(self) -> list[str]:
        """The learners that run on the cores beside the node graph (``backend: inprocess``)."""
        return [
            label for label, algo in self.settings["algorithms"].items() if (algo or {}).get("backend") == "inprocess"
        ]

    @property
    def graph_labels(self) -> list[str]:
        """The learners the node graph's agent runs (and publishes the curves of)."""
        return [label for label in self.labels if label not in self.inprocess_labels]

    def _job_dict(self, stage: str, seed_offset: int) -> dict:
        s = self.settings
        job = {
            k: v for k, v in s[stage].items() if k not in ("case_trial", "projections", "action_projection", "backend")
        }
        job.update(trials=s["trials"], seed=int(s["seed"]) + seed_offset)
        if "tiles_per_dimension" in (job.get("tile_coding") or {}):
            job["tile_coding"] = tile_widths_from_bounds(stage, job["domain"], job.get("domain_options") or {},
                                                         job["tile_coding"])  # fmt: skip
        return job

    @property
    def per_trial_cases(self) -> bool:
        """Whether every target trial has its own case base, built from the source trial of the
        same index (``source.case_trial: per_trial``), instead of one from ``case_trial``."""
        return self.settings["source"].get("case_trial", -1) == PER_TRIAL

    def source_job(self, constructions: list[str] | None = None) -> LearningJob:
        """The source job, building a case base of every construction in ``constructions``
        (default: the experiment's): from source trial ``source.case_trial``, or one per trial
        (``per_trial``: trial t's named ``trial_case_base(name, t)``, its states drawn from a
        stream of its own)."""
        s, cb = self.settings, self.settings["casebase"]
        job = self._job_dict("source", 0)
        wanted = constructions or [cb["construction"]]
        case_trial = s["source"].get("case_trial", -1)
        own = range(int(s["trials"])) if self.per_trial_cases else [None]  # None: the one shared base
        job["build_cases"] = [
            {
                "name": self.case_base_name(c) if t is None else trial_case_base(self.case_base_name(c), t),
                "construction": c,
                "num_cases": cb["num_cases"],
                "best_q_variant": cb.get("best_q_variant", "paper"),
                "trial": case_trial if t is None else t,
                "seed": int(s["seed"]) + 1000 + i + (0 if t is None else CASE_SEED_STRIDE * (t + 1)),
                "samples": required_samples(c, cb["num_cases"], cb.get("best_q_variant", "paper")),
                "scope": list(cb.get("scope") or []),
            }
            for i, c in enumerate(wanted)
            for t in own
        ]
        return LearningJob.from_dict(job)

    def case_base_name(self, construction: str) -> str:
        return f"{self.name}-{construction}"

    def constructions(self) -> list[str]:
        """Every construction some algorithm needs (the default first)."""
        out = [self.settings["casebase"]["construction"]]
        for algo in self.settings["algorithms"].values():
            c = (algo or {}).get("case_base", {}).get("construction")
            if c and c not in out:
                out.append(c)
        return out

    def schedule_preset(self, name: str, overrides: dict | None = None) -> dict:
        """The named schedule of the experiment's ``schedules`` (a learner's ``schedule:
        {preset: name, ...}``), its own keys over the preset's, the preset's over
        ``target.schedule``."""
        presets = self.settings.get("schedules") or {}
        if name not in presets:
            raise UsageError(f"unknown schedule preset {name!r}; known: {sorted(presets)}")
        return deep_merge(presets[name] or {}, overrides or {})

    @property
    def learns_state_mapping(self) -> bool:
        """Whether some learner's projections or action projection are ``auto`` (the
        state-mapping stage runs before the target learners)."""
        t = self.settings["target"]
        for label in self.labels:
            heuristic = (self.settings["algorithms"][label] or {}).get("heuristic") or {}
            for key in ("projections", "action_projection"):
                if heuristic.get(key, t.get(key)) == AUTO:
                    return True
        return False

    def value_baselines(self) -> list[str]:
        """The learners that transfer values (``transfer: timrla | master``) instead of cases."""
        return [label for label, algo in self.settings["algorithms"].items() if (algo or {}).get("transfer")]

    def target_job(self, label: str, transfers: dict[str, dict] | None = None,
                   state_mapping: dict | None = None) -> LearningJob:  # fmt: skip
        """The target learning job of learner ``label``; a value-transfer learner's ``transfer``
        name is resolved in ``transfers`` (``value_baselines.baseline_transfers``), ``auto``
        projections and action projection in ``state_mapping`` (``outputs.learned_state_mapping``);
        a learner's ``max_trials`` caps the experiment's ``trials`` for it (its trials are the
        first ones of the others', the same start streams)."""
        s = self.settings
        algo = copy.deepcopy(s["algorithms"][label] or {})
        algo.pop("backend", None)
        max_trials = algo.pop("max_trials", None)
        if "transfer" in algo:
            name = algo.pop("transfer")
            if transfers is None or name not in transfers:
                raise UsageError(f"learner {label!r}: transfer {name!r} needs the source weights and mappings "
                                 f"(known: {sorted(transfers or {})})")  # fmt: skip
            algo["transfer"] = transfers[name]
        if isinstance(algo.get("schedule"), dict) and "preset" in algo["schedule"]:
            algo["schedule"] = self.schedule_preset(algo["schedule"].pop("preset"), algo["schedule"])
        construction = algo.pop("case_base", {}).get("construction", s["casebase"]["construction"])
        job = deep_merge(self._job_dict("target", 1), algo)
        if max_trials is not None:
            if int(max_trials) < 1:
                raise UsageError(f"learner {label!r}: max_trials must be >= 1, got {max_trials!r}")
            job["trials"] = min(int(job["trials"]), int(max_trials))
        heuristic = job.setdefault("heuristic", {"type": "none"})
        if heuristic.get("type") == "cases":
            heuristic.setdefault("case_base", self.case_base_name(construction))
            heuristic.setdefault("similarity", s["casebase"]["similarity"])
            heuristic.setdefault("threshold", s["casebase"]["threshold"])
            heuristic.setdefault("projections", s["target"].get("projections"))
            heuristic.setdefault("action_projection", s["target"].get("action_projection"))
            heuristic.setdefault("per_trial", self.per_trial_cases)
            for key in ("projections", "action_projection"):
                if heuristic[key] == AUTO:
                    if state_mapping is None:
                        raise UsageError(f"learner {label!r}: {key}: auto needs the learned state mapping")
                    heuristic[key] = state_mapping[key]
        job["label"] = label
        return LearningJob.from_dict(job)

    def job_problems(self) -> list[str]:
        """Build every job of the experiment (the source job with every case base, each
        learner's target job; value transfer with a stand-in, its real one needs the source
        run): the job dataclasses' checks, one line per stage or learner that fails."""
        lines = []
        try:
            self.source_job(self.constructions())
        except (ValueError, KeyError, TypeError) as exc:
            lines.append(f"source: {exc}")
        shared = ""  # a problem of the target section itself is said once, not per learner
        try:
            LearningJob.from_dict(self._job_dict("target", 1))
        except (ValueError, KeyError, TypeError) as exc:
            shared = str(exc)
            lines.append(f"target: {exc}")
        stand_ins = {name: {"method": "none"} for name in TRANSFERS}
        learned = {"projections": None, "action_projection": None}  # (the learned one's shapes are its own)
        for label in self.labels:
            try:
                self.target_job(label, stand_ins, learned)
            except (ValueError, KeyError, TypeError) as exc:
                if str(exc) != shared:
                    lines.append(f"algorithms.{label}: {exc}")
        baseline = self.settings.get("baseline")
        if baseline is not None and baseline not in self.labels:
            close = closest_name(baseline, self.labels)
            hint = f"did you mean {close!r}?" if close else f"learners: {self.labels}"
            lines.append(f"baseline: {baseline!r} is not a learner of algorithms ({hint})")
        return lines


def checked_experiment(settings: dict) -> Experiment:
    """The ``Experiment`` of ``settings`` once they pass the schema (``schema.SCHEMA``) and every
    job builds; else ``SettingsError`` with one line per problem, before anything runs."""
    exp = Experiment(settings)
    lines = settings_problems(settings) or exp.job_problems()
    if lines:
        raise SettingsError(lines)
    return exp
