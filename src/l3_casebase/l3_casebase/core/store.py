"""Case-base persistence: SQLite (several named case bases in one file) and CSV/JSON files.

Writes are transactions: a failed save leaves the previous case base intact, and a process
killed during a save (``kill -9`` included) leaves the old or the new case base, never a part
of one. A file store runs in SQLite's write-ahead-log mode (readers never block the writer)
with ``synchronous = FULL`` (an acknowledged save is on disk) and records its schema version
in ``PRAGMA user_version`` (``SCHEMA_VERSION``); a file written by a newer schema is refused.
"""

from __future__ import annotations

import csv
import json
import sqlite3
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from l3_casebase.core.case_base import CaseBase
from l3_common.limits import MAX_IMPORT_BYTES

_SCHEMA = """
CREATE TABLE IF NOT EXISTS case_bases (
    name TEXT PRIMARY KEY,
    source_domain TEXT NOT NULL,
    construction TEXT NOT NULL,
    state_names TEXT NOT NULL,
    action_names TEXT NOT NULL,
    created TEXT NOT NULL,
    metadata TEXT NOT NULL
);
CREATE TABLE IF NOT EXISTS cases (
    case_base TEXT NOT NULL REFERENCES case_bases(name) ON DELETE CASCADE,
    idx INTEGER NOT NULL,
    problem TEXT NOT NULL,
    action INTEGER NOT NULL,
    expected_return REAL NOT NULL,
    scope TEXT NOT NULL,
    PRIMARY KEY (case_base, idx)
);
CREATE TABLE IF NOT EXISTS case_usage (
    case_base TEXT NOT NULL REFERENCES case_bases(name) ON DELETE CASCADE,
    label TEXT NOT NULL,
    experiment TEXT NOT NULL,
    statistics TEXT NOT NULL,
    recorded TEXT NOT NULL,
    PRIMARY KEY (case_base, label)
);
"""
FILE_FORMATS = ("csv", "json")
SCHEMA_VERSION = 2  # 2: case_usage (a version-1 file gains the empty table when opened)
USAGE_COUNTS = ("uses", "episodes_used")  # per case, non-negative integers
USAGE_VALUES = ("mean_return_after_use", "credit", "weight")  # per case, NaN where undefined


@dataclass(frozen=True)
class CaseUsage:
    """How one learner used a case base (l3_agent's ``CaseStatistics``), one entry per case."""

    label: str
    experiment: str
    recorded: str
    uses: np.ndarray
    episodes_used: np.ndarray
    mean_return_after_use: np.ndarray
    credit: np.ndarray
    weight: np.ndarray


def checked_usage(usage: dict, num_cases: int) -> dict[str, np.ndarray]:
    """``usage``'s five per-case arrays, padded to ``num_cases`` (a learner's arrays may stop at
    the last case it retrieved: 0 uses, NaN values beyond), or ValueError naming the problem."""
    out = {}
    for key in USAGE_COUNTS + USAGE_VALUES:
        if key not in usage:
            raise ValueError(f"case usage lacks {key!r}")
        values = np.asarray([np.nan if v is None else v for v in usage[key]], dtype=np.float64)
        if values.ndim != 1 or len(values) > num_cases:
            raise ValueError(f"case usage {key!r}: {values.size} entries for {num_cases} cases")
        if key in USAGE_COUNTS:
            if not (np.isfinite(values).all() and (values >= 0).all() and (values == np.round(values)).all()):
                raise ValueError(f"case usage {key!r} must hold non-negative integers")
            out[key] = np.concatenate([values, np.zeros(num_cases - len(values))]).astype(np.int64)
        else:
            if np.isinf(values).any():
                raise ValueError(f"case usage {key!r} must be finite (NaN where undefined)")
            if key == "weight" and ((values[~np.isnan(values)] < 0) | (values[~np.isnan(values)] > 1)).any():
                raise ValueError("case usage 'weight' must lie in [0, 1]")
            out[key] = np.concatenate([values, np.full(num_cases - len(values), np.nan)])
    return out


def _now() -> str:
    return datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ")


def _scope_json(row: np.ndarray) -> str:
    return json.dumps([None if not np.isfinite(v) else float(v) for v in row])


def _scope_from(values: list) -> list[float]:
    return [np.inf if v is None else float(v) for v in values]


