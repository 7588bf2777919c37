"""`make bench` must run to the end: its smoke mode (every figure's code path at tiny sizes) in
the suite, so that a benchmark that cannot run fails a test. The figures it prints mean nothing."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

BENCH = Path(__file__).resolve().parents[1] / "bench" / "bench.py"


def _run_in_own_group(argv: list[str], timeout: float) -> subprocess.CompletedProcess:
    """``subprocess.run`` in a process group of its own, the whole group killed on timeout: the
    bench starts ``bench/ray_shards.py`` and its Ray cluster, which would outlive a killed bench."""
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        out, err = proc.communicate()
        raise AssertionError(f"the bench ran over {timeout:.0f} s; its last output: {err[-2000:]}") from None
    return subprocess.CompletedProcess(argv, proc.returncode, out, err)


def test_the_benchmark_runs_every_figure_to_the_end(tmp_path, domain_id):
    out = tmp_path / "latest.json"
    committed = {f: (BENCH.parent / f).read_bytes() for f in ("latest.json", "latest.md", "ray_shards.json")}
    run = _run_in_own_group([sys.executable, str(BENCH), "--smoke", "--out", str(out)], timeout=900)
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
