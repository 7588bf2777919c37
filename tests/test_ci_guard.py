"""The CI guard: a missing pinned dependency fails the run under CI instead of skipping."""

from __future__ import annotations

from pathlib import Path

import pytest

TESTS = Path(__file__).parent

MISSING_AT_MODULE_LEVEL = """
import pytest
nothing = pytest.importorskip("l3_no_such_module")

def test_uses_it():
    assert nothing
"""

MISSING_IN_A_TEST = """
import pytest

def test_needs_it():
    pytest.importorskip("l3_no_such_module")

def test_plain_skip():
    pytest.skip("not for this platform")
"""


@pytest.mark.parametrize("ci", ["true", ""])
def test_missing_import_fails_under_ci_and_skips_elsewhere(pytester, monkeypatch, ci):
    monkeypatch.setenv("CI", ci)
    monkeypatch.setenv("PYTHONPATH", str(TESTS))
    pytester.makepyfile(test_module_level=MISSING_AT_MODULE_LEVEL, test_in_a_test=MISSING_IN_A_TEST)
    module = pytester.runpytest_subprocess("-p", "ci_guard", "-p", "no:cacheprovider", "test_module_level.py")
    in_test = pytester.runpytest_subprocess("-p", "ci_guard", "-p", "no:cacheprovider", "test_in_a_test.py")
    if ci:
        assert module.ret != 0 and module.parseoutcomes().get("errors") == 1
        module.stdout.fnmatch_lines(["*could not import 'l3_no_such_module'*must not skip*"])
        assert in_test.ret != 0 and in_test.parseoutcomes() == {"failed": 1, "skipped": 1}  # a plain skip stays
    else:
        assert module.ret == pytest.ExitCode.NO_TESTS_COLLECTED and module.parseoutcomes() == {"skipped": 1}
        assert in_test.ret == 0 and in_test.parseoutcomes() == {"skipped": 2}
