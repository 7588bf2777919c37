"""The ``l3_msgs/msg/CaseUsage`` message of per-case statistics, shared by the agent (which
measures them) and the case base (which stores and serves them)."""

from __future__ import annotations

from l3_msgs.msg import CaseUsage

USAGE_FIELDS = ("uses", "episodes_used", "mean_return_after_use", "credit", "weight")


def usage_message(stats, experiment: str, label: str, case_base: str) -> CaseUsage:
    """``stats``: anything with the five per-case arrays of ``USAGE_FIELDS`` (the agent's
    ``CaseStatistics``, the case base's ``CaseUsage`` record)."""
    return CaseUsage(
        experiment=experiment,
        label=label,
        case_base=case_base,
        uses=[int(v) for v in stats.uses],
        episodes_used=[int(v) for v in stats.episodes_used],
        mean_return_after_use=[float(v) for v in stats.mean_return_after_use],
        credit=[float(v) for v in stats.credit],
        weight=[float(v) for v in stats.weight],
    )


def usage_fields(msg: CaseUsage) -> dict[str, list]:
    """The per-case arrays of a ``CaseUsage`` message, by field name."""
    return {k: list(getattr(msg, k)) for k in USAGE_FIELDS}
