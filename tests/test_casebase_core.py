"""Case-base constructions, retrieval against brute force, storage round trips, errors."""

from __future__ import annotations

import itertools
import re

import numpy as np
import pytest

from l3_casebase.core import CaseBase, CaseStore, build_case_base, export_file, import_file, retrieve
from l3_casebase.core.index import GRID_MAX_CASES, METRICS, NO_GRID, query_many

NAMES = dict(source_domain="mountain_car_2d", state_names=("x", "x_dot"), action_names=("left", "neutral", "right"))


def samples(n, seed=0):
    rng = np.random.default_rng(seed)
    return rng.uniform([-1.2, -0.07], [0.6, 0.07], (n, 2)), rng.normal(size=(n, 3))


def test_argmax_argmin_nonworst_bestq():
    states, values = samples(500 * 1000)
    amax = build_case_base(name="a", construction="argmax", num_cases=500, states=states, values=values, **NAMES)
    assert amax.actions.tolist() == values[:500].argmax(1).tolist()
    np.testing.assert_array_equal(amax.expected_returns, values[:500].max(1))
    amin = build_case_base(name="b", construction="argmin", num_cases=500, states=states, values=values, **NAMES)
    assert amin.actions.tolist() == values[:500].argmin(1).tolist()
    nw = build_case_base(
        name="c", construction="non_worst", num_cases=500, states=states, values=values, seed=3, **NAMES
    )
    rows = [int(np.flatnonzero((states == p).all(1))[0]) for p in nw.problems[:50]]
    assert all(values[r].argmin() != a for r, a in zip(rows, nw.actions, strict=False))
    best = build_case_base(name="d", construction="best_q", num_cases=500, states=states, values=values, **NAMES)
    assert best.expected_returns.min() >= np.sort(values.max(1))[-500]
    code = build_case_base(
        name="e", construction="best_q", num_cases=500, states=states, values=values, best_q_variant="code", **NAMES
    )
    assert code.expected_returns[0] == values[:500].max()


def brute_force(cb, problems, projections, similarity, threshold):
    best = []
    for p in problems:
        scored = []
        for k, cols in enumerate(projections):
            for i in range(len(cb)):
                d = cb.problems[i] - p[cols]
                if similarity == "manhattan":
                    s = np.abs(d).sum()
                elif similarity == "euclidean":
                    s = np.sqrt((d * d).sum())
                else:
                    s = 0.0 if (np.abs(d) > cb.scopes[i]).any() else np.exp(-((d / cb.scopes[i]) ** 2).sum())
                scored.append((s, k, i))
        key = (lambda t: (-t[0], t[1], t[2])) if similarity == "gaussian" else (lambda t: (t[0], t[1], t[2]))
        s, k, i = min(scored, key=key)
        ok = (s >= threshold and s > 0) if similarity == "gaussian" else s <= threshold
        best.append((i, k, s) if ok else (-1, -1, 0.0 if similarity == "gaussian" else np.inf))
    return best


@pytest.mark.parametrize(("similarity", "threshold"), [("manhattan", 0.03), ("euclidean", 0.02), ("gaussian", 0.9)])
def test_retrieval_equals_brute_force(similarity, threshold):
    states, values = samples(60, seed=1)
    cb = build_case_base(
        name="a",
        construction="argmax",
        num_cases=60,
        states=states,
        values=values,
        scopes=np.array([0.3, 0.03]),
        **NAMES,
    )
    rng = np.random.default_rng(2)
    problems = rng.uniform([-1.2, -0.07] * 2, [0.6, 0.07] * 2, (40, 4))
    projections = np.array([[0, 1], [2, 3]])
    got = retrieve(cb, problems, similarity=similarity, threshold=threshold, projections=projections)
    expected = brute_force(cb, problems, projections, similarity, threshold)
    assert got.case_index.tolist() == [i for i, _, _ in expected]
    assert got.projection_index.tolist() == [k for _, k, _ in expected]
    np.testing.assert_allclose(got.score, [s for _, _, s in expected], rtol=1e-12)
    assert 0 < got.found.sum() < len(problems)  # the threshold matters in this sample
    assert got.found.tolist() == [i >= 0 for i, _, _ in expected]
    assert got.action.tolist() == [cb.actions[i] if i >= 0 else -1 for i, _, _ in expected]
    np.testing.assert_array_equal(
        got.expected_return, [cb.expected_returns[i] if i >= 0 else np.nan for i, _, _ in expected]
    )


