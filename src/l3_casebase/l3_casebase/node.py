"""Case-base node: builds, stores (SQLite), lists and retrieves L3 cases.

Services (relative to the node's namespace):
    build (l3_msgs/srv/BuildCaseBase): apply a construction (argmax, non_worst, best_q,
        argmin) to states and Q-values sampled from a learned source agent; store it.
    insert (l3_msgs/srv/InsertCases): append cases (creating the case base if needed).
    query (l3_msgs/srv/QueryCases): most similar case per problem, batched (Eqs. 8, 11, 14).
    list (l3_msgs/srv/ListCases): the cases of a case base, paged.
    describe (l3_msgs/srv/DescribeCaseBase): the stored case bases.
    export (l3_msgs/srv/CaseBaseFile): write a case base to CSV or JSON, at a path inside
        ``data_directory`` (folders inside it are made as needed).
    import (l3_msgs/srv/CaseBaseFile): read a case base from a CSV or JSON file inside
        ``data_directory`` (a regular file of at most 256 MiB) and store it.
    record_usage (l3_msgs/srv/RecordCaseUsage): store how a learner used a case base's cases
        (uses, episodes, return after use, the adaptive schedule's credit and weight; the
        agent sends it at the end of every CB-HARL job), replacing that learner's earlier
        record; saving the case base again drops its records.
    usage (l3_msgs/srv/GetCaseUsage): the usage records of a case base (one learner's, or all).
    Paths are relative to ``data_directory``; absolute paths, ``..``, symbolic links leading
    out of it, components over 255 bytes and paths over 4096 bytes are refused with
    INVALID_ARGUMENT naming the rule (``l3_common.paths``).

Topics: none.

The retrieval's numba kernels are compiled (or loaded from numba's cache) before the services
are offered: a query is answered in milliseconds from the first.

Parameters (default_case_base, similarity and threshold take effect at the next request):
    database (string, "", read-only): SQLite file holding the case bases; "" keeps them in
        memory.
    data_directory (string, "data", read-only): the folder export and import read and write
        in (relative to the node's working directory; the first export makes it).
    default_case_base (string, ""): case base used when a request names none.
    similarity (string, "manhattan"): similarity of a query that names none (manhattan,
        euclidean, gaussian).
    threshold (double, 0.1, >= 0): retrieval threshold of a query without ``use_threshold``
        (distance <=, or similarity >=).
    service_introspection (string, "off"): off | metadata | contents: publish each service's
        request/response events on <service>/_service_event (recorded to the bag).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from rclpy.node import Node

from l3_casebase.conversions import case_messages, cases_from_messages, info_message
from l3_casebase.core import SIMILARITIES, CaseBase, CaseStore, build_case_base, export_file, import_file, retrieve
from l3_casebase.core.retrieval import compile_retrieval
from l3_common.arrays import rows
from l3_common.case_usage import usage_fields, usage_message
from l3_common.lifecycle import spin_node
from l3_common.parameters import Spec, declare
from l3_common.paths import confined
from l3_common.service import declare_service_introspection, guarded
from l3_msgs.srv import (
    BuildCaseBase,
    CaseBaseFile,
    DescribeCaseBase,
    GetCaseUsage,
    InsertCases,
    ListCases,
    QueryCases,
    RecordCaseUsage,
)

PARAMETERS = (
    Spec("database", "", 'SQLite file of the case bases ("" = in memory)', read_only=True),
    Spec("data_directory", "data", "folder export/import paths are confined to", read_only=True),
    Spec("default_case_base", "", "case base used when a request names none"),
    Spec("similarity", "manhattan", "similarity of a query that names none", choices=SIMILARITIES),
    Spec("threshold", 0.1, "retrieval threshold of a query without use_threshold", low=0.0, high=1e12),
)


class CaseBaseNode(Node):
    def __init__(self, **kwargs):
        super().__init__("casebase", **kwargs)
        declare(self, PARAMETERS)
        self.data_directory = Path(self.get_parameter("data_directory").value or "data")
        database = self.get_parameter("database").value or ":memory:"
        self.store = CaseStore(database)
        self._cache: dict[str, CaseBase] = {}
        compile_retrieval()  # (before the services: a query is answered in ms from the first)
        for srv, name, callback in (
            (BuildCaseBase, "build", self._on_build),
            (InsertCases, "insert", self._on_insert),
            (QueryCases, "query", self._on_query),
            (ListCases, "list", self._on_list),
            (DescribeCaseBase, "describe", self._on_describe),
            (CaseBaseFile, "export", self._on_export),
            (CaseBaseFile, "import", self._on_import),
            (RecordCaseUsage, "record_usage", self._on_record_usage),
            (GetCaseUsage, "usage", self._on_usage),
        ):
            self.create_service(srv, name, guarded(self, name)(callback))
        self.get_logger().info(f"case bases in {database}: {self.store.names()}")
        declare_service_introspection(self)

    def _name(self, requested: str) -> str:
        name = requested or self.get_parameter("default_case_base").value
        if not name:
            raise ValueError("no case base named and no default_case_base set")
        return name

    def case_base(self, requested: str) -> CaseBase:
        name = self._name(requested)
        if name not in self._cache:
            self._cache[name] = self.store.load(name)
        return self._cache[name]

    def _save(self, cb: CaseBase, overwrite: bool) -> CaseBase:
        self.store.save(cb, overwrite=overwrite)
        self._cache[cb.name] = cb
        return cb

    def _on_build(self, request: BuildCaseBase.Request, response: BuildCaseBase.Response):
        d, a = int(request.dimension), len(request.action_names)
        if d != len(request.state_names) or a == 0:
            raise ValueError("dimension must equal len(state_names) and action_names must not be empty")
        states = rows(request.sample_states, d, "sample_states")
        values = rows(request.sample_values, a, "sample_values", count=len(states))
        cb = build_case_base(
            name=self._name(request.name),
            construction=request.construction,
            num_cases=int(request.num_cases),
            states=states,
            values=values,
            source_domain=request.source_domain,
            state_names=tuple(request.state_names),
            action_names=tuple(request.action_names),
            seed=int(request.seed),
            best_q_variant=request.best_q_variant or "paper",
            scopes=np.asarray(request.scope) if len(request.scope) else None,
        )
        response.info = info_message(self._save(cb, request.overwrite))
        return response

    def _on_insert(self, request: InsertCases.Request, response: InsertCases.Response):
        name = self._name(request.name)
        if name in self.store.names():
            cb = self.case_base(name)
        else:
            if not request.state_names or not request.action_names:
                raise ValueError(f"case base {name!r} does not exist: give state_names and action_names to create it")
            cb = CaseBase(
                name,
                request.source_domain,
                tuple(request.state_names),
                tuple(request.action_names),
                np.empty((0, len(request.state_names))),
                [],
                [],
            )
        problems, actions, returns, scopes = cases_from_messages(request.cases, cb.dimension, cb.action_names)
        cb = cb.extended(problems, actions, returns, scopes)
        response.num_cases = len(self._save(cb, overwrite=True))
        return response

    def _on_query(self, request: QueryCases.Request, response: QueryCases.Response):
        cb = self.case_base(request.name)
        similarity = request.similarity or self.get_parameter("similarity").value
        if similarity not in SIMILARITIES:
            raise ValueError(f"unknown similarity {similarity!r}; expected one of {SIMILARITIES}")
        threshold = request.threshold if request.use_threshold else self.get_parameter("threshold").value
        problems = rows(request.problems, int(request.dimension), "problems")
        projections = None
        if len(request.projection):
            width = int(request.projection_width)
            if width < 1 or len(request.projection) % width:
                raise ValueError("projection must hold whole rows of projection_width indices")
            projections = np.asarray(request.projection, dtype=np.int64).reshape(-1, width)
        found = retrieve(cb, problems, similarity=similarity, threshold=threshold, projections=projections)
        response.case_index = [int(v) for v in found.case_index]
        response.action = [int(v) for v in found.action]
        response.expected_return = [float(v) for v in found.expected_return]
        response.score = [float(v) for v in found.score]
        response.projection_index = [int(v) for v in found.projection_index]
        return response

    def _on_list(self, request: ListCases.Request, response: ListCases.Response):
        cb = self.case_base(request.name)
        stop = None if request.limit == 0 else int(request.offset + request.limit)
        response.total = len(cb)
        response.cases = case_messages(cb, int(request.offset), stop)
        return response

    def _on_describe(self, request: DescribeCaseBase.Request, response: DescribeCaseBase.Response):
        names = [request.name] if request.name else self.store.names()
        response.case_bases = [info_message(self.case_base(n)) for n in names]
        return response

    def _on_export(self, request: CaseBaseFile.Request, response: CaseBaseFile.Response):
        path = confined(self.data_directory, request.path)
        cb = self.case_base(request.name)
        export_file(cb, path, request.file_format, overwrite=request.overwrite)
        response.num_cases = len(cb)
        return response

    def _on_import(self, request: CaseBaseFile.Request, response: CaseBaseFile.Response):
        cb = import_file(confined(self.data_directory, request.path), request.file_format, name=request.name)
        response.num_cases = len(self._save(cb, request.overwrite))
        return response

    def _on_record_usage(self, request: RecordCaseUsage.Request, response: RecordCaseUsage.Response):
        u = request.usage
        self.store.record_usage(self._name(u.case_base), u.label, u.experiment, usage_fields(u))
        return response

    def _on_usage(self, request: GetCaseUsage.Request, response: GetCaseUsage.Response):
        name = self._name(request.name)
        response.usage = [usage_message(u, u.experiment, u.label, name) for u in self.store.usage(name, request.label)]
        return response

    def destroy_node(self) -> None:
        self.store.close()
        super().destroy_node()


def main(args=None) -> None:
    spin_node(CaseBaseNode, args)


if __name__ == "__main__":
    main()
