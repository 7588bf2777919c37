"""An experiment's settings are checked as a whole before any stage runs (experiments/schema.py):
a misspelt key in a file or a --set is refused in one line naming it and its nearest known key,
exit code 2, and no run folder is made."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from l3_bringup.cli import main
from l3_bringup.experiments.errors import SettingsError
from l3_bringup.experiments.settings import CONFIG_DIR, checked_experiment, command_line_overrides, load_experiment

PACKAGED = sorted(p.stem for p in CONFIG_DIR.glob("*.yaml") if p.stem != "sweep_example")


@pytest.mark.parametrize("name", PACKAGED)
def test_every_packaged_experiment_passes(name):
    assert checked_experiment(load_experiment(name)).labels


# (a --set, the line that must name the problem)
CASES = [
    (["casebase.thresold=0.2"], "casebase.thresold: unknown setting (did you mean 'casebase.threshold'?)"),
    (["mapping.bais=0.1"], "mapping.bais: unknown setting (did you mean 'mapping.bias'?)"),
    (["trails=3"], "trails: unknown setting (did you mean 'trials'?)"),
    (["target.learner.alpah=0.1"], "target: learner: unknown key(s) 'alpah' (did you mean 'alpha'?)"),
    (["target.schedule.xi_dcay=0.5"], "target: schedule: unknown key(s) 'xi_dcay' (did you mean 'xi_decay'?)"),
    (["algorithms.L3-SARSA(λ).heuristic.tpye=cases"], "algorithms.L3-SARSA(λ): heuristic: unknown key(s) 'tpye'"),
    (["algorithms.L3-SARSA(λ).case_bse={construction: argmin}"], "algorithms.L3-SARSA(λ).case_bse: unknown setting "
     "(did you mean 'algorithms.L3-SARSA(λ).case_base'?)"),
    (["casebase.construction=argmaxx"], "casebase.construction: 'argmaxx' is not one of"),
    (["metrics.confidence=1.5"], "metrics.confidence: 1.5 is greater than or equal to the maximum of 1"),
    (["casebase.num_cases=0"], "casebase.num_cases: 0 is less than the minimum of 1"),
    (["baseline=SARSA"], "baseline: 'SARSA' is not a learner of algorithms (did you mean 'SARSA(λ)'?)"),
]  # fmt: skip


@pytest.mark.parametrize(("sets", "line"), CASES, ids=[c[0][0] for c in CASES])
def test_a_bad_setting_is_named_with_its_nearest_key(sets, line):
    with pytest.raises(SettingsError) as err:
        checked_experiment(load_experiment("demo", command_line_overrides(sets=sets)))
    assert len(err.value.lines) == 1
    assert err.value.lines[0].startswith(line)


def test_every_problem_is_its_own_line():
    sets = ["casebase.thresold=0.2", "mapping.bais=0.1", "metrics.confidence=2"]
    with pytest.raises(SettingsError) as err:
        checked_experiment(load_experiment("demo", command_line_overrides(sets=sets)))
    assert [line.split(":")[0] for line in err.value.lines] == ["casebase.thresold", "mapping.bais",
                                                                "metrics.confidence"]  # fmt: skip


@pytest.mark.parametrize("how", ["file", "set"])
def test_off_on_yes_and_no_are_words_not_booleans(how, tmp_path):
    """YAML 1.1 (PyYAML's default) reads ``off`` as False: ``--set
    recording.service_introspection=off`` was refused as "False is not one of ['off',
    'metadata', 'contents']". Settings read YAML 1.2's booleans: only true and false."""
    if how == "file":
        path = tmp_path / "mine.yaml"
        path.write_text(f"base: {CONFIG_DIR / 'demo.yaml'}\nrecording:\n  service_introspection: off\n")
        settings = load_experiment(str(path))
    else:
        settings = load_experiment("demo", command_line_overrides(sets=["recording.service_introspection=off"]))
    assert checked_experiment(settings).settings["recording"]["service_introspection"] == "off"
    on = load_experiment("humanoid", command_line_overrides(sets=["target.domain_options.start_outside_goal=True"]))
    assert checked_experiment(on).settings["target"]["domain_options"]["start_outside_goal"] is True


def test_a_list_of_labels_runs_only_those_learners():
    full = load_experiment("humanoid")
    exp = checked_experiment(load_experiment("humanoid", command_line_overrides(
        sets=["algorithms=[Q-learning, HAQL, L3-Q]", "target.restart_return=attempt"])))  # fmt: skip
    assert exp.labels == ["Q-learning", "HAQL", "L3-Q"]
    assert all(exp.settings["algorithms"][k] == full["algorithms"][k] for k in exp.labels)
    assert exp.settings["target"]["restart_return"] == "attempt"
    with pytest.raises(ValueError, match=r"'L3-Qq' is not a learner of the experiment \(did you mean 'L3-Q'\?\)"):
        load_experiment("humanoid", command_line_overrides(sets=["algorithms=[Q-learning, L3-Qq]"]))
    with pytest.raises(ValueError, match="must include the baseline 'Q-learning'"):
        load_experiment("humanoid", command_line_overrides(sets=["algorithms=[L3-Q]"]))


