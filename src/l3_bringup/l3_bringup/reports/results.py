"""Committed results: a run folder's figures kept in the repository, and the docs that quote them.

``export(run_dir, out)`` writes ``out`` (``docs/results/<name>/``)::

    run.json      the command, the commit (and whether the tree was clean), when it finished,
                  the wall time, the machine and the library versions
    metrics.json  the run's metrics, as the run wrote them
    config.yaml   the resolved settings
    curves.csv    per episode, per learner: mean and std over its trials of the curve the
                  metrics are computed on (return, or goals per episode for Experiment 2),
                  and the trial count
    *.md          the run's own tables (fig8.md, trust.md, ...)
    plots/*.png   the run's plots

``tables(out)`` is the markdown a page quotes from such a folder: a provenance line (date,
commit, command, wall time, machine) and the tables of its metrics. A page quotes a folder
between ``<!-- results: docs/results/<name> -->`` and ``<!-- /results -->``; ``sync`` rewrites
every such block from its folder and ``stale`` lists the blocks that differ from it (a test
holds README.md and docs/ to their folders).
"""

from __future__ import annotations

import csv
import json
import re
import shutil
from pathlib import Path

import numpy as np

from l3_bringup.experiments.errors import UsageError
from l3_bringup.provenance import machine

BLOCK = re.compile(r"(<!-- results: (?P<path>[^ ]+) -->\n)(?P<body>.*?)(<!-- /results -->)", re.S)


def export(run_dir: Path, out: Path, *, command: str | None = None, wall_s: float | None = None,
           allow_dirty: bool = False) -> Path:  # fmt: skip
    """Copy ``run_dir``'s figures into ``out`` (see the module docstring). ``command`` and
    ``wall_s`` stand in for a run whose ``metrics.json`` does not record them."""
    run_dir, out = Path(run_dir), Path(out)
    doc = json.loads((run_dir / "metrics.json").read_text())
    run = doc.get("run", {})
    if run.get("git_dirty") and not allow_dirty:
        raise UsageError(f"{run_dir} ran on uncommitted changes of {run.get('git_commit')}: its figures cannot be "
                         "traced to a commit (allow_dirty to export it anyway)")  # fmt: skip
    command = command or run.get("command")
    if not command:
        raise UsageError(f"{run_dir}/metrics.json records no command: give the command that made it")
    out.mkdir(parents=True, exist_ok=True)
    record = {
        "command": command,
        "git_commit": run.get("git_commit", "unknown"),
        "git_dirty": run.get("git_dirty"),
        "finished_utc": run.get("finished_utc") or _finished(run_dir),
        "wall_s": wall_s if wall_s is not None else run.get("wall_s"),
        "machine": run.get("machine") or machine(),
        "versions": run.get("versions", {}),
        "run_folder": run_dir.name,
    }
    (out / "run.json").write_text(json.dumps(record, indent=1, ensure_ascii=False) + "\n")
    for name in ("metrics.json", "config.yaml", *(p.name for p in sorted(run_dir.glob("*.md")))):
        if (run_dir / name).is_file():
            shutil.copyfile(run_dir / name, out / name)
    if (run_dir / "plots").is_dir():
        shutil.copytree(run_dir / "plots", out / "plots", dirs_exist_ok=True)
    if (run_dir / "curves.npz").is_file():
        write_curves_csv(run_dir / "curves.npz", doc, out / "curves.csv")
    return out


def _finished(run_dir: Path) -> str:
    """A run folder's finishing time from its metrics file's modification time (UTC)."""
    import time

    return time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime((run_dir / "metrics.json").stat().st_mtime))