@pytest.mark.parametrize("similarity", ["manhattan", "euclidean", "gaussian"])
def test_tree_search_equals_brute_force_with_ties_and_per_case_scopes(similarity):
    """Many cases on a coarse lattice (exact ties everywhere), duplicates, varying scopes."""
    rng = np.random.default_rng(7)
    lattice = rng.integers(0, 12, (3000, 2)) * np.array([0.1, 0.01])
    scopes = rng.choice([0.05, 0.1, 0.3], size=(3000, 1)) * np.array([1.0, 0.1])
    cb = CaseBase(
        "t", "mountain_car_2d", ("x", "x_dot"), ("l", "n", "r"), lattice, np.arange(3000) % 3, np.zeros(3000), scopes
    )
    problems = np.vstack(
        [
            rng.integers(0, 12, (150, 4)) * np.array([0.1, 0.01] * 2),
            rng.uniform(-0.2, 1.3, (150, 4)) * np.array([1.0, 0.1] * 2),
        ]
    )
    projections = np.array([[0, 1], [2, 3]])
    threshold = {"manhattan": 0.1, "euclidean": 0.08, "gaussian": 0.97}[similarity]
    got = retrieve(cb, problems, similarity=similarity, threshold=threshold, projections=projections)
    expected = brute_force(cb, problems, projections, similarity, threshold)
    assert got.case_index.tolist() == [i for i, _, _ in expected]
    assert got.projection_index.tolist() == [k for _, k, _ in expected]
    assert 0 < got.found.sum() < len(problems)


@pytest.mark.parametrize("similarity", ["manhattan", "euclidean", "gaussian"])
def test_grid_search_equals_tree_and_brute_force(similarity):
    """A small case base (grid-indexed) with exact ties, duplicates and per-case scopes; problems
    on cell borders, at the cases themselves and outside the grid."""
    rng = np.random.default_rng(11)
    lattice = rng.integers(0, 12, (400, 2)) * np.array([0.1, 0.01])
    scopes = rng.choice([0.05, 0.1, 0.3], size=(400, 1)) * np.array([1.0, 0.1])
    cb = CaseBase(
        "g", "mountain_car_2d", ("x", "x_dot"), ("l", "n", "r"), lattice, np.arange(400) % 3, np.zeros(400), scopes
    )
    grid = cb.grid(similarity)
    assert grid.metric == METRICS[similarity]
    assert len(grid.members) < 0.1 * len(cb) * (len(grid.first) - 1)  # lists hold a few cases, not all
    borders = grid.lo + rng.integers(0, grid.cells, (100, 2)) * grid.side
    problems = np.vstack(
        [
            np.hstack([borders, borders[::-1]]),
            np.hstack([lattice[:100], lattice[100:200]]),
            rng.uniform(-0.5, 1.6, (100, 4)) * np.array([1.0, 0.1] * 2),  # partly outside the grid
        ]
    )
    projections = np.array([[0, 1], [2, 3]])
    threshold = {"manhattan": 0.1, "euclidean": 0.08, "gaussian": 0.97}[similarity]
    got = retrieve(cb, problems, similarity=similarity, threshold=threshold, projections=projections)
    case, cost, proj = (
        np.empty(len(problems), dtype=np.int64),
        np.empty(len(problems)),
        np.empty(len(problems), dtype=np.int64),
    )
    query_many(cb.tree(), NO_GRID, problems, projections, METRICS[similarity],
               threshold, case, cost, proj)  # fmt: skip
    expected = brute_force(cb, problems, projections, similarity, threshold)
    assert got.case_index.tolist() == case.tolist() == [i for i, _, _ in expected]
    assert got.projection_index.tolist() == proj.tolist() == [k for _, k, _ in expected]
    assert 0 < got.found.sum() < len(problems)


def test_large_case_bases_use_the_tree_alone():
    rng = np.random.default_rng(3)
    m = GRID_MAX_CASES + 1
    cb = CaseBase("big", "mountain_car_2d", ("x", "x_dot"), ("l", "n", "r"), rng.uniform(size=(m, 2)),
                  np.zeros(m, dtype=np.int64), np.zeros(m))  # fmt: skip
    assert cb.grid("manhattan").metric == -1


