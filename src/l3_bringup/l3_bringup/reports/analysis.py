"""``l3 analyze``: a run's metrics, tables and plots from its bags alone.

``analyze`` reads the ``episode_stats`` of one or more bags (``bags.episode_curves``), takes
the experiment settings stored in the first bag's metadata (``l3.settings_yaml``, written by
the recorder) for the baseline and metric windows, and writes ``metrics.json``, ``report.md``
and the Fig. 2 / Fig. 4 style plots. Metrics are those of ``run_folder.write_run`` computed by
the same function, so a bag's analysis equals the run's own ``metrics.json``.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import yaml

from l3_bringup.experiments.errors import UsageError
from l3_bringup.experiments.settings import Experiment, load_experiment
from l3_bringup.recording.bags import episode_curves
from l3_bringup.reports import plots
from l3_bringup.reports.metrics import PAPER_TABLE2, format_table2
from l3_bringup.reports.run_folder import experiment_metrics, performance


def bag_settings(path: str | Path) -> dict | None:
    """The experiment settings a bag's ``metadata.yaml`` carries (None if it has none)."""
    path = Path(path)
    meta = (path if path.is_dir() else path.parent) / "metadata.yaml"
    if not meta.is_file():
        return None
    info = yaml.safe_load(meta.read_text()).get("rosbag2_bagfile_information", {})
    text = (info.get("custom_data") or {}).get("l3.settings_yaml")
    return yaml.safe_load(text) if text else None


def analyze(paths: list[Path], out_dir: Path, *, baseline: str | None = None, config: str | None = None) -> dict:
    """Metrics, report and plots of the learners whose episodes the bags hold (a truncated bag:
    the episodes before the cut). ``baseline``: any learner recorded (default the run's; when
    the bags hold none of its episodes, the metrics against a baseline are left out and a
    warning names it)."""
    read = episode_curves(paths)
    for line in read.damage:
        print(f"l3 analyze: warning: {line}; using the messages before it", file=sys.stderr)
    settings = load_experiment(config) if config else bag_settings(paths[0]) or load_experiment("mountain_car")
    exp = Experiment(settings)
    labels = [k for k in exp.labels if k in read.curves]  # the target learners recorded, in the run's order
    if not labels and read.curves:  # (a bag cut before the target stage: the source stage is what it holds)
        labels = sorted(read.curves)
        print(f"l3 analyze: warning: the bags hold no episodes of a target learner ({exp.labels}); analysing "
              f"what they hold: {labels}", file=sys.stderr)  # fmt: skip
    if not labels:
        raise UsageError(f"the bags hold no episodes of a learner of {exp.name!r} ({exp.labels})")
    if baseline is not None and baseline not in read.curves:
        raise UsageError(f"--baseline {baseline!r}: the bags hold no episodes of it; recorded: {sorted(read.curves)}")
    if baseline is not None and baseline not in labels:
        labels.insert(0, baseline)  # (another recorded learner, e.g. the source stage's)
    chosen = baseline or exp.baseline
    if chosen not in labels:
        print(f"l3 analyze: warning: the bags hold no episodes of the baseline {chosen!r}: jumpstart, transfer "
              f"ratio and significance are left out (--baseline picks one of {labels})", file=sys.stderr)  # fmt: skip
        chosen = None
    exp = Experiment({**settings, "baseline": chosen})
    # like with like: every learner over the episodes all of them have (a cut bag ends learners
    # at different episodes); what was cut is said and kept in the run's record
    lengths = {k: read.curves[k].returns.shape[1] for k in labels}
    common = min(lengths.values())
    cut = {k: n for k, n in lengths.items() if n > common}
    if cut:
        short = ", ".join(f"{k} {n}" for k, n in lengths.items() if n == common)
        print(f"l3 analyze: warning: the learners are compared over the {common} episodes all of them have (the "
              f"bags end {short} there; left out: " + ", ".join(f"{k} episodes {common}..{n - 1}" for k, n in
              cut.items()) + ")", file=sys.stderr)  # fmt: skip
    ordered = performance(exp, {k: read.curves[k].returns[:, :common] for k in labels},
                          {k: read.curves[k].steps[:, :common] for k in labels})  # fmt: skip
    metrics = experiment_metrics(exp, ordered)
    doc = {
        **metrics,
        "run": {
            "experiment": read.experiment or exp.name,
            "bags": [str(p) for p in paths],
            "algorithms": list(metrics),
            "baseline": chosen,
            "episodes": {k: list(v.shape) for k, v in ordered.items()},
            "recorded_episodes": lengths,
            "messages": read.counts,
            "damage": read.damage,
        },
    }
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "metrics.json").write_text(json.dumps(doc, indent=1, ensure_ascii=False))
    table = format_table2(metrics, PAPER_TABLE2)
    damage = "".join(f"\n> damaged: {d}\n" for d in read.damage)
    (out_dir / "report.md").write_text(f"# Analysis of {', '.join(map(str, paths))}\n{damage}\n```\n{table}\n```\n")
    window = int(settings.get("metrics", {}).get("smoothing_window", 25))
    plots.learning_curves(ordered, out_dir / "plots" / "learning_curves.png", window=window,
                          title=f"{exp.name}: target learning (from the bag)")  # fmt: skip
    if len(ordered) > 1:
        reference = next((k for k in ordered if k.startswith("L3")), labels[0])
        plots.t_curves(ordered, reference, out_dir / "plots" / "t_test.png")
    doc["run"]["table"] = table
    return doc
