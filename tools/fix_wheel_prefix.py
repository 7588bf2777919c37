"""Rewrite the build prefix baked into the ROS 2 PyPI wheels so CMake finds this venv.

The wheels were built in a manylinux image under ``/opt/python/cp311-cp311``; their
``share/`` files (CMake exports, ament index ``parent_prefix_path`` entries) still name it.
We replace, in this order, the Python include dir, the numpy include dir and finally the
bare prefix by the corresponding paths of the venv given as argument. Idempotent.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

BUILD_PREFIX = "/opt/python/cp311-cp311"


def replacements(venv: Path) -> list[tuple[str, str]]:
    python = venv / "bin" / "python"
    probe = "import sysconfig, numpy; print(sysconfig.get_paths()['include']); print(numpy.get_include())"
    include, numpy_include = subprocess.check_output([str(python), "-c", probe], text=True).split()
    return [
        (f"{BUILD_PREFIX}/include/python3.11", include),
        (f"{BUILD_PREFIX}/lib/python3.11/site-packages/numpy/_core/include", numpy_include),
        (BUILD_PREFIX, str(venv.resolve())),
    ]


def main(venv_arg: str) -> int:
    venv = Path(venv_arg)
    pairs = replacements(venv)
    changed = 0
    for path in (venv / "share").rglob("*"):
        if not path.is_file() or path.is_symlink():
            continue
        try:
            text = path.read_text()
        except (UnicodeDecodeError, OSError):
            continue
        if BUILD_PREFIX not in text:
            continue
        for old, new in pairs:
            text = text.replace(old, new)
        path.write_text(text)
        changed += 1
    print(f"fix_wheel_prefix: rewrote {changed} files under {venv / 'share'}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1] if len(sys.argv) > 1 else ".venv"))
