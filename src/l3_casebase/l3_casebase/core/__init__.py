"""Pure case-base core (numpy + sqlite3, no rclpy): cases, constructions, retrieval, storage."""

from l3_casebase.core.case_base import CaseBase
from l3_casebase.core.construction import CONSTRUCTIONS, build_case_base, required_samples
from l3_casebase.core.retrieval import SIMILARITIES, Retrieval, retrieve
from l3_casebase.core.store import CaseStore, CaseUsage, export_file, import_file

__all__ = [
    "CONSTRUCTIONS",
    "SIMILARITIES",
    "CaseBase",
    "CaseStore",
    "CaseUsage",
    "Retrieval",
    "build_case_base",
    "export_file",
    "import_file",
    "required_samples",
    "retrieve",
]
