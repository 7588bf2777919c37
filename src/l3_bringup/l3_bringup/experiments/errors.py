"""Errors the command line reports in one line: a run that stopped (``ClusterRunError``, exit
code 1), a bad argument or setting (``UsageError``, ``SettingsError``: exit code 2). Any other
exception out of a command is a bug of the program: it prints its traceback."""

from __future__ import annotations


class ClusterRunError(RuntimeError):
    """A run on Ray stopped (a shard failed, the cluster lost its workers); the message says why
    and what the run folder keeps for ``--resume``."""


class UsageError(ValueError):
    """A bad argument, option or setting: what the user asked for cannot be done as asked."""


class SettingsError(UsageError):
    """An experiment's settings do not pass ``schema.SCHEMA`` or do not build their jobs: one
    line per problem (``lines``), found before any stage runs."""

    def __init__(self, lines: list[str]):
        super().__init__("\n".join(lines))
        self.lines = list(lines)