def test_eq11_picks_the_nearer_axis():
    cb = CaseBase("a", problems=[[-0.5, 0.0], [0.3, 0.05]], actions=[0, 2], expected_returns=[-1, -2], **NAMES)
    r = retrieve(cb, np.array([[0.31, 0.05, -0.52, 0.01]]), projections=np.array([[0, 1], [2, 3]]), threshold=0.1)
    assert (r.case_index[0], r.projection_index[0], r.action[0]) == (1, 0, 2)


def test_store_and_files_round_trip(tmp_path):
    states, values = samples(30)
    cb = build_case_base(name="mc", construction="argmax", num_cases=30, states=states, values=values, seed=1, **NAMES)
    store = CaseStore(tmp_path / "cb.sqlite")
    store.save(cb)
    with pytest.raises(FileExistsError, match="already exists"):
        store.save(cb)
    store.close()
    back = CaseStore(tmp_path / "cb.sqlite").load("mc")
    for a, b in itertools.pairwise([cb, back]):
        np.testing.assert_array_equal(a.problems, b.problems)
        assert a.actions.tolist() == b.actions.tolist() and a.metadata == b.metadata
    for fmt in ("csv", "json"):
        path = export_file(cb, tmp_path / f"cb.{fmt}")
        again = import_file(path, action_names=NAMES["action_names"])
        np.testing.assert_array_equal(again.problems, cb.problems)
        np.testing.assert_array_equal(again.expected_returns, cb.expected_returns)
        assert again.actions.tolist() == cb.actions.tolist()


def test_case_usage_is_stored_padded_replaced_and_dropped_with_its_case_base(tmp_path):
    states, values = samples(30)
    cb = build_case_base(name="mc", construction="argmax", num_cases=6, states=states, values=values, seed=1, **NAMES)
    store = CaseStore(tmp_path / "cb.sqlite")
    store.save(cb)
    first = {"uses": [3, 0, 2], "episodes_used": [1, 0, 1], "mean_return_after_use": [-300.5, None, -280.0],
             "credit": [0.25, None, -1.5], "weight": [1.0, None, 0.0]}  # fmt: skip
    store.record_usage("mc", "L3", "exp", first)  # three entries: the learner retrieved cases 0..2 only
    store.record_usage("mc", "L3[adaptive]", "exp", {**first, "uses": [9, 9, 9, 9, 9, 9]})
    store.close()
    store = CaseStore(tmp_path / "cb.sqlite")  # (reopened: the records are on disk)
    got = store.usage("mc", "L3")
    assert [u.label for u in got] == ["L3"] and got[0].experiment == "exp"
    assert got[0].uses.tolist() == [3, 0, 2, 0, 0, 0] and got[0].episodes_used.tolist() == [1, 0, 1, 0, 0, 0]
    np.testing.assert_array_equal(got[0].mean_return_after_use, [-300.5, np.nan, -280.0] + [np.nan] * 3)
    np.testing.assert_array_equal(got[0].weight, [1.0, np.nan, 0.0] + [np.nan] * 3)
    assert [u.label for u in store.usage("mc")] == ["L3", "L3[adaptive]"]
    store.record_usage("mc", "L3", "exp2", {**first, "uses": [1, 1, 1]})  # the same learner again: replaced
    assert [(u.experiment, u.uses[:3].tolist()) for u in store.usage("mc", "L3")] == [("exp2", [1, 1, 1])]
    bad = [
        ({**first, "uses": [1] * 7}, ValueError, "7 entries for 6 cases"),
        ({**first, "uses": [-1, 0, 0]}, ValueError, "non-negative integers"),
        ({**first, "episodes_used": [0.5, 0, 0]}, ValueError, "non-negative integers"),
        ({**first, "weight": [1.5, 0, 0]}, ValueError, "must lie in"),
        ({**first, "credit": [np.inf, 0, 0]}, ValueError, "finite"),
        ({k: v for k, v in first.items() if k != "credit"}, ValueError, "lacks 'credit'"),
    ]
    for usage, error, message in bad:
        with pytest.raises(error, match=message):
            store.record_usage("mc", "L3", "exp", usage)
    assert store.usage("mc", "L3")[0].experiment == "exp2"  # a refused record changed nothing
    with pytest.raises(KeyError, match="no case base 'x'"):
        store.record_usage("x", "L3", "exp", first)
    with pytest.raises(ValueError, match="label"):
        store.record_usage("mc", "", "exp", first)
    store.save(cb, overwrite=True)  # the case base saved again: its records go
    assert store.usage("mc") == []


