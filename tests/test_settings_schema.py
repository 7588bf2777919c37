"""An experiment's settings are checked as a whole before any stage runs (experiments/schema.py):
a misspelt key in a file or a --set is refused in one line naming it and its nearest known key,
exit code 2, and no run folder is made."""

from __future__ import annotations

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
