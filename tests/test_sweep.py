"""Sweeps: grid expansion, bad files, and a small sweep locally and on a local Ray instance."""

from __future__ import annotations

import json

import pytest
import yaml
from tiny import TINY

from l3_bringup.commands.sweep import load_sweep, run_sweep
from l3_bringup.experiments.cluster import RayCluster


def sweep_file(tmp_path, grid, name="s"):
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump({"sweep": name, "experiment": "mountain_car", "overrides": TINY, "grid": grid},
                                   allow_unicode=True, sort_keys=False))  # fmt: skip
    return path


def test_grid_expands_in_order_and_bad_keys_are_named(tmp_path):
    name, points = load_sweep(sweep_file(tmp_path, {"seed": [1, 2], "target.learner.lambda": [0.9, 0.95]}))
    assert name == "s"
    assert [p.values for p in points] == [
        {"seed": 1, "target.learner.lambda": 0.9},
        {"seed": 1, "target.learner.lambda": 0.95},
        {"seed": 2, "target.learner.lambda": 0.9},
        {"seed": 2, "target.learner.lambda": 0.95},
    ]
    assert points[3].settings["target"]["learner"]["lambda"] == 0.95 and points[3].settings["seed"] == 2
    assert points[0].settings["trials"] == 2
    with pytest.raises(ValueError, match="is not a learner of the experiment"):
        load_sweep(sweep_file(tmp_path, {"algorithms": [["SARSA(λ)", "nope"]]}, "bad"))
    with pytest.raises(ValueError, match="non-empty lists"):
        load_sweep(sweep_file(tmp_path, {"seed": 3}, "bad2"))
    with pytest.raises(FileNotFoundError):
        load_sweep(tmp_path / "missing.yaml")


def test_small_sweep_locally_and_on_ray_gives_the_same_runs(tmp_path):
    pytest.importorskip("ray")
    path = sweep_file(tmp_path, {"seed": [0, 1], "algorithms": [["SARSA(λ)", "L3-SARSA(λ)"]]})
    local = run_sweep(path, tmp_path / "local", workers=1)
    on_ray = run_sweep(path, tmp_path / "ray", cluster=RayCluster("local", shards=2))
    a = json.loads((local / "sweep.json").read_text())
    b = json.loads((on_ray / "sweep.json").read_text())
    names = ["000-seed=0,algorithms=SARSA(λ)+L3-SARSA(λ)", "001-seed=1,algorithms=SARSA(λ)+L3-SARSA(λ)"]
    assert [r["point"] for r in a] == [r["point"] for r in b] == names
    assert [r["metrics"] for r in a] == [r["metrics"] for r in b]
    seeds = [yaml.safe_load((on_ray / r["point"] / "config.yaml").read_text())["seed"] for r in b]
    assert seeds == [0, 1]  # each point ran its own settings
    for r in b:
        assert set(r["metrics"]) == {"SARSA(λ)", "L3-SARSA(λ)"}
        run_dir = on_ray / r["point"]
        assert (run_dir / "metrics.json").is_file() and (run_dir / "bag" / "metadata.yaml").is_file()
    assert "L3-SARSA(λ)" in (on_ray / "sweep.md").read_text()


def test_a_sweep_into_a_folder_that_exists_is_refused_in_one_line(tmp_path, capsys):
    from l3_bringup.cli import main

    path = sweep_file(tmp_path, {"seed": [0]}, "again")
    (tmp_path / "runs" / "again").mkdir(parents=True)
    assert main(["sweep", str(path), "--runs-dir", str(tmp_path / "runs")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "exists" in err and "--resume" in err and "another name" in err
