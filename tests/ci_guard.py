"""Under CI, a test skipped for a missing import fails instead (a pytest plugin).

Every module the tests import is pinned in ``requirements.txt`` and installed by ``make``, so
in CI (``CI`` set, as ``.ci/run`` does) ``pytest.importorskip`` finding nothing means the
environment broke: without this plugin every node, graph and bag test would skip and the run
would still be green. Outside CI such tests skip as usual (a core-only checkout without ROS).
"""

from __future__ import annotations

import os

import pytest

MISSING_IMPORT = "could not import"


def _in_ci() -> bool:
    return os.environ.get("CI", "").lower() not in ("", "0", "false", "no")


def _fail_missing_import(report) -> None:
    if not (_in_ci() and report.skipped and isinstance(report.longrepr, tuple)):
        return
    reason = str(report.longrepr[2])
    if MISSING_IMPORT in reason:
        report.outcome = "failed"
        report.longrepr = f"{reason}: under CI a test that needs a pinned dependency must not skip"


@pytest.hookimpl(hookwrapper=True)
def pytest_make_collect_report(collector):
    outcome = yield
    _fail_missing_import(outcome.get_result())


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    _fail_missing_import(outcome.get_result())
