"""Request paths confined to a node's data directory.

A path in a service request names a file *inside* the node's ``data_directory`` parameter,
never anywhere else the node's user can reach. ``confined(root, requested)`` applies the rules
below before any file is opened or any folder made, and raises ``PathRefused`` (a
``ValueError``: the service answers INVALID_ARGUMENT) naming the rule that was broken:

* not empty, no NUL character;
* relative (no leading ``/``; a ``~`` is an ordinary character: nothing here expands it),
  with no ``..`` component;
* at most ``MAX_PATH_BYTES`` bytes in all and ``MAX_NAME_BYTES`` per component (UTF-8),
  Linux's PATH_MAX and NAME_MAX;
* still inside ``root`` once every symbolic link on the way is resolved (a link inside the
  data directory pointing out of it is refused).
"""

from __future__ import annotations

import os
from pathlib import Path

MAX_PATH_BYTES = 4096
MAX_NAME_BYTES = 255


class PathRefused(ValueError):
    """A request path that breaks a confinement rule."""


def confined(root: str | os.PathLike, requested: str) -> Path:
    """The absolute path ``requested`` names inside the data directory ``root``."""
    if not requested:
        raise PathRefused("empty path: name a file inside the data directory")
    if "\0" in requested:
        raise PathRefused("path contains a NUL character")
    if len(requested.encode()) > MAX_PATH_BYTES:
        raise PathRefused(f"path longer than {MAX_PATH_BYTES} bytes")
    if requested.startswith("/"):
        raise PathRefused(f"absolute path {requested!r} refused: paths are relative to the data directory")
    parts = Path(requested).parts
    if ".." in parts:
        raise PathRefused(f"path {requested!r} refused: '..' may not leave the data directory")
    long = next((p for p in parts if len(p.encode()) > MAX_NAME_BYTES), None)
    if long is not None:
        raise PathRefused(f"path component {long[:40]!r}... longer than {MAX_NAME_BYTES} bytes")
    base = Path(root).resolve()
    target = (base / requested).resolve()
    if not target.is_relative_to(base):
        raise PathRefused(f"path {requested!r} refused: it resolves outside the data directory (a symbolic link)")
    if target == base:
        raise PathRefused(f"path {requested!r} names the data directory itself, not a file in it")
    return target