class CaseStore:
    """Named case bases in one SQLite file (``:memory:`` for a throwaway store)."""

    def __init__(self, path: str | Path):
        self.path = str(path)
        if self.path != ":memory:":
            Path(self.path).parent.mkdir(parents=True, exist_ok=True)
        self._db = sqlite3.connect(self.path, check_same_thread=False)
        version = self._db.execute("PRAGMA user_version").fetchone()[0]
        if version > SCHEMA_VERSION:
            self._db.close()
            raise RuntimeError(f"{self.path} has case-base schema {version}; this version reads up to {SCHEMA_VERSION}")
        if self.path != ":memory:":
            self._db.execute("PRAGMA journal_mode = WAL")
            self._db.execute("PRAGMA synchronous = FULL")
        self._db.execute("PRAGMA foreign_keys = ON")
        self._db.executescript(_SCHEMA)
        self._db.execute(f"PRAGMA user_version = {SCHEMA_VERSION}")  # (version 0: the same tables, unversioned)

    def close(self) -> None:
        self._db.close()

    def names(self) -> list[str]:
        return [r[0] for r in self._db.execute("SELECT name FROM case_bases ORDER BY name")]

    def save(self, case_base: CaseBase, *, overwrite: bool = False) -> CaseBase:
        created = case_base.created or _now()
        with self._db:
            exists = self._db.execute("SELECT 1 FROM case_bases WHERE name = ?", (case_base.name,)).fetchone()
            if exists and not overwrite:
                raise FileExistsError(f"case base {case_base.name!r} already exists in {self.path}")
            self._db.execute("DELETE FROM case_bases WHERE name = ?", (case_base.name,))
            self._db.execute(
                "INSERT INTO case_bases VALUES (?, ?, ?, ?, ?, ?, ?)",
                (
                    case_base.name,
                    case_base.source_domain,
                    case_base.construction,
                    json.dumps(list(case_base.state_names)),
                    json.dumps(list(case_base.action_names)),
                    created,
                    json.dumps(case_base.metadata),
                ),
            )
            self._db.executemany(
                "INSERT INTO cases VALUES (?, ?, ?, ?, ?, ?)",
                [
                    (
                        case_base.name,
                        i,
                        json.dumps(case_base.problems[i].tolist()),
                        int(case_base.actions[i]),
                        float(case_base.expected_returns[i]),
                        _scope_json(case_base.scopes[i]),
                    )
                    for i in range(len(case_base))
                ],
            )
        case_base.created = created
        return case_base

    def load(self, name: str) -> CaseBase:
        head = self._db.execute(
            "SELECT source_domain, construction, state_names, action_names, created, metadata "
            "FROM case_bases WHERE name = ?",
            (name,),
        ).fetchone()
        if head is None:
            raise KeyError(f"no case base {name!r} in {self.path}; stored: {self.names()}")
        rows = self._db.execute(
            "SELECT problem, action, expected_return, scope FROM cases WHERE case_base = ? ORDER BY idx", (name,)
        ).fetchall()
        state_names = tuple(json.loads(head[2]))
        d = len(state_names)
        return CaseBase(
            name=name,
            source_domain=head[0],
            construction=head[1],
            state_names=state_names,
            action_names=tuple(json.loads(head[3])),
            created=head[4],
            metadata=json.loads(head[5]),
            problems=np.array([json.loads(r[0]) for r in rows]).reshape(-1, d),
            actions=np.array([r[1] for r in rows], dtype=np.int64),
            expected_returns=np.array([r[2] for r in rows]),
            scopes=np.array([_scope_from(json.loads(r[3])) for r in rows]).reshape(-1, d),
        )

    def record_usage(self, name: str, label: str, experiment: str, usage: dict) -> CaseUsage:
        """Store how learner ``label`` used case base ``name`` (``checked_usage``), replacing its
        earlier record; saving the case base again drops its records (its cases changed)."""
        if not label:
            raise ValueError("case usage needs the learner's label")
        if name not in self.names():
            raise KeyError(f"no case base {name!r} in {self.path}; stored: {self.names()}")
        count = self._db.execute("SELECT COUNT(*) FROM cases WHERE case_base = ?", (name,)).fetchone()[0]
        arrays = checked_usage(usage, count)
        recorded = _now()
        text = json.dumps({k: [None if np.isnan(v) else float(v) for v in a] if a.dtype.kind == "f" else a.tolist()
                           for k, a in arrays.items()})  # fmt: skip
        with self._db:
            self._db.execute("INSERT OR REPLACE INTO case_usage VALUES (?, ?, ?, ?, ?)",
                             (name, label, experiment, text, recorded))  # fmt: skip
        return CaseUsage(label, experiment, recorded, **arrays)

    def usage(self, name: str, label: str = "") -> list[CaseUsage]:
        """The usage records of case base ``name`` (only ``label``'s when given), by label."""
        if name not in self.names():
            raise KeyError(f"no case base {name!r} in {self.path}; stored: {self.names()}")
        rows = self._db.execute(
            "SELECT label, experiment, recorded, statistics FROM case_usage WHERE case_base = ? AND "
            "(? = '' OR label = ?) ORDER BY label",
            (name, label, label),
        ).fetchall()
        out = []
        for lab, experiment, recorded, text in rows:
            data = json.loads(text)
            arrays = {k: np.asarray(data[k], dtype=np.int64) for k in USAGE_COUNTS}
            arrays.update({k: np.array([np.nan if v is None else v for v in data[k]], dtype=np.float64)
                           for k in USAGE_VALUES})  # fmt: skip
            out.append(CaseUsage(lab, experiment, recorded, **arrays))
        return out

    def delete(self, name: str) -> None:
        with self._db:
            self._db.execute("DELETE FROM case_bases WHERE name = ?", (name,))