def test_errors_are_named(tmp_path):
    states, values = samples(10)
    with pytest.raises(ValueError, match="unknown construction"):
        build_case_base(name="a", construction="best", num_cases=5, states=states, values=values, **NAMES)
    with pytest.raises(ValueError, match="needs 5000 samples"):
        build_case_base(name="a", construction="best_q", num_cases=5, states=states, values=values, **NAMES)
    with pytest.raises(ValueError, match="finite"):
        build_case_base(
            name="a",
            construction="argmax",
            num_cases=5,
            states=states,
            values=np.where(values > 1, np.nan, values),
            **NAMES,
        )
    with pytest.raises(KeyError, match="no case base 'x'"):
        CaseStore(":memory:").load("x")
    with pytest.raises(FileNotFoundError, match=r"missing\.csv"):
        import_file(tmp_path / "missing.csv")
    (tmp_path / "bad.csv").write_text("x,x_dot,action,expected_return\n0.1,zz,left,1\n")
    with pytest.raises(ValueError, match="line 2: could not convert string to float: 'zz'"):
        import_file(tmp_path / "bad.csv")
    (tmp_path / "bare.csv").write_text("x,x_dot,action,expected_return\n0.1,0.0,left,1\n")  # no scope columns
    assert import_file(tmp_path / "bare.csv").scopes.tolist() == [[np.inf, np.inf]]
    cb = build_case_base(name="a", construction="argmax", num_cases=5, states=states, values=values, **NAMES)
    with pytest.raises(ValueError, match="give projections"):
        retrieve(cb, np.zeros((1, 4)))


def test_gaussian_index_cuts_only_attributes_with_a_finite_scope():
    """Eq. 14 with tau = inf on two attributes (the humanoid's velocities): those never limit a
    match, so the tree splits and the grid cuts only the finite ones (velocities spread 30x
    wider than the angles must not take the cuts); answers stay the brute-force ones."""
    rng = np.random.default_rng(5)
    problems = np.column_stack([rng.uniform(-np.pi, np.pi, (400, 2)), rng.uniform(-30, 30, (400, 2))])
    cb = CaseBase("h", "acrobot", ("t1", "t2", "d1", "d2"), ("l", "n", "r"), problems, np.arange(400) % 3,
                  np.zeros(400), np.array([0.35, 0.35, np.inf, np.inf]))  # fmt: skip
    tree = cb.tree()
    internal = np.flatnonzero(tree.left >= 0)
    assert len(internal) > 10
    for k in internal:  # a median cut along attribute j leaves the children's boxes apart along j
        left, right = tree.left[k], tree.right[k]
        assert (tree.hi[left, :2] <= tree.lo[right, :2]).any(), f"node {k} was cut along a velocity"
    grid = cb.grid("gaussian")
    assert grid.cells[2:].tolist() == [1, 1] and (grid.cells[:2] > 1).all()
    queries = np.column_stack([rng.uniform(-np.pi, np.pi, (300, 2)), rng.uniform(-40, 40, (300, 2))])
    got = retrieve(cb, queries, similarity="gaussian", threshold=0.5)
    expected = brute_force(cb, queries, np.array([[0, 1, 2, 3]]), "gaussian", 0.5)
    assert got.case_index.tolist() == [i for i, _, _ in expected]
    assert 0 < got.found.sum() < len(queries)


def test_zero_cases_make_or_extend_an_empty_case_base():
    """Issue 16: inserting no cases (scopes of shape (0,)) failed on an array broadcast."""
    empty = CaseBase("e", problems=np.empty((0, 2)), actions=[], expected_returns=[], scopes=np.empty(0), **NAMES)
    assert len(empty) == 0 and empty.scopes.shape == (0, 2)
    grown = empty.extended(np.empty((0, 2)), [], [], np.empty(0)).extended([[0.1, 0.0]], [2], [-3.0], [0.5, 0.01])
    assert len(grown) == 1 and grown.scopes.tolist() == [[0.5, 0.01]]
    assert retrieve(grown, np.array([[0.1, 0.0]]), threshold=0.1).action.tolist() == [2]


