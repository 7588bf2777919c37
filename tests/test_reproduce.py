"""Each reproduction command runs end to end on a tiny size and writes its folder."""

from __future__ import annotations

import json

import pytest
from tiny import TINY

from l3_bringup.commands import reproduce
from l3_bringup.experiments.stages import Placement


@pytest.mark.parametrize("what", ["table2", "table4", "fig2", "fig5", "fig7"])
def test_reproduction_command_writes_its_folder(what, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    run_dir = tmp_path / reproduce.COMMANDS[what]("mountain_car", overrides=TINY, place=Placement(workers=1))
    out = capsys.readouterr().out
    metrics = json.loads((run_dir / "metrics.json").read_text())
    assert (run_dir / "bag" / "metadata.yaml").is_file() and (run_dir / "plots" / "learning_curves.png").is_file()
    assert metrics["run"]["algorithms"] and "SARSA(λ)" in metrics
    if what == "table4":
        table = json.loads((run_dir / "table4.json").read_text())
        assert set(table) == {"SARSA(λ)", "HA-SARSA(λ)", "L3-SARSA(λ)", "case acquisition", "mapping"}
        assert all(row["wall_s"] > 0 for row in table.values()) and "paper s per trial" in out
    if what == "fig7":
        assert len(metrics["run"]["algorithms"]) == 5 and (run_dir / "plots" / "fig7.png").is_file()
    if what == "fig2":
        assert "Fig. 4:" in out and (run_dir / "plots" / "t_test.png").is_file()


def test_trust_runs_every_schedule_with_every_case_base(tmp_path, monkeypatch, capsys):
    """Issue 14: one entry per learner, named schedule x case base, with case statistics."""
    monkeypatch.chdir(tmp_path)
    run_dir = tmp_path / reproduce.trust("mountain_car", overrides=TINY, place=Placement(workers=1))
    out = capsys.readouterr().out
    metrics = json.loads((run_dir / "metrics.json").read_text())
    labels = metrics["run"]["algorithms"]
    expected = {f"L3-SARSA(λ)[{s},{c}]" for s in reproduce.TRUST_SCHEDULES for c in reproduce.TRUST_CASE_BASES}
    seeded = {f"L3-SARSA(λ)[values,{c}{reach}]" for c in reproduce.TRUST_CASE_BASES
              for reach in ("", ",scope")}  # the case-seeded values, both reaches  # fmt: skip
    both = {f"L3-SARSA(λ)[both,{s},{c}]" for s in reproduce.TRUST_SCHEDULES for c in reproduce.TRUST_CASE_BASES}
    assert (
        set(labels) == {"SARSA(λ)", "L3-SARSA(λ)", "L3-SARSA(λ) [auto]", "TiMRLA", "MASTER"} | expected | seeded | both
    )
    master = metrics["value_transfer"]["master"]
    assert master["action_maps"]["[0, 1]"]["west"] == "left"  # the x pair's learned mapping
    assert set(metrics["TiMRLA"]) >= {"jumpstart", "transfer_ratio", "asymptote_vs_baseline"}
    for label in seeded:  # no heuristic in the choice: nothing to credit a case with
        assert "cases" not in metrics[label] and metrics[label]["asymptote_vs_baseline"]["p"] >= 0.0
    for label in (x for x in labels if x.startswith("L3") and x not in seeded):
        cases = metrics[label]["cases"]
        assert len(cases["uses"]) == 50 and sum(cases["uses"]) > 0  # TINY's 50 cases, some followed
        assert metrics[label]["asymptote_vs_baseline"]["p"] >= 0.0
    assert "cases" not in metrics["SARSA(λ)"] and "cases" not in metrics["MASTER"]
    from l3_bringup.recording.bags import episode_curves

    bagged = episode_curves([run_dir / "bag"]).curves  # the bag holds the case statistics too
    for label in (x for x in labels if x.startswith("L3") and x not in seeded):
        assert bagged[label].cases.to_dict() == metrics[label]["cases"], label
    assert bagged["MASTER"].cases is None
    assert "worse at 99 %" in out and (run_dir / "plots" / "cases.png").is_file()
    assert (run_dir / "trust.md").read_text().count("| L3-SARSA(λ)") == len(labels) - 3


def test_a_learner_names_a_schedule_preset_and_overrides_it():
    from l3_bringup.experiments.settings import Experiment, load_experiment

    settings = load_experiment("mountain_car")
    adaptive = {"preset": "adaptive", "deviation": 0.3}
    settings["algorithms"] = {"a": {"heuristic": {"type": "cases"}, "schedule": adaptive}}
    schedule = Experiment(settings).target_job("a").schedule
    assert schedule.credit == "deviation" and schedule.deviation == 0.3 and schedule.kill_switch_bad_episodes is None
    assert schedule.bad_return == -4990  # target.schedule under the preset
    settings["algorithms"]["a"]["schedule"] = {"preset": "bogus"}
    with pytest.raises(ValueError, match="unknown schedule preset 'bogus'"):
        Experiment(settings).target_job("a")


HUMANOID_TINY = {
    "trials": 2,
    "source": {"episodes": 30, "domain_options": {"max_steps": 1000}},
    "mapping": {"iterations": 4000},
    "target": {"episodes": 2, "domain_options": {"episode_s": 1.0}},
    "state_mapping": {"transitions": 2000},
}


@pytest.mark.parametrize("what", ["fig8", "fig10"])
def test_humanoid_reproduction_writes_its_folder(what, tmp_path, monkeypatch, capsys):
    pytest.importorskip("pybullet")
    monkeypatch.chdir(tmp_path)
    run_dir = tmp_path / reproduce.COMMANDS[what]("humanoid", overrides=HUMANOID_TINY, place=Placement(workers=1))
    out = capsys.readouterr().out
    metrics = json.loads((run_dir / "metrics.json").read_text())
    if what == "fig8":
        # the paper's three learners, then each named variant beside them
        assert metrics["run"]["algorithms"] == ["Q-learning", "HAQL", "L3-Q", "HAQL [hip joint]", "L3-Q [torso pitch]",
                                                "L3-Q [auto]", "L3-Q [values]",
                                                "L3-Q [values, torso pitch]"]  # fmt: skip
        assert metrics["state_mapping"]["target_transitions"] > 0
        assert all(metrics[k]["curve"] == "goals" for k in metrics["run"]["algorithms"])
        assert set(metrics["mapping"]) == {"hip+", "hip-", "knee+", "knee-", "ankle+", "ankle-", "none"}
        assert "L3-Q differs from Q-learning" in out and "paper: 350)" in out
        pairs = {(c["learner"], c["against"]) for c in metrics["comparisons"]}
        assert {("L3-Q", "Q-learning"), ("L3-Q", "HAQL"), ("L3-Q [torso pitch]", "L3-Q")} <= pairs
        for png in ("learning_curves.png", "t_test.png", "robot.png"):
            assert (run_dir / "plots" / png).is_file()
    else:
        assert set(metrics["fig10"]) == {"hip", "knee", "ankle"}
        assert metrics["run"]["algorithms"] == ["Q-learning", "L3-Q hip", "L3-Q knee", "L3-Q ankle"]
        assert ("L3-Q hip", "L3-Q ankle") in {(c["learner"], c["against"]) for c in metrics["comparisons"]}
        assert (run_dir / "plots" / "fig10.png").is_file() and (run_dir / "plots" / "fig11.png").is_file()


def test_a_run_of_one_learner_without_a_baseline_writes_its_folder(tmp_path, monkeypatch, capsys):
    """``baseline: null`` (a learner run alone, e.g. L3-Q with a case base per trial, read against
    another run's baseline): the folder is written with no metric against a baseline (the |T|
    curves and the jumpstart need one; this ended in a KeyError after the whole run)."""
    pytest.importorskip("pybullet")
    monkeypatch.chdir(tmp_path)
    overrides = {**HUMANOID_TINY, "algorithms": ["L3-Q"], "baseline": None,
                 "source": {**HUMANOID_TINY["source"], "case_trial": "per_trial"}}  # fmt: skip
    run_dir = tmp_path / reproduce.fig8("humanoid", overrides=overrides, place=Placement(workers=1))
    metrics = json.loads((run_dir / "metrics.json").read_text())
    assert metrics["run"]["algorithms"] == ["L3-Q"] and metrics["run"]["baseline"] is None
    assert metrics["L3-Q"]["jumpstart"] is None and metrics["comparisons"] == []
    assert "| L3-Q |" in (run_dir / "fig8.md").read_text()
    assert (run_dir / "plots" / "learning_curves.png").is_file()


def test_pairing_rolls_out_each_l3_learners_case_policy(tmp_path, monkeypatch, capsys):
    """`l3 reproduce pairing`: per L3 learner (the paper's pairing and the torso-pitch variant)
    the case policy's goals and attempts over one episode of every robot."""
    pytest.importorskip("pybullet")
    monkeypatch.chdir(tmp_path)
    run_dir = tmp_path / reproduce.pairing("humanoid", overrides=HUMANOID_TINY, place=Placement(workers=1))
    doc = json.loads((run_dir / "metrics.json").read_text())
    assert {"L3-Q", "L3-Q [torso pitch]", "L3-Q [auto]"} <= set(doc) and doc["run"]["command"]
    assert doc["L3-Q"]["projections"] == [[0, 1, 3, 4]] and doc["L3-Q [torso pitch]"]["projections"] == [[3, 1, 4, 4]]
    for label in ("L3-Q", "L3-Q [torso pitch]"):
        d = doc[label]
        assert d["robots"] == 2 and d["steps"] == 50  # 2 trials, 1 s of 20 ms cycles
        assert 0 <= d["goals"] <= d["attempts"] - d["robots"]  # every goal restarts its robot
    assert "| L3-Q [torso pitch] |" in capsys.readouterr().out


def test_state_mapping_counts_the_seeds_that_give_the_hand_mapping(tmp_path):
    """Two seeds of the 3D car's learned state mapping, both mountain_car.yaml's by hand; a
    hand mapping with west read on (y, y_dot) is given by none."""
    run_dir = reproduce.state_mapping("mountain_car", seeds=2, place=Placement(runs_dir=tmp_path))
    doc = json.loads((tmp_path / run_dir / "metrics.json").read_text())
    assert doc["hand_mapping_seeds"] == 2 and sorted(doc["state_mapping"]) == ["3", "4"]
    assert "for 2 of 2 seeds" in (tmp_path / run_dir / "state_mapping.md").read_text()
    wrong = {"target": {"action_projection": [-1, 1, 0, 1, 1]}}
    run_dir = reproduce.state_mapping("mountain_car", seeds=1, overrides=wrong, place=Placement(runs_dir=tmp_path))
    assert json.loads((tmp_path / run_dir / "metrics.json").read_text())["hand_mapping_seeds"] == 0