@pytest.mark.parametrize("how", ["file", "set"])
def test_the_command_line_refuses_before_any_stage(how, tmp_path, capsys):
    runs = tmp_path / "runs"
    argv = ["run", "--config", "demo", "--runs-dir", str(runs)]
    if how == "file":
        bad = tmp_path / "bad.yaml"
        bad.write_text(f"base: {CONFIG_DIR / 'demo.yaml'}\ncasebase:\n  thresold: 0.2\n")
        argv = ["run", str(bad), "--runs-dir", str(runs)]
    else:
        argv += ["--set", "casebase.thresold=0.2"]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1] == "l3: settings: casebase.thresold: unknown setting (did you mean 'casebase.threshold'?)"
    assert not runs.exists()  # nothing ran, nothing was written
    with pytest.raises(SystemExit):  # (reproduce takes the same check)
        main(["reproduce", "table9"])
    assert main(["reproduce", "table2", "--set", "mapping.bais=0.1", "--runs-dir", str(runs)]) == 2
    assert "mapping.bais: unknown setting (did you mean 'mapping.bias'?)" in capsys.readouterr().err
    assert not runs.exists()


REPO = Path(__file__).resolve().parents[1]
FILE_SUFFIXES = (".json", ".sqlite", ".yaml", ".md", ".csv", ".npz", ".png", ".mcap")
SETTING = re.compile(r"`((?:\*|source|target|casebase|mapping|metrics|value_transfer|recording|algorithms)\.[^` =:]+)")


def test_the_settings_page_is_the_schema_rendered():
    """docs/settings.md cannot drift from the schema and the job classes it is made from."""
    from l3_bringup.experiments.schema import settings_reference

    page = (REPO / "docs" / "settings.md").read_text()
    assert page == settings_reference(), "regenerate: python -m l3_bringup.experiments.schema > docs/settings.md"


def _setting_exists(path: str) -> bool:
    """Whether a dotted setting the docs name is one the schema or a job class knows (a
    domain's ``domain_options`` are its own; ``*`` is source and target alike, a label any)."""
    from dataclasses import fields

    from l3_agent.core.job import HeuristicSpec
    from l3_agent.core.schedule import HeuristicSchedule
    from l3_agent.core.td import TDSettings
    from l3_agent.core.tile_coding import TileCoderSpec
    from l3_bringup.experiments.schema import SCHEMA

    jobs = {"learner": TDSettings, "tile_coding": TileCoderSpec, "heuristic": HeuristicSpec,
            "schedule": HeuristicSchedule}  # fmt: skip
    parts = path.split(".")
    node = SCHEMA
    if parts[0] == "*":
        parts[0] = "target"
    for k, part in enumerate(parts):
        if "anyOf" in node:
            node = next(s for s in node["anyOf"] if s.get("type") == "object")
        props = node.get("properties", {})
        if part in props:
            node = props[part]
        elif isinstance(node.get("additionalProperties"), dict):  # a learner's label
            node = node["additionalProperties"]
        else:
            return False
        if part == "domain_options":
            return True
        if part in jobs and k + 1 < len(parts):
            known = {f.name for f in fields(jobs[part])} | ({"lambda"} if part == "learner" else set())
            return parts[k + 1] in known and k + 2 == len(parts)
    return True


def test_every_setting_the_docs_name_is_a_setting():
    """A dotted setting in README or docs/ (`target.restart_return`, `algorithms.*.heuristic.rules`)
    names one the schema or a job class knows, so a renamed setting cannot linger in a page."""
    named = set()
    for page in [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]:
        for path in SETTING.findall(page.read_text()):
            if not path.endswith(FILE_SUFFIXES) and "<" not in path:
                named.add((page.name, path))
    assert len(named) > 40  # (the pages do name settings: the scan is not vacuous)
    unknown = sorted(f"{page}: {path}" for page, path in named if not _setting_exists(path))
    assert not unknown, unknown
    assert not _setting_exists("target.schedule.xi_decy") and not _setting_exists("casebase.thresold")


CONFIG_BLOCK = re.compile(r"(?:<!-- config: (?P<path>[^ ]+) -->\n)?```yaml\n(?P<body>.*?)```", re.S)


def test_every_config_the_docs_show_is_the_packaged_file_and_loads():
    """A YAML block in README or docs/ names the packaged file it shows (``<!-- config: PATH -->``
    above it); every top-level section it shows equals that file's, and the file loads as the
    experiment (or the sweep) it is, every setting checked."""
    import yaml

    from l3_bringup.commands.sweep import load_sweep

    shown = 0
    for page in [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]:
        for block in CONFIG_BLOCK.finditer(page.read_text()):
            assert block["path"], f"{page.name}: a yaml block names no packaged file (<!-- config: PATH -->)"
            path = REPO / block["path"]
            packaged, body = yaml.safe_load(path.read_text()), yaml.safe_load(block["body"])
            for key, value in body.items():
                assert packaged.get(key) == value, f"{page.name}: {key} differs from {block['path']}"
            if "sweep" in packaged:
                assert load_sweep(path)[1]  # (every point checked)
            else:
                checked_experiment(load_experiment(str(path)))
            shown += 1
    assert shown >= 2