def test_a_store_killed_during_saves_keeps_the_old_or_the_new_case_base(tmp_path):
    """Issue 16: a real process saving ever larger case bases is killed -9 at random moments;
    the file then holds an acknowledged case base, or the one being saved, whole."""
    import signal
    import subprocess
    import sys
    import time

    from l3_casebase.core.store import SCHEMA_VERSION

    db = tmp_path / "cb.sqlite"
    writer = (
        "import sys, numpy as np\n"
        "from l3_casebase.core import CaseBase, CaseStore\n"
        f"store = CaseStore({str(db)!r})\n"
        "n = 0\n"
        "while True:\n"
        "    n += 50\n"
        "    p = np.column_stack([np.arange(n) * 1e-3, np.full(n, float(n))])\n"
        "    store.save(CaseBase('cb', 'mountain_car_2d', ('x', 'x_dot'), ('l', 'n', 'r'), p,\n"
        "                        np.arange(n) % 3, -np.arange(n, dtype=float)), overwrite=True)\n"
        "    print(n, flush=True)\n"
    )
    rng = np.random.default_rng(0)
    for _ in range(5):
        proc = subprocess.Popen([sys.executable, "-c", writer], stdout=subprocess.PIPE, text=True)
        acknowledged = int(proc.stdout.readline())  # a first save is on disk
        time.sleep(rng.uniform(0.05, 0.5))
        proc.send_signal(signal.SIGKILL)
        out, _ = proc.communicate()
        acknowledged = max([acknowledged, *map(int, out.split())])
        store = CaseStore(db)
        cb = store.load("cb")
        store.close()
        n = len(cb)
        assert n in (acknowledged, acknowledged + 50), (n, acknowledged)  # the last acknowledged, or the next
        assert (cb.problems[:, 1] == n).all() and cb.actions.tolist() == (np.arange(n) % 3).tolist()
    import sqlite3

    con = sqlite3.connect(db)
    assert con.execute("PRAGMA user_version").fetchone()[0] == SCHEMA_VERSION
    assert con.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    assert con.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
    con.execute(f"PRAGMA user_version = {SCHEMA_VERSION + 1}")
    con.commit()
    con.close()
    with pytest.raises(RuntimeError, match=f"schema {SCHEMA_VERSION + 1}"):
        CaseStore(db)


def test_a_csv_round_trip_keeps_every_action_in_its_order_and_the_description(tmp_path):
    """A case base whose cases use only some of its actions, the first row's action not the
    first name: the CSV file read back (with no names given, as the case-base node imports)
    has the same action names in the same order, the same action indices, source domain and
    construction; an empty case base keeps its names too (JSON always did)."""
    some = CaseBase("some", "mountain_car_2d", ("x", "x_dot"), ("left", "neutral", "right"),
                    problems=[[0.1, 0.0], [0.2, 0.0]], actions=[2, 0], expected_returns=[-1.0, -2.0],
                    construction="argmin")  # fmt: skip
    empty = CaseBase("empty", "acrobot", ("a",), ("torque+", "torque-"), problems=np.zeros((0, 1)),
                     actions=np.zeros(0, dtype=np.int64), expected_returns=np.zeros(0))  # fmt: skip
    for cb in (some, empty):
        for fmt in ("csv", "json"):
            back = import_file(export_file(cb, tmp_path / f"{cb.name}.{fmt}"))
            assert (back.action_names, back.actions.tolist(), back.source_domain, back.construction) == (
                cb.action_names, cb.actions.tolist(), cb.source_domain, cb.construction), fmt  # fmt: skip
    (tmp_path / "odd.csv").write_text('# colour: "red"\nx,action,expected_return\n')
    with pytest.raises(ValueError, match=re.escape("odd.csv line 1: expected '# key: value'")):
        import_file(tmp_path / "odd.csv")
    (tmp_path / "names.csv").write_text('# action_names: "left"\nx,action,expected_return\n')
    with pytest.raises(ValueError, match="action_names must be a list of names"):
        import_file(tmp_path / "names.csv")