def _format(path: Path, file_format: str) -> str:
    fmt = file_format or path.suffix.lstrip(".").lower()
    if fmt not in FILE_FORMATS:
        raise ValueError(f"unknown case file format {fmt!r} for {path}; expected one of {FILE_FORMATS}")
    return fmt


def export_file(case_base: CaseBase, path: str | Path, file_format: str = "", *, overwrite: bool = False) -> Path:
    """Write ``case_base`` as CSV (``# key: JSON value`` lines for what rows cannot hold, the
    source domain, construction and action names, then one row per case) or JSON (description
    + cases)."""
    path = Path(path)
    fmt = _format(path, file_format)
    if path.exists() and not overwrite:
        raise FileExistsError(f"{path} exists; pass overwrite to replace it")
    path.parent.mkdir(parents=True, exist_ok=True)
    if fmt == "json":
        doc = {
            "name": case_base.name,
            "source_domain": case_base.source_domain,
            "construction": case_base.construction,
            "state_names": list(case_base.state_names),
            "action_names": list(case_base.action_names),
            "created": case_base.created,
            "metadata": case_base.metadata,
            "cases": [
                {
                    "problem": case_base.problems[i].tolist(),
                    "action": int(case_base.actions[i]),
                    "action_name": case_base.action_names[case_base.actions[i]],
                    "expected_return": float(case_base.expected_returns[i]),
                    "scope": json.loads(_scope_json(case_base.scopes[i])),
                }
                for i in range(len(case_base))
            ],
        }
        path.write_text(json.dumps(doc, indent=1))
        return path
    with path.open("w", newline="") as fh:
        description = {"source_domain": case_base.source_domain, "construction": case_base.construction,
                       "action_names": list(case_base.action_names)}  # fmt: skip
        for key in CSV_DESCRIPTION:  # what the rows cannot say: every action in its index order, ...
            fh.write(f"# {key}: {json.dumps(description[key])}\n")
        w = csv.writer(fh)
        w.writerow(
            [*case_base.state_names, "action", "expected_return", *(f"scope_{n}" for n in case_base.state_names)]
        )
        for i in range(len(case_base)):
            w.writerow(
                [
                    *map(repr, case_base.problems[i].tolist()),
                    case_base.action_names[case_base.actions[i]],
                    repr(float(case_base.expected_returns[i])),
                    *map(repr, case_base.scopes[i].tolist()),
                ]
            )
    return path


CSV_DESCRIPTION = ("source_domain", "construction", "action_names")  # a CSV file's "# key: JSON" lines


def _csv_description(path: Path, lines: list[str]) -> tuple[dict, int]:
    """The ``# key: JSON value`` lines that open a case-base CSV file (``CSV_DESCRIPTION``; a
    file without them, as older exports and hand-written files are, has none), and how many."""
    out, count = {}, 0
    for count, text in enumerate(lines):
        if not text.startswith("#"):
            break
        key, sep, value = text[1:].partition(":")
        key = key.strip()
        if not sep or key not in CSV_DESCRIPTION:
            raise ValueError(f"{path} line {count + 1}: expected '# key: value', key one of {list(CSV_DESCRIPTION)}")
        try:
            out[key] = json.loads(value)
        except json.JSONDecodeError as exc:
            raise ValueError(f"{path} line {count + 1}: {key}'s value is not JSON: {exc.msg}") from exc
    else:
        count = len(lines)
    names = out.get("action_names", [])
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
        raise ValueError(f"{path}: action_names must be a list of names")
    for key in ("source_domain", "construction"):
        if not isinstance(out.get(key, ""), str):
            raise ValueError(f"{path}: {key} must be a name")
    return out, count


