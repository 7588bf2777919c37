"""One experiment's trials over a Ray cluster of two worker nodes (``ray.cluster_utils.Cluster``
on loopback): 1, 2 and 3 shards give the local run's results to the bit, for the mountain cars
and the humanoid; a worker killed mid-shard is retried with the same result; a cluster that
loses every worker fails the run with a clear error, and ``--resume`` finishes it."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from tiny import TINY

ray = pytest.importorskip("ray")

from ray.cluster_utils import Cluster  # noqa: E402

from l3_bringup.experiments.cluster import RayCluster, run_on_ray  # noqa: E402
from l3_bringup.experiments.errors import ClusterRunError  # noqa: E402
from l3_bringup.experiments.settings import Experiment, deep_merge, load_experiment  # noqa: E402
from l3_bringup.experiments.stages import run_inprocess  # noqa: E402
from l3_bringup.reports.run_folder import experiment_metrics, start_run_dir  # noqa: E402

MOUNTAIN_CAR = deep_merge(TINY, {"trials": 3, "seed": 5})
HUMANOID = {
    "trials": 3,
    "seed": 2,
    "source": {"episodes": 30, "domain_options": {"max_steps": 1000}},
    "mapping": {"iterations": 4000},
    "target": {"episodes": 2, "domain_options": {"episode_s": 1.0}},
    "algorithms": {"Q-learning": {"heuristic": {"type": "none"}}, "L3-Q": {"heuristic": {"type": "cases"}}},
}


@pytest.fixture(scope="module")
def cluster():
    """A head without CPUs and two worker nodes of one CPU each; the driver connected. Ray starts
    its workers at nice 15 (``RAY_worker_niceness``): beside the rest of the suite they would
    wait for every other process, so here they run at the driver's priority."""
    os.environ["RAY_worker_niceness"] = "0"  # noqa: SIM112 (Ray's own spelling)
    c = Cluster(initialize_head=True, head_node_args={"num_cpus": 0})
    c.add_node(num_cpus=1)
    c.add_node(num_cpus=1)
    c.wait_for_nodes()
    ray.init(address=c.address, include_dashboard=False, log_to_driver=False)
    yield c
    ray.shutdown()
    c.shutdown()


def experiment(config: str, overrides: dict) -> Experiment:
    return Experiment(load_experiment(config, overrides))


_LOCAL: dict[str, object] = {}


def local_run(config: str, overrides: dict):
    """The in-process run of an experiment (once per module)."""
    key = json.dumps([config, overrides], sort_keys=True)
    if key not in _LOCAL:
        _LOCAL[key] = run_inprocess(experiment(config, overrides), workers=1, progress=False)
    return _LOCAL[key]


def assert_same_run(exp: Experiment, got, want) -> None:
    """Source curves, case bases, mapping, every learner's curves and case statistics, metrics."""
    np.testing.assert_array_equal(got.source_returns, want.source_returns)
    assert got.mapping == want.mapping
    assert set(got.case_bases) == set(want.case_bases)
    for name, cb in want.case_bases.items():
        for key in ("problems", "actions", "expected_returns"):
            np.testing.assert_array_equal(getattr(got.case_bases[name], key), getattr(cb, key), err_msg=key)
    assert list(got.target_returns) == list(want.target_returns)
    for label, curves in want.inprocess_curves.items():
        mine = got.inprocess_curves[label]
        for key in ("returns", "steps", "xi", "heuristic_fraction"):
            np.testing.assert_array_equal(getattr(mine, key), getattr(curves, key), err_msg=f"{label} {key}")
        assert (mine.cases is None) == (curves.cases is None), label
        if curves.cases is not None:
            for key in ("uses", "episodes_used", "mean_return_after_use", "credit", "weight"):
                np.testing.assert_array_equal(getattr(mine.cases, key), getattr(curves.cases, key), err_msg=key)

    def metrics(outputs) -> str:  # as metrics.json holds them (NaN where a statistic is undefined)
        return json.dumps(experiment_metrics(exp, outputs.target_returns), sort_keys=True)

    assert metrics(got) == metrics(want)


@pytest.mark.parametrize("shards", [1, 2, 3])
def test_a_mountain_car_run_on_two_worker_nodes_equals_the_local_run(cluster, tmp_path, shards):
    exp = experiment("mountain_car", MOUNTAIN_CAR)
    got = run_on_ray(exp, RayCluster(cluster.address, shards=shards), tmp_path, progress=False)
    assert_same_run(exp, got, local_run("mountain_car", MOUNTAIN_CAR))
    stored = sorted(p.name for p in (tmp_path / "shards" / "target").rglob("*+*.npz"))
    assert len(stored) == len(exp.labels) * shards  # every target shard is kept in the run folder
    assert got.execution["shards_per_job"] == shards and got.execution["nodes"] >= 2


