"""Committed results: a run folder exported to docs/results/, the docs blocks quoting it, and
the repository's own pages held to the folders they quote."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    from l3_bringup.experiments.settings import Experiment, load_experiment
    from l3_bringup.experiments.stages import run_inprocess
    from l3_bringup.reports.run_folder import write_run

    exp = Experiment(load_experiment("mountain_car", {
        "trials": 3, "seed": 5, "source": {"episodes": 20},
        "mapping": {"iterations": 100_000, "parallel": 2000, "bias": -0.002},
        "target": {"episodes": 6, "domain_options": {"max_steps": 1500}}}))  # fmt: skip
    out = tmp_path_factory.mktemp("run")
    write_run(exp, run_inprocess(exp, workers=1, progress=False), out, backend="inprocess")
    return out


def test_a_run_folder_records_its_command_commit_and_wall_time(run_dir):
    run = json.loads((run_dir / "metrics.json").read_text())["run"]
    assert run["command"] and len(run["git_commit"]) == 40 and isinstance(run["git_dirty"], bool)
    assert run["wall_s"] > 0 and run["machine"]["cores"] >= 1 and run["versions"]["numpy"] == np.__version__


def test_export_writes_the_curves_and_the_provenance(run_dir, tmp_path):
    from l3_bringup.reports.results import export

    out = export(run_dir, tmp_path / "res", command="l3 run demo", wall_s=12.0, allow_dirty=True)
    record = json.loads((out / "run.json").read_text())
    assert record["command"] == "l3 run demo" and record["wall_s"] == 12.0
    assert record["git_commit"] == json.loads((run_dir / "metrics.json").read_text())["run"]["git_commit"]
    assert (out / "plots" / "learning_curves.png").is_file() and (out / "config.yaml").is_file()
    with np.load(run_dir / "curves.npz") as data:  # the CSV holds the mean and std of each learner's returns
        l3 = data["target/L3-SARSA(λ)"]
    rows = list(csv.DictReader((out / "curves.csv").open()))
    assert len(rows) == l3.shape[1]
    for e, row in enumerate(rows):
        assert float(row["L3-SARSA(λ) mean"]) == pytest.approx(l3[:, e].mean(), rel=1e-5)
        assert float(row["L3-SARSA(λ) std"]) == pytest.approx(l3[:, e].std(), rel=1e-5, abs=1e-9)
        assert row["L3-SARSA(λ) trials"] == "3"


def test_export_refuses_a_run_that_cannot_be_traced(run_dir, tmp_path):
    from l3_bringup.reports.results import export

    doc = json.loads((run_dir / "metrics.json").read_text())
    doc["run"]["git_dirty"] = True
    (tmp_path / "dirty").mkdir()
    (tmp_path / "dirty" / "metrics.json").write_text(json.dumps(doc))
    with pytest.raises(ValueError, match="uncommitted changes"):
        export(tmp_path / "dirty", tmp_path / "out")
    doc["run"].pop("command")
    doc["run"]["git_dirty"] = False
    (tmp_path / "dirty" / "metrics.json").write_text(json.dumps(doc))
    with pytest.raises(ValueError, match="records no command"):
        export(tmp_path / "dirty", tmp_path / "out")


def test_a_quoted_block_is_checked_and_rewritten_from_its_folder(run_dir, tmp_path):
    from l3_bringup.reports.results import export, stale, sync, tables

    export(run_dir, tmp_path / "docs" / "results" / "small", command="l3 run demo", allow_dirty=True)
    body = tables(tmp_path / "docs" / "results" / "small", "docs/results/small")
    metrics = json.loads((run_dir / "metrics.json").read_text())
    jump = metrics["L3-SARSA(λ)"]["jumpstart"]
    assert f"| L3-SARSA(λ) | {jump:.0f} ± " in body and "`l3 run demo`" in body and "at commit `" in body
    assert "files: `docs/results/small/`" in body and str(tmp_path) not in body  # no path of this machine
    page = tmp_path / "page.md"
    page.write_text(f"# A page\n\n<!-- results: docs/results/small -->\n{body}<!-- /results -->\n\nafter\n")
    assert stale([page], tmp_path) == []
    page.write_text(page.read_text().replace(f"| L3-SARSA(λ) | {jump:.0f} ± ", "| L3-SARSA(λ) | 1 ± "))
    assert stale([page], tmp_path) == [f"{page}: docs/results/small"]
    assert sync([page], tmp_path) == [str(page)] and stale([page], tmp_path) == []
    assert page.read_text().endswith("<!-- /results -->\n\nafter\n")


def test_the_repository_pages_quote_their_results_folders_as_they_are():
    """README.md and docs/*.md state each committed result as its folder gives it
    (`l3 results sync` rewrites them; `l3 results check` lists the stale ones)."""
    from l3_bringup.reports.results import quoted_blocks, stale

    pages = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
    quoted = [m["path"] for page in pages for m in quoted_blocks(page)]
    for path in quoted:
        assert (ROOT / path / "run.json").is_file(), f"{path} is quoted but not committed"
    assert stale(pages, ROOT) == []


def test_a_run_records_the_checkout_it_started_from(monkeypatch):
    """Commits may land while a long run goes on: its record names the commit it started from
    and says that the checkout changed (it named the commit at its end)."""
    from l3_bringup import provenance

    state = {"commit": "a" * 40, "dirty": False}
    monkeypatch.setattr(provenance, "git_commit", lambda: state["commit"])
    monkeypatch.setattr(provenance, "git_dirty", lambda: state["dirty"])
    monkeypatch.setattr(provenance, "_SOURCE_AT_START", None)
    provenance.source_at_start()
    state.update(commit="b" * 40, dirty=True)
    record = provenance.run_record()
    assert record["git_commit"] == "a" * 40 and record["git_dirty"] is False
    assert record["git_changed_during_run"] is True