def test_import_names_the_line_of_a_malformed_file(tmp_path):
    """Issue 16: import rejects malformed files naming the line that is wrong."""
    head = "x,x_dot,action,expected_return,scope_x,scope_x_dot\n"
    good = "0.1,0.0,left,-3.0,inf,inf\n"
    files = {
        "short.csv": (head + good + "0.2,0.0,left,-3.0\n", "line 3: expected 6 fields, got 4"),
        "nan_text.csv": (head + good + good + "0.3,fast,left,-3.0,inf,inf\n", "line 4: could not convert"),
        "header.csv": ("x,x_dot,action,expected_return,scope_x\n" + good, "line 1: expected 4 or 6 columns"),
        "nonfinite.csv": (head + "0.1,nan,left,-3.0,inf,inf\n", "must be finite"),
        "broken.json": ('{"name": "j",\n "cases": [}\n', "line 2: not JSON"),
        "fields.json": ('{"name": "j", "cases": []}', "missing or malformed 'source_domain'"),
    }
    for name, (text, needle) in files.items():
        (tmp_path / name).write_text(text)
        with pytest.raises(ValueError, match=re.escape(needle)):
            import_file(tmp_path / name)
    (tmp_path / "binary.csv").write_bytes(b"x,action\n\xff\xfe\x00")
    with pytest.raises(ValueError, match="not a case-base CSV file"):
        import_file(tmp_path / "binary.csv")
    unknown = tmp_path / "unknown.csv"
    unknown.write_text(head + good + "0.2,0.0,up,-1.0,inf,inf\n")
    with pytest.raises(ValueError, match=re.escape("line 3: unknown action 'up'")):
        import_file(unknown, action_names=("left", "neutral", "right"))
    assert len(import_file(unknown)) == 2  # the file's own action names


@pytest.mark.parametrize("construction", ["argmax", "non_worst", "best_q", "argmin"])
def test_a_sample_whose_actions_all_tie_is_never_a_case(construction):
    """construction docstring: a state with Q equal for every action (never visited) has no
    best or worst action. Before this rule argmax named action 0 its best and argmin and
    non_worst named action 0 its worst at such states."""
    from l3_casebase.core import build_case_base
    from l3_casebase.core.construction import required_samples

    rng = np.random.default_rng(3)
    need = required_samples(construction, 20, "code")
    m = 3 * need
    states = rng.uniform(-1, 1, (m, 2))
    values = rng.normal(size=(m, 3))
    tied = rng.random(m) < 0.6
    values[tied] = 0.0  # unvisited: every action 0
    cb = build_case_base(name="t", construction=construction, num_cases=20, states=states, values=values,
                         source_domain="d", state_names=("a", "b"), action_names=("x", "y", "z"), seed=1,
                         best_q_variant="code")  # fmt: skip
    informative = {tuple(s) for s in states[~tied]}
    assert all(tuple(p) in informative for p in cb.problems)
    assert cb.metadata["tied_samples_skipped"] == int(tied.sum())
    values[:] = 0.0
    with pytest.raises(ValueError, match=r"do not all tie|kept 0"):
        build_case_base(name="t", construction=construction, num_cases=20, states=states, values=values,
                        source_domain="d", state_names=("a", "b"), action_names=("x", "y", "z"), seed=1,
                        best_q_variant="code")  # fmt: skip


def test_the_sampler_draws_on_past_tied_states_from_one_stream():
    from l3_agent.core.job import MAX_SAMPLE_DRAWS, informative_samples

    low, high = np.array([0.0, 0.0]), np.array([1.0, 1.0])

    def values_of(states):  # visited only where x < 0.3: elsewhere every action 0
        return np.where(states[:, :1] < 0.3, states[:, :1] + np.array([[0.0, 1.0]]), 0.0)

    states, values, drawn = informative_samples(low, high, 50, 7, values_of)
    assert len(states) == 50 and (states[:, 0] < 0.3).all() and drawn % 50 == 0 and drawn > 50
    stream = np.random.default_rng(7).uniform(low, high, (drawn, 2))  # the same draws as one uniform stream
    np.testing.assert_array_equal(states, stream[stream[:, 0] < 0.3][:50])
    np.testing.assert_array_equal(values, values_of(states))
    with pytest.raises(ValueError, match=f"only 0 of {MAX_SAMPLE_DRAWS * 5} sampled states"):
        informative_samples(low, high, 5, 7, lambda s: np.zeros((len(s), 3)))
