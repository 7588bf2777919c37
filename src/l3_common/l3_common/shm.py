"""Remove Fast DDS shared-memory files left behind by killed processes.

Fast DDS keeps each shared-memory segment and port in ``/dev/shm/fastrtps_*`` with a lock
file ``<name>_el`` that its owner holds (flock) while alive. A file whose lock can be taken
has no living owner: the segment, its lock files and its ``sem.<name>_mutex`` semaphore are
removed. Files of live processes (other runs included) are never touched.
"""

from __future__ import annotations

import fcntl
import os
from pathlib import Path

SHM = Path("/dev/shm")


def _unowned(lock: Path) -> bool:
    try:
        fd = os.open(lock, os.O_RDWR)
    except OSError:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        return False
    finally:
        os.close(fd)
    return True


def clean_stale_shm(root: Path = SHM) -> list[str]:
    """Delete unowned Fast DDS files under ``root``; return the names removed."""
    if not root.is_dir():
        return []
    removed = []
    for lock in sorted(root.glob("fastrtps_*_el")):
        base = lock.name[: -len("_el")]
        if not _unowned(lock):
            continue
        for name in (base, f"{base}_el", f"{base}_sl", f"sem.{base}_mutex"):
            try:
                (root / name).unlink()
                removed.append(name)
            except FileNotFoundError:
                pass
    return removed
