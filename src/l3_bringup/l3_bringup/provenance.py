"""Where a run came from: the commit, the library versions and the machine.

The run folder's ``metrics.json`` and every bag's custom metadata record these, so a figure
can be traced to the code and the machine that made it.
"""

from __future__ import annotations

import os
import platform
import shlex
import subprocess
import sys
import time
from importlib import metadata
from pathlib import Path


def _git(*args: str) -> str | None:
    """``git args`` in this source tree's checkout (its standard output), None outside one."""
    try:
        return subprocess.run(["git", *args], capture_output=True, text=True, check=True,
                              cwd=Path(__file__).resolve().parent).stdout.strip()  # fmt: skip
    except (OSError, subprocess.CalledProcessError):
        return None


def git_commit() -> str:
    """The commit of the code that runs ("unknown" outside a checkout)."""
    return _git("rev-parse", "HEAD") or "unknown"


def git_dirty() -> bool | None:
    """Whether tracked files differ from that commit (None outside a checkout)."""
    status = _git("status", "--porcelain", "--untracked-files=no")
    return None if status is None else bool(status)


def library_versions() -> dict[str, str]:
    """The versions of the libraries a run's numbers depend on (those installed)."""
    out = {}
    for pkg in ("numpy", "numba", "scipy", "pybullet", "rosbags", "mcap"):
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            continue
    return out


def command_line() -> str:
    """This process's command as a user types it (``l3 ...`` for the ``l3`` entry point)."""
    name = Path(sys.argv[0]).name if sys.argv and sys.argv[0] else "python"
    return shlex.join(["l3", *sys.argv[1:]] if name == "l3" else sys.argv)


def process_wall_s() -> float | None:
    """Seconds since this process started (Linux: /proc/self/stat's start time), None elsewhere."""
    try:
        with open("/proc/self/stat") as stat, open("/proc/uptime") as uptime:
            started_ticks = int(stat.read().rsplit(")", 1)[1].split()[19])
            return float(uptime.read().split()[0]) - started_ticks / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return None


_SOURCE_AT_START: tuple[str, bool | None] | None = None


def source_at_start() -> tuple[str, bool | None]:
    """The commit and dirty state of the checkout when this process first asked (``l3`` asks as
    it starts): the code a run ran, even if commits land while it runs."""
    global _SOURCE_AT_START
    if _SOURCE_AT_START is None:
        _SOURCE_AT_START = (git_commit(), git_dirty())
    return _SOURCE_AT_START


def run_record() -> dict[str, object]:
    """What a run folder's ``metrics.json`` records of the run that made it: the checkout it
    started from (``source_at_start``), and whether the checkout changed while it ran."""
    wall = process_wall_s()
    commit, dirty = source_at_start()
    return {
        "command": command_line(),
        "git_commit": commit,
        "git_dirty": dirty,
        "git_changed_during_run": (git_commit(), git_dirty()) != (commit, dirty),
        "finished_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "wall_s": None if wall is None else round(wall, 1),
        "versions": library_versions(),
        "machine": machine(),
    }


def machine() -> dict[str, object]:
    """This machine as a run records it: cores, CPU model, memory, Python."""
    model = ""
    try:
        with open("/proc/cpuinfo") as cpuinfo:
            model = next((line.split(":", 1)[1].strip() for line in cpuinfo if line.startswith("model name")), "")
    except OSError:
        pass
    try:
        memory_gib = round(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2**30, 1)
    except (ValueError, OSError):
        memory_gib = None
    return {"cores": os.cpu_count(), "cpu": model or platform.processor(), "memory_gib": memory_gib,
            "python": platform.python_version(), "system": platform.platform()}  # fmt: skip


def run_metadata(settings_yaml: str) -> dict[str, str]:
    """What a bag's custom metadata records about the run that made it."""
    return {
        "l3.settings_yaml": settings_yaml,
        "l3.git_commit": git_commit(),
        "l3.python": platform.python_version(),
        "l3.versions": " ".join(f"{k}={v}" for k, v in library_versions().items()),
    }