def write_curves_csv(npz: Path, doc: dict, path: Path) -> Path:
    """Per episode and learner, mean and std over trials of the metrics' curve (see above)."""
    labels = doc["run"]["algorithms"]
    curve = doc[labels[0]].get("curve", "return")
    prefix = "target" if curve == "return" else curve
    with np.load(npz) as data:
        curves = {label: data[f"{prefix}/{label}"] for label in labels}
    episodes = max(c.shape[1] for c in curves.values())
    with path.open("w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(["episode", *(f"{label} {k}" for label in labels for k in ("mean", "std", "trials"))])
        for e in range(episodes):
            row = [e]
            for c in curves.values():
                row += [f"{c[:, e].mean():.6g}", f"{c[:, e].std():.6g}", c.shape[0]] if e < c.shape[1] else ["", "", ""]
            writer.writerow(row)
    return path


def _pm(value, std=None, digits=0, scale=1.0) -> str:
    if value is None:
        return "–"
    text = f"{value / scale:.{digits}f}"
    return text if std is None else f"{text} ± {std / scale:.{digits}f}"


def provenance_line(out: Path, shown: str | None = None) -> str:
    """Date, commit, command, wall time and machine of the results folder ``out`` (named as
    ``shown``, the path a page quotes, relative to the repository)."""
    r = json.loads((Path(out) / "run.json").read_text())
    wall = r.get("wall_s")
    spent = "" if wall is None else f", {wall / 60:.0f} min" if wall >= 120 else f", {wall:.0f} s"
    m = r.get("machine") or {}
    where = f"{m.get('cores', '?')} cores ({m.get('cpu', '?')})"
    dirty = " (uncommitted changes)" if r.get("git_dirty") else ""
    return (f"Measured {r['finished_utc'][:10]} at commit `{r['git_commit'][:8]}`{dirty}: `{r['command']}`{spent} "
            f"on {where}; files: `{shown or Path(out).name}/`.")  # fmt: skip


def tables(out: Path, shown: str | None = None) -> str:
    """The markdown a page quotes from the results folder ``out`` (``shown``: its path as the
    page names it)."""
    out = Path(out)
    doc = json.loads((out / "metrics.json").read_text())
    parts = [provenance_line(out, shown), ""]
    if "table_md" in doc:  # a run that writes its own table (l3 reproduce pairing, bench/humanoid_hold.py)
        parts.append((out / doc["table_md"]).read_text().strip())
    elif any(k.startswith("reproduces_") for k in doc):
        parts.append(_mapping_table(doc))
    else:
        parts.append(_learner_table(doc))
        if doc.get("comparisons"):
            parts += ["", _comparison_table(doc)]
    return "\n".join(parts) + "\n"


def _learner_table(doc: dict) -> str:
    labels = doc["run"]["algorithms"]
    goals = doc[labels[0]].get("curve") == "goals"
    thresholds = list(doc[labels[0]]["time_to_threshold"])
    if goals:
        baseline = doc["run"].get("baseline") or "the baseline"
        head = ["learner", "trials", "first-episode goals", f"jumpstart (over {baseline}'s first episode)",
                "last-window goals", "total goals", "transfer ratio"]  # fmt: skip
    else:
        head = [
            "learner",
            "jumpstart",
            "asymptote",
            "total (×10³)",
            "transfer ratio",
            f"time to threshold {' / '.join(thresholds)}",
            "significant until",
            "asymptote vs baseline",
        ]
    rows = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for label in labels:
        m = doc[label]
        if goals:
            cells = [
                str(m["trials"]),
                _pm(m.get("first_episode"), digits=1),
                _pm(m["jumpstart"], digits=1),
                _pm(m["asymptotic_performance"], m["asymptotic_performance_std"], 1),
                _pm(m["total_reward"]),
                _pm(m["transfer_ratio"], digits=2),
            ]
        else:
            tot = " / ".join("–" if t is None else str(t) for t in m["time_to_threshold"].values())
            vs = m.get("asymptote_vs_baseline")
            versus = "" if vs is None else f"{'worse' if vs['worse'] else 'not worse'} (p = {vs['p']:.2g})"
            cells = [
                _pm(m["jumpstart"], m["jumpstart_std"]),
                _pm(m["asymptotic_performance"], m["asymptotic_performance_std"]),
                _pm(m["total_reward"], scale=1000.0),
                _pm(m["transfer_ratio"], digits=2),
                tot,
                _pm(m.get("significant_until_episode")),
                versus,
            ]
        rows.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(rows)


def _comparison_table(doc: dict) -> str:
    rows = ["| learner | against | differs at 99 % until episode | ahead / behind in (significant episodes) | "
            "paper |", "|---|---|---|---|---|"]  # fmt: skip
    for c in doc["comparisons"]:
        until = "none" if c["until"] is None else str(c["until"])
        rows.append(f"| {c['learner']} | {c['against']} | {until} | {c['ahead']} / {c['behind']} | "
                    f"{'–' if c['paper_until'] is None else c['paper_until']} |")  # fmt: skip
    return "\n".join(rows)


def _mapping_table(doc: dict) -> str:
    name = next(k for k in doc if k.startswith("reproduces_")).removeprefix("reproduces_")
    paper = doc[f"paper_{name}"]
    per_seed = doc["mapping"]
    rows = [f"{name.capitalize()} reproduced for **{doc[f'reproduces_{name}']} of {doc['seeds']} seeds** "
            f"({doc['mapping_time_s']['mean']:.2f} s per mapping).", "",
            "| target action | paper's source action | seeds giving it |", "|---|---|---|"]  # fmt: skip
    for target, source in paper.items():
        hits = sum(t[target] == source for t in per_seed.values())
        rows.append(f"| {target} | {source} | {hits} of {len(per_seed)} |")
    return "\n".join(rows)


def quoted_blocks(page: Path) -> list[re.Match]:
    """The results blocks of a page (``m["path"]``: the folder, ``m["body"]``: what it says)."""
    return list(BLOCK.finditer(page.read_text()))


def _committed(folder: Path) -> bool:
    return (folder / "run.json").is_file() and (folder / "metrics.json").is_file()


def stale(pages: list[Path], root: Path) -> list[str]:
    """``page: folder`` for every quoted block that differs from what its folder gives now
    (``(no such results)`` where the folder is not there)."""
    out = []
    for page in pages:
        for m in quoted_blocks(page):
            folder = root / m["path"]
            if not _committed(folder):
                out.append(f"{page}: {m['path']} (no such results)")
            elif m["body"] != tables(folder, m["path"]):
                out.append(f"{page}: {m['path']}")
    return out


def sync(pages: list[Path], root: Path) -> list[str]:
    """Rewrite every quoted block of ``pages`` from its folder (a block whose folder is not
    there stays as it is); the pages rewritten."""
    changed = []
    for page in pages:
        text = page.read_text()

        def body(m: re.Match) -> str:
            folder = root / m["path"]
            return m.group(1) + (tables(folder, m["path"]) if _committed(folder) else m["body"]) + m.group(4)

        new = BLOCK.sub(body, text)
        if new != text:
            page.write_text(new)
            changed.append(str(page))
    return changed
