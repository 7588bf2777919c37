"""Errors of running an experiment that the command line reports in one line (exit code 1)."""

from __future__ import annotations


class ClusterRunError(RuntimeError):
    """A run on Ray stopped (a shard failed, the cluster lost its workers); the message says why
    and what the run folder keeps for ``--resume``."""


class SettingsError(ValueError):
    """An experiment's settings do not pass ``schema.SCHEMA`` or do not build their jobs: one
    line per problem (``lines``), found before any stage runs."""

    def __init__(self, lines: list[str]):
        super().__init__("\n".join(lines))
        self.lines = list(lines)
