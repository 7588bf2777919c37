"""`make bench` must run to the end: its smoke mode (every figure's code path at tiny sizes) in
the suite, so that a benchmark that cannot run fails a test. The figures it prints mean nothing."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

BENCH = Path(__file__).resolve().parents[1] / "bench" / "bench.py"


def test_the_benchmark_runs_every_figure_to_the_end(tmp_path, domain_id):
    out = tmp_path / "latest.json"
    committed = {f: (BENCH.parent / f).read_bytes() for f in ("latest.json", "latest.md", "ray_shards.json")}
    run = subprocess.run([sys.executable, str(BENCH), "--smoke", "--out", str(out)], capture_output=True,
                         text=True, timeout=900)  # fmt: skip
    assert run.returncode == 0, run.stderr[-3000:]
    doc = json.loads(out.read_text())
    for key in ("one_core", "table2", "acrobot", "gym_cartpole", "live_view", "humanoid", "graph", "ratios"):
        assert key in doc, key
    hum = doc["humanoid"]
    for part in ("fig8", "learner", "domain", "physics"):
        assert hum[f"{part}_robot_steps_per_s"]["median"] > 0
    # a served run is one LiveView per run (the second of one view raised "episode 0 ended twice")
    assert doc["live_view"]["live_robot_steps_per_s"]["median"] > 0
    table = out.with_suffix(".md").read_text()
    assert "non-physics share" in table
    assert (tmp_path / "ray_shards.json").exists() and (tmp_path / "ray_shards.md").exists()
    assert committed == {f: (BENCH.parent / f).read_bytes() for f in committed}  # the committed run untouched


def test_only_runs_the_named_sections_and_refuses_unknown_ones():
    run = subprocess.run([sys.executable, str(BENCH), "--smoke", "--only", "queries"], capture_output=True,
                         text=True, timeout=300)  # fmt: skip
    assert run.returncode == 0, run.stderr[-2000:]
    assert set(json.loads(run.stdout)) == {"queries"}
    bad = subprocess.run([sys.executable, str(BENCH), "--only", "humanoids"], capture_output=True, text=True)
    assert bad.returncode == 2 and "unknown section(s) ['humanoids']" in bad.stderr