def test_workers_that_share_the_drivers_numba_cache_get_its_kernels_compiled_first(cluster, tmp_path, monkeypatch):
    """The test cluster's workers run on this machine with this process's NUMBA_CACHE_DIR: the
    driver compiles (``compile_here``) before the first shard, and the run equals the local run;
    a driver whose cache no worker shares (another folder) runs the shards without compiling."""
    exp = experiment("mountain_car", MOUNTAIN_CAR)
    calls: list[int] = []

    def compile_here() -> None:
        calls.append(len(list(tmp_path.rglob("*+*.npz"))))  # shards finished when it is called

    got = run_on_ray(exp, RayCluster(cluster.address), tmp_path / "a", progress=False, compile_here=compile_here)
    assert calls == [0] and "compile_kernels_s" in got.timings
    assert_same_run(exp, got, local_run("mountain_car", MOUNTAIN_CAR))

    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "elsewhere"))  # (the driver's only: workers keep theirs)
    got = run_on_ray(exp, RayCluster(cluster.address), tmp_path / "b", progress=False, compile_here=compile_here)
    assert calls == [0] and "compile_kernels_s" not in got.timings


@pytest.mark.parametrize("shards", [1, 2, 3])
def test_a_humanoid_run_on_two_worker_nodes_equals_the_local_run(cluster, tmp_path, shards):
    """A humanoid shard is one PyBullet world of its robots, standing where they stand in the
    whole world."""
    pytest.importorskip("pybullet")
    exp = experiment("humanoid", HUMANOID)
    got = run_on_ray(exp, RayCluster(cluster.address, shards=shards), tmp_path, progress=False)
    assert_same_run(exp, got, local_run("humanoid", HUMANOID))


def _processes_titled(prefix: bytes) -> list[int]:
    """Every process whose command line starts with ``prefix`` (Ray titles a worker after its task)."""
    pids = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                if (entry / "cmdline").read_bytes().startswith(prefix):
                    pids.append(int(entry.name))
            except OSError:
                continue
    return pids


def _raylet_of(pid: int) -> int | None:
    """The raylet a Ray worker serves: ``RAY_RAYLET_PID`` in its environment (Ray sets it)."""
    for item in Path(f"/proc/{pid}/environ").read_bytes().split(b"\0"):
        if item.startswith(b"RAY_RAYLET_PID="):
            return int(item.partition(b"=")[2])
    return None


def shard_processes(cluster: Cluster) -> list[int]:
    """The Ray worker processes of ``cluster`` running a shard now: titled ``ray::shard_task``
    and serving one of its raylets, so that a shard of another Ray run on the machine (an
    experiment beside ``make test``) is never the one killed."""
    raylets = {info.process.pid for node in cluster.list_all_nodes() for info in node.all_processes["raylet"]}
    pids = []
    for pid in _processes_titled(b"ray::shard_task"):
        try:
            if _raylet_of(pid) in raylets:
                pids.append(pid)
        except (OSError, ValueError):  # (it ended while its environment was read)
            continue
    return pids


def test_a_shard_of_another_ray_run_is_never_the_one_killed(cluster):
    """A process titled as a shard that this cluster did not start (seen: the mid-shard kill below
    took a worker of an Experiment 2 run beside ``make test``, which then redid its 55 minutes)."""
    raylet = cluster.list_all_nodes()[1].all_processes["raylet"][0].process.pid
    foreign = subprocess.Popen(["bash", "-c", "exec -a ray::shard_task sleep 30"], env={"RAY_RAYLET_PID": "1"})
    ours = subprocess.Popen(["bash", "-c", "exec -a ray::shard_task sleep 30"], env={"RAY_RAYLET_PID": str(raylet)})
    try:
        deadline = time.monotonic() + 5
        while len(_processes_titled(b"ray::shard_task\0" + b"30")) < 2 and time.monotonic() < deadline:
            time.sleep(0.05)
        seen = shard_processes(cluster)
        assert ours.pid in seen and foreign.pid not in seen, (ours.pid, foreign.pid, seen)
    finally:
        for proc in (foreign, ours):
            proc.kill()
            proc.wait()


