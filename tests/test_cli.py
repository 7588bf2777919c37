"""The `l3` command line: setting overrides."""

from __future__ import annotations

import pytest

from l3_bringup.cli import main
from l3_bringup.experiments.settings import command_line_overrides, load_experiment


def test_set_overrides_any_dotted_setting_with_a_yaml_value():
    over = command_line_overrides(sets=["mapping.parallel=1", "target.schedule.xi_decay=0.9999", "source.case_trial=0"])
    assert over == {
        "mapping": {"parallel": 1},
        "target": {"schedule": {"xi_decay": 0.9999}},
        "source": {"case_trial": 0},
    }
    settings = load_experiment("mountain_car", over)
    assert settings["mapping"]["parallel"] == 1 and settings["mapping"]["iterations"] == 500_000
    assert settings["target"]["schedule"]["xi_decay"] == 0.9999 and settings["target"]["schedule"]["eta"] == 1.0


@pytest.mark.parametrize("bad", ["mapping.parallel", "=1"])
def test_set_without_a_key_and_value_is_refused(bad, capsys):
    with pytest.raises(ValueError, match="KEY=VALUE"):
        command_line_overrides(sets=[bad])
    assert main(["run", "demo", "--set", bad]) == 2  # one line on stderr, no traceback
    err = capsys.readouterr().err
    assert err.startswith("l3: error: --set takes KEY=VALUE") and err.count("\n") == 1


def test_a_recorder_that_never_matches_the_graph_is_one_line_naming_the_topics(monkeypatch, capsys):
    """`l3 record --wait-for` (as `l3 demo` starts it) waits for its recorder to match every
    topic before it says it is recording; when it does not (a busy machine, a node that publishes
    nothing) the command ends with one line on stderr naming the unmatched topics, exit 1, no
    traceback."""
    from types import SimpleNamespace

    from l3_bringup.commands import demo
    from l3_bringup.recording import record
    from l3_common.service import PeerUnavailable

    matched = SimpleNamespace(get_publisher_count=lambda: 1)
    unmatched = SimpleNamespace(get_publisher_count=lambda: 0)
    wanted = [f"/ns/{t}" for t in demo.RECORDED_TOPICS]
    topics = {t: matched for t in wanted}
    topics["/ns/agent/status"] = unmatched
    del topics["/ns/source/state"]
    recorder = SimpleNamespace(subscriptions_by_topic=topics)
    with pytest.raises(PeerUnavailable, match=r"\['/ns/agent/status', '/ns/source/state'\] within 0 s"):
        record._matched(recorder, wanted, 0.2)
    topics["/ns/agent/status"], topics["/ns/source/state"] = matched, matched
    record._matched(recorder, wanted, 0.2)  # all matched: returns

    def stuck(*args, **kwargs):
        record._matched(SimpleNamespace(subscriptions_by_topic={}), wanted, 0.1)

    monkeypatch.setattr(demo, "demo", stuck)
    assert main(["demo"]) == 1
    err = capsys.readouterr().err
    assert err.startswith("l3: UNAVAILABLE: the recorder did not match [") and err.count("\n") == 1


def test_reproduce_writes_into_the_runs_dir_it_is_given(tmp_path, monkeypatch):
    """``--runs-dir`` is in ``l3 reproduce``'s usage: its run folder goes there, never ./runs."""
    pytest.importorskip("pybullet")
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "elsewhere"
    assert main(["reproduce", "table5", "--seeds", "1", "--set", "mapping.iterations=500", "--runs-dir", str(out)]) == 0
    (made,) = out.iterdir()
    assert made.name.endswith("humanoid-table5") and (made / "metrics.json").is_file()
    assert not (tmp_path / "runs").exists()


