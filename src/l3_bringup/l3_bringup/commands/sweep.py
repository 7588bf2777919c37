"""Experiment sweeps: a grid of experiment settings, each point a full in-process run.

A sweep file names an experiment and a grid of dotted setting keys to values::

    sweep: lambda_and_seeds
    experiment: mountain_car          # a packaged config or a path
    overrides: {trials: 10}           # applied to every point
    grid:
      seed: [0, 1, 2]
      target.learner.lambda: [0.9, 0.95]
      algorithms: [[SARSA(λ), L3-SARSA(λ)]]   # a list value selects learners by label

Every combination (cartesian product, in file order) is one point: its run folder
``<out>/<sweep>/<k>-<key=value,...>/`` is what ``l3 run`` writes (metrics.json, report.md,
curves.npz, bag/, plots/); ``sweep.json`` and ``sweep.md`` collect every point's metrics.

Without a cluster the points run in local worker processes, each one's trials on
``threads_per_point`` threads. With one (``cluster``: a ``RayCluster``, ``l3 sweep --ray``)
every point runs as ``l3 run --ray`` does, its trials as shards (``experiments.cluster``), all
points at once, so the cluster's CPUs take shards of every point; ``resume`` finishes a sweep
folder (points with their metrics are kept, the others run their missing shards). Results do
not depend on where a point ran.
"""

from __future__ import annotations

import copy
import itertools
import json
import multiprocessing as mp
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import yaml

from l3_bringup.experiments.errors import UsageError
from l3_bringup.experiments.settings import (
    Experiment,
    checked_experiment,
    config_path,
    load_experiment,
    read_yaml,
    select_learners,
    set_dotted,
)


@dataclass(frozen=True)
class SweepPoint:
    index: int
    values: dict  # dotted key -> value
    settings: dict  # resolved experiment settings

    @property
    def name(self) -> str:
        def short(v):
            return "+".join(map(str, v)) if isinstance(v, list) else str(v)

        label = ",".join(f"{k.rsplit('.', 1)[-1]}={short(v)}" for k, v in self.values.items())
        return f"{self.index:03d}-{label}".replace("/", "_").replace(" ", "")


def _set_dotted(settings: dict, key: str, value) -> None:
    if key == "algorithms" and isinstance(value, list):
        settings["algorithms"] = select_learners(settings, value)["algorithms"]
        return
    set_dotted(settings, key, value)


def load_sweep(path: str | Path) -> tuple[str, list[SweepPoint]]:
    """The sweep's name and its points; errors name the bad key."""
    path = config_path(str(path))  # a path, or the name of a packaged sweep file
    spec = read_yaml(path.read_text()) or {}
    unknown = sorted(set(spec) - {"sweep", "experiment", "overrides", "grid"})
    if unknown:
        raise UsageError(f"sweep file {path}: unknown key(s) {unknown}")
    experiment = str(spec.get("experiment", "mountain_car"))
    if not Path(experiment).is_absolute() and (path.parent / experiment).is_file():
        experiment = str(path.parent / experiment)
    config_path(experiment)  # fails early with the config's name
    base = load_experiment(experiment, spec.get("overrides") or {})
    grid = spec.get("grid") or {}
    if not isinstance(grid, dict) or not all(isinstance(v, list) and v for v in grid.values()):
        raise UsageError(f"sweep file {path}: grid must map setting keys to non-empty lists")
    points = []
    for k, combo in enumerate(itertools.product(*grid.values())):
        values = dict(zip(grid, combo, strict=True))
        settings = copy.deepcopy(base)
        for key, value in values.items():
            _set_dotted(settings, key, value)
        checked_experiment(settings)  # every point is checked before the first runs
        points.append(SweepPoint(k, values, settings))
    return str(spec.get("sweep", path.stem)), points


def run_point(point: SweepPoint, out_dir: str, threads: int | None, progress: bool = False) -> dict:
    """Run one point (in whichever process or Ray worker this is) and write its run folder."""
    from l3_bringup.experiments.stages import run_inprocess
    from l3_bringup.reports.run_folder import write_run

    exp = Experiment(point.settings)
    run_dir = Path(out_dir) / point.name
    run_dir.mkdir(parents=True, exist_ok=False)
    outputs = run_inprocess(exp, workers=threads, progress=progress)
    write_run(exp, outputs, run_dir, backend="inprocess")
    return _point_result(point, run_dir)