def test_a_worker_killed_mid_shard_is_retried_and_the_result_is_unchanged(cluster, tmp_path):
    overrides = deep_merge(MOUNTAIN_CAR, {"target": {"episodes": 400}})  # a target shard runs for seconds
    exp = experiment("mountain_car", overrides)
    killed: list[int] = []
    stop = threading.Event()

    seen: set[int] = set()

    def kill_one() -> None:
        running_since: dict[int, float] = {}  # shard process -> since when it runs its shard
        deadline = time.monotonic() + 120
        while not stop.is_set() and time.monotonic() < deadline:
            if (tmp_path / "shards" / "source").exists():
                now, running = time.monotonic(), shard_processes(cluster)
                running_since = {pid: running_since.get(pid, now) for pid in running}
                seen.update(running)
                if mid := [pid for pid, since in running_since.items() if now - since >= 0.3]:  # mid-shard
                    os.kill(mid[0], signal.SIGKILL)
                    killed.append(mid[0])
                    return
            time.sleep(0.05)

    killer = threading.Thread(target=kill_one, daemon=True)
    killer.start()
    try:
        got = run_on_ray(exp, RayCluster(cluster.address, shards=2), tmp_path, progress=False)
    finally:
        stop.set()
        killer.join()
    assert killed, f"no shard was running to be killed; shard processes seen: {seen}"
    assert_same_run(exp, got, local_run("mountain_car", overrides))


def test_a_cluster_that_loses_every_worker_fails_clearly_and_resume_finishes_the_run(cluster, tmp_path):
    """The run splits as the cluster's 2 CPUs say; it resumes on 3 CPUs with the plan's split,
    reusing every finished shard."""
    overrides = deep_merge(MOUNTAIN_CAR, {"target": {"episodes": 400}})
    exp = experiment("mountain_car", overrides)
    run_dir = start_run_dir(exp, "resume", tmp_path)
    target = run_dir / "shards" / "target"
    workers = [n for n in cluster.worker_nodes]

    def remove_workers_after_the_first_target_shard() -> None:
        deadline = time.monotonic() + 180
        while time.monotonic() < deadline and not list(target.rglob("*+*.npz")):
            time.sleep(0.05)
        for node in workers:
            cluster.remove_node(node)

    remover = threading.Thread(target=remove_workers_after_the_first_target_shard, daemon=True)
    remover.start()
    try:
        with pytest.raises(ClusterRunError, match="no CPU for 3 s") as failure:
            run_on_ray(exp, RayCluster(cluster.address, lost_after_s=3.0), run_dir, progress=False)
    finally:
        remover.join()
        for _ in range(3):  # one CPU more than the run started with
            cluster.add_node(num_cpus=1)
        cluster.wait_for_nodes()
    assert f"--resume {run_dir}" in str(failure.value)
    assert "\n" not in str(failure.value)  # one line, as docs/sweeps.md promises
    kept = {p: p.stat().st_mtime_ns for p in target.rglob("*+*.npz")}
    assert 1 <= len(kept) < 2 * len(exp.labels)
    with pytest.raises(ClusterRunError, match="already holds shards"):
        run_on_ray(exp, RayCluster(cluster.address), run_dir, progress=False)
    with pytest.raises(ClusterRunError, match="started with 2 shards per job, not --shards 3"):
        run_on_ray(exp, RayCluster(cluster.address, shards=3), run_dir, progress=False, resume=True)
    got = run_on_ray(exp, RayCluster(cluster.address), run_dir, progress=False, resume=True)
    assert {p: p.stat().st_mtime_ns for p in kept} == kept  # the finished shards were not run again
    assert len(list(target.rglob("*+*.npz"))) == 2 * len(exp.labels)  # the plan's split, not the 3 CPUs'
    assert got.execution["resumed_shards"] >= len(kept) and got.execution["shards_per_job"] == 2
    assert_same_run(exp, got, local_run("mountain_car", overrides))


def test_workers_at_another_commit_are_refused_before_any_shard(cluster, tmp_path):
    """Workers whose checkout is at another commit than the driver's (here their git reads another
    repository: GIT_DIR in the job's runtime environment) are refused at connect, in one line
    naming both commits, and no shard runs."""
    from l3_bringup.provenance import source_at_start

    other = tmp_path / "other"
    git = ["git", "-C", str(other), "-c", "user.name=t", "-c", "user.email=t@example.org"]
    subprocess.run(["git", "init", "-q", str(other)], check=True)
    subprocess.run([*git, "commit", "-q", "--allow-empty", "-m", "another commit"], check=True)
    theirs = subprocess.run([*git, "rev-parse", "HEAD"], check=True, capture_output=True, text=True).stdout.strip()
    ours = source_at_start()[0]
    assert len(ours) == 40 and ours != theirs  # (the suite runs from a git checkout)
    exp = experiment("mountain_car", MOUNTAIN_CAR)
    run_dir = start_run_dir(exp, "other-commit", tmp_path)
    ray.shutdown()
    ray.init(address=cluster.address, include_dashboard=False, log_to_driver=False,
             runtime_env={"env_vars": {"GIT_DIR": str(other / ".git")}})  # fmt: skip
    try:
        with pytest.raises(ClusterRunError) as failure:
            run_on_ray(exp, RayCluster(cluster.address), run_dir, progress=False)
    finally:
        ray.shutdown()
        ray.init(address=cluster.address, include_dashboard=False, log_to_driver=False)
    said = str(failure.value)
    assert f"runs commit {theirs[:12]}, this driver {ours[:12]}" in said and "\n" not in said
    assert not list((run_dir / "shards").rglob("*.npz"))