def test_a_first_run_says_it_is_compiling(tmp_path, monkeypatch, capsys):
    """A cold numba cache makes the first episodes wait minutes with the bars at 0: the first
    progress bar says so; once a kernel is cached (an .nbi index file), nothing is printed; a
    run refused for its settings compiles nothing and says nothing about it."""
    from l3_bringup import progress
    from l3_bringup.progress import EpisodeProgress, cold_cache_notice

    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "cold"))
    monkeypatch.setattr(progress, "_TOLD", [])
    assert main(["run", "--config", "demo", "--set", "trails=3", "--runs-dir", str(tmp_path / "runs")]) == 2
    assert "compiling" not in capsys.readouterr().err
    with EpisodeProgress("a", 2), EpisodeProgress("b", 2):
        pass
    assert capsys.readouterr().err.count("l3: compiling the learning kernels") == 1

    cache = tmp_path / "numba"
    notice = cold_cache_notice({"NUMBA_CACHE_DIR": str(cache)})
    assert notice is not None and "compiling" in notice and str(cache) in notice
    (cache / "l3_agent").mkdir(parents=True)
    (cache / "l3_agent" / "td._step_kernel-406.py311.nbi").write_bytes(b"")
    assert cold_cache_notice({"NUMBA_CACHE_DIR": str(cache)}) is None
    assert cold_cache_notice({}) is None  # no on-disk cache configured: nothing to say


def test_a_bug_prints_its_traceback_and_a_bad_argument_one_line(monkeypatch, capsys):
    """A ValueError out of the program's own code is a bug (its traceback, exit 70), never "bad
    argument"; a UsageError is one line, exit 2."""
    from l3_bringup.experiments import graph
    from l3_bringup.experiments.errors import UsageError

    def broken(*args, **kwargs):
        raise ValueError("index 7 is out of bounds")  # what a slip in the code would raise

    monkeypatch.setattr(graph, "params_file_text", broken)
    assert main(["params", "demo"]) == 70
    err = capsys.readouterr().err
    assert "Traceback (most recent call last)" in err and "ValueError: index 7 is out of bounds" in err
    assert err.rstrip().splitlines()[-1].startswith("l3: internal error: a bug in l3, not a bad argument")
    assert "l3: error:" not in err

    def refused(*args, **kwargs):
        raise UsageError("--learner 'x' is not a learner of 'demo'")

    monkeypatch.setattr(graph, "params_file_text", refused)
    assert main(["params", "demo"]) == 2
    assert capsys.readouterr().err == "l3: error: --learner 'x' is not a learner of 'demo'\n"


def test_every_subcommand_reads_every_option_its_usage_shows():
    """A walk of every ``l3`` subcommand's options: each one its usage shows is read by the
    command (its function or the cli helpers it calls), so none is shown and then ignored, as
    ``reproduce --runs-dir`` was."""
    import argparse
    import inspect
    import re

    from l3_bringup import cli

    def reads(func, seen=None) -> str:
        seen = set() if seen is None else seen
        if func.__name__ in seen:
            return ""
        seen.add(func.__name__)
        text = inspect.getsource(func)
        helpers = {n for n in re.findall(r"\b((?:cmd)?_\w+)\(", text) if callable(getattr(cli, n, None))}
        return text + "".join(reads(getattr(cli, n), seen) for n in sorted(helpers))

    subparsers = next(a for a in cli.parser()._actions if isinstance(a, argparse._SubParsersAction))
    checked = 0
    for name, sub in subparsers.choices.items():
        func = sub.get_default("func")
        text = reads(func)
        for action in sub._actions:
            if action.dest in ("help", argparse.SUPPRESS) or len(action.choices or ()) == 1:
                continue  # (a verb with one choice, ``l3 bag repair``, says nothing to read)
            used = f"args.{action.dest}" in text or f'getattr(args, "{action.dest}"' in text
            shown = action.option_strings or action.dest
            assert used, f"l3 {name}: {shown} is shown but {func.__name__} never reads it"
            assert action.dest != "command", f"l3 {name}: {shown} would overwrite the subcommand's name"
            checked += 1
    assert len(subparsers.choices) >= 12 and checked > 60