def run_sweep(
    path: str | Path,
    out_root: str | Path = "runs",
    *,
    cluster=None,
    workers: int | None = None,
    threads_per_point: int = 1,
    resume: Path | None = None,
) -> Path:
    """Run every point; returns the sweep folder (sweep.json, sweep.md, one run folder per point)."""
    name, points = load_sweep(path)
    if resume is not None and cluster is None:
        raise UsageError("--resume finishes a sweep on Ray: give --ray ADDRESS too")
    out_dir = Path(resume) if resume is not None else Path(out_root) / name
    if resume is None and out_dir.exists():
        raise FileExistsError(f"sweep folder {out_dir} exists: finish it with --ray ADDRESS --resume {out_dir}, "
                              "give the sweep another name, or remove the folder")  # fmt: skip
    out_dir.mkdir(parents=True, exist_ok=resume is not None)
    if cluster is not None:
        results = _run_on_cluster(points, out_dir, cluster, resume is not None)
    else:
        count = max(1, min(workers or mp.cpu_count(), len(points)))
        if count == 1:
            results = [run_point(p, str(out_dir), threads_per_point) for p in points]
        else:
            with ProcessPoolExecutor(count, mp_context=mp.get_context("spawn")) as pool:
                results = list(pool.map(run_point, points, [str(out_dir)] * len(points),
                                        [threads_per_point] * len(points)))  # fmt: skip
    (out_dir / "sweep.json").write_text(json.dumps(results, indent=1, ensure_ascii=False))
    (out_dir / "sweep.md").write_text(_table(name, results))
    return out_dir


def _run_on_cluster(points: list[SweepPoint], out_dir: Path, cluster, resume: bool) -> list[dict]:
    """Every point as shards on ``cluster``, all points at once (one driver thread each); a
    point whose run folder has its metrics is kept when resuming."""
    from tqdm import tqdm

    from l3_bringup.experiments.cluster import connect

    connect(cluster)
    results: dict[int, dict] = {}
    todo = []
    for p in points:
        metrics = out_dir / p.name / "metrics.json"
        if resume and metrics.is_file():
            results[p.index] = _point_result(p, out_dir / p.name)
        else:
            todo.append(p)
    with tqdm(total=len(points), initial=len(results), desc="sweep (ray)", unit="point") as bar, \
            ThreadPoolExecutor(max(1, len(todo))) as pool:  # fmt: skip
        futures = {pool.submit(_cluster_point, p, out_dir, cluster, resume): p for p in todo}
        for future in futures:
            results[futures[future].index] = future.result()
            bar.update(1)
    return [results[p.index] for p in points]


def _cluster_point(point: SweepPoint, out_dir: Path, cluster, resume: bool) -> dict:
    """One point as ``l3 run --ray`` runs it, in ``<out_dir>/<point>`` (resumed when it has
    its settings there already)."""
    from l3_bringup.experiments.stages import run_experiment
    from l3_bringup.reports.run_folder import start_run_dir, write_run

    exp = Experiment(point.settings)
    run_dir = out_dir / point.name
    again = resume and (run_dir / "config.yaml").is_file()
    if again:
        start_run_dir(exp, point.name, resume=run_dir)  # (refuses a folder of other settings)
    else:
        run_dir.mkdir(parents=True, exist_ok=False)
        (run_dir / "config.yaml").write_text(yaml.safe_dump(exp.settings, sort_keys=False, allow_unicode=True))
    outputs, _ = run_experiment(exp, run_dir, progress=False, ray=cluster, resume=again)
    write_run(exp, outputs, run_dir, backend="ray")
    return _point_result(point, run_dir)


def _point_result(point: SweepPoint, run_dir: Path) -> dict:
    """A finished point's entry of ``sweep.json``, from its run folder."""
    from l3_bringup.reports.run_folder import algorithm_metrics

    doc = json.loads((run_dir / "metrics.json").read_text())
    return {"point": point.name, "values": point.values, "run_dir": str(run_dir), "metrics": algorithm_metrics(doc)}


def _table(name: str, results: list[dict]) -> str:
    from l3_bringup.reports.metrics import format_table2

    parts = [f"# Sweep {name}", ""]
    for r in results:
        parts += [f"## {r['point']}", "", "```", format_table2(r["metrics"]), "```", ""]
    return "\n".join(parts)