def import_file(
    path: str | Path,
    file_format: str = "",
    *,
    name: str = "",
    source_domain: str = "",
    action_names: tuple[str, ...] = (),
) -> CaseBase:
    """Read a case base written by ``export_file``: a regular file of at most
    ``MAX_IMPORT_BYTES``. A CSV file's opening ``# key: value`` lines give its source domain,
    construction and every action name in index order; without them (a hand-written file) the
    actions are the names its rows use, in their first order, unless ``action_names`` gives them."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"case file {path} does not exist")
    if not path.is_file():
        raise ValueError(f"{path} is not a regular file")
    if path.stat().st_size > MAX_IMPORT_BYTES:
        raise ValueError(f"{path} is larger than the import limit of {MAX_IMPORT_BYTES} bytes")
    fmt = _format(path, file_format)
    if fmt == "json":
        try:
            doc = json.loads(path.read_text())
            cases = doc["cases"]
            return CaseBase(
                name=name or doc["name"],
                source_domain=source_domain or doc["source_domain"],
                state_names=tuple(doc["state_names"]),
                action_names=tuple(doc["action_names"]),
                problems=[c["problem"] for c in cases],
                actions=[c["action"] for c in cases],
                expected_returns=[c["expected_return"] for c in cases],
                scopes=[_scope_from(c["scope"]) for c in cases] if cases else None,
                construction=doc.get("construction", "manual"),
                metadata=doc.get("metadata", {}),
                created=doc.get("created", ""),
            )
        except json.JSONDecodeError as exc:
            raise ValueError(f"{path} line {exc.lineno}: not JSON: {exc.msg}") from exc
        except (KeyError, TypeError, IndexError, UnicodeDecodeError, RecursionError) as exc:
            raise ValueError(f"{path} is not a case-base JSON file: missing or malformed {exc}") from exc
    try:
        lines = path.read_text(encoding="utf-8").splitlines(keepends=True)
        described, skip = _csv_description(path, lines)
        rows = list(csv.reader(lines[skip:]))
    except (csv.Error, UnicodeDecodeError) as exc:
        raise ValueError(f"{path} is not a case-base CSV file: {exc}") from exc
    if not rows or "action" not in rows[0]:
        raise ValueError(f"{path} is not a case-base CSV file (no 'action' column)")
    header = rows[0]
    a = header.index("action")
    state_names = tuple(header[:a])
    width = len(header)  # problem, action, expected return, and one scope per attribute or none
    if width not in (a + 2, 2 * a + 2):
        raise ValueError(f"{path} line 1: expected {a + 2} or {2 * a + 2} columns for {a} state variables "
                         f"(with the scopes), got {width}")  # fmt: skip
    named = described.get("action_names")
    names = tuple(action_names) or (
        tuple(named) if named else tuple(dict.fromkeys(r[a] for r in rows[1:] if len(r) > a))
    )
    problems, actions, returns, scopes = [], [], [], []
    for line, r in enumerate(rows[1:], start=2 + skip):
        if len(r) != width:
            raise ValueError(f"{path} line {line}: expected {width} fields, got {len(r)}")
        if r[a] not in names:
            raise ValueError(f"{path} line {line}: unknown action {r[a]!r}; expected one of {list(names)}")
        try:
            values = [float(v) for v in (*r[:a], r[a + 1], *r[a + 2 :])]
        except ValueError as exc:
            raise ValueError(f"{path} line {line}: {exc}") from exc
        problems.append(values[:a])
        actions.append(names.index(r[a]))
        returns.append(values[a])
        scopes.append(values[a + 1 :] or [np.inf] * a)
    try:
        return CaseBase(
            name=name or path.stem,
            source_domain=source_domain or described.get("source_domain", ""),
            state_names=state_names,
            action_names=names,
            problems=problems,
            actions=actions,
            expected_returns=returns,
            scopes=scopes if scopes else None,
            construction=described.get("construction", "manual"),
        )
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from exc