def test_l3_run_on_ray_writes_the_local_runs_metrics_and_bag(cluster, tmp_path, monkeypatch):
    """The command line: ``l3 run --ray ADDRESS --shards 2`` beside ``l3 run``."""
    from l3_bringup.cli import main
    from l3_bringup.recording.bags import episode_curves

    monkeypatch.chdir(tmp_path)
    settings = ("source.episodes=10", "source.domain_options.max_steps=400", "target.episodes=6",
                "target.domain_options.max_steps=300", "casebase.num_cases=50", "mapping.iterations=20000")  # fmt: skip
    sets = ["--trials", "3", "--seed", "5", *(x for kv in settings for x in ("--set", kv))]
    assert main(["run", "mountain_car", *sets, "--runs-dir", "local", "--workers", "1"]) == 0
    assert main(["run", "mountain_car", *sets, "--runs-dir", "ray", "--ray", cluster.address, "--shards", "2"]) == 0
    (local,), (remote,) = list(Path("local").iterdir()), list(Path("ray").iterdir())
    a, b = (json.loads((d / "metrics.json").read_text()) for d in (local, remote))
    assert b["run"]["backend"] == "ray" and b["run"]["execution"]["shards_per_job"] == 2
    assert {k: v for k, v in a.items() if k != "run"} == {k: v for k, v in b.items() if k != "run"}
    bag_a, bag_b = episode_curves([local / "bag"]), episode_curves([remote / "bag"])
    assert set(bag_a.curves) == set(bag_b.curves) == set(a["run"]["algorithms"])
    for label in bag_a.curves:
        np.testing.assert_array_equal(bag_b.curves[label].returns, bag_a.curves[label].returns)


def test_a_resume_from_another_commit_is_refused_in_one_line(tmp_path, monkeypatch):
    from l3_bringup import provenance
    from l3_bringup.experiments.cluster import resumed_plan, write_plan

    root = tmp_path / "run" / "shards"
    monkeypatch.setattr(provenance, "_SOURCE_AT_START", ("a" * 40, False))
    write_plan(root, 4)
    assert resumed_plan(root, RayCluster("local"))["shards_per_job"] == 4
    assert resumed_plan(root, RayCluster("local", shards=4))["shards_per_job"] == 4
    monkeypatch.setattr(provenance, "_SOURCE_AT_START", ("b" * 40, False))
    with pytest.raises(ClusterRunError) as err:
        resumed_plan(root, RayCluster("local"))
    assert str(err.value) == (f"{root.parent} was started at commit {'a' * 12}, this checkout is at {'b' * 12}: "
                              f"resume it from that commit (git checkout {'a' * 12}) or start a new run")  # fmt: skip
    monkeypatch.setattr(provenance, "_SOURCE_AT_START", ("a" * 40, True))
    with pytest.raises(ClusterRunError, match=r"this checkout is at a{12} with local changes"):
        resumed_plan(root, RayCluster("local"))


def test_bad_ray_options_are_refused_before_anything_runs(tmp_path, capsys):
    from l3_bringup.cli import main

    assert main(["run", "mountain_car", "--resume", str(tmp_path)]) == 2
    assert "--resume continues a run on Ray" in capsys.readouterr().err
    assert main(["run", "mountain_car", "--shards", "2"]) == 2
    assert main(["reproduce", "pairing", "--ray", "local"]) == 2
    assert "drop --ray" in capsys.readouterr().err
    with pytest.raises(ValueError, match="shards must be >= 1"):
        RayCluster("local", shards=0)
    exp = experiment("mountain_car", MOUNTAIN_CAR)
    run_dir = start_run_dir(exp, "x", tmp_path)
    other = experiment("mountain_car", deep_merge(MOUNTAIN_CAR, {"seed": 6}))
    with pytest.raises(ValueError, match="differ at seed"):
        start_run_dir(other, "x", resume=run_dir)
    with pytest.raises(FileNotFoundError, match="not a run folder"):
        start_run_dir(exp, "x", resume=tmp_path / "nothing")
