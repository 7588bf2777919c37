"""Pure conversions between case-base cores and l3_msgs."""

from __future__ import annotations

import json

import numpy as np

from l3_casebase.core import CaseBase
from l3_msgs.msg import Case, CaseBaseInfo


def info_message(cb: CaseBase) -> CaseBaseInfo:
    return CaseBaseInfo(
        name=cb.name,
        source_domain=cb.source_domain,
        construction=cb.construction,
        num_cases=len(cb),
        dimension=cb.dimension,
        state_names=list(cb.state_names),
        action_names=list(cb.action_names),
        created=cb.created,
        metadata_json=json.dumps(cb.metadata),
    )


def case_messages(cb: CaseBase, start: int = 0, stop: int | None = None) -> list[Case]:
    out = []
    for i in range(start, len(cb) if stop is None else min(stop, len(cb))):
        scope = cb.scopes[i]
        out.append(
            Case(
                problem=cb.problems[i].tolist(),
                action=int(cb.actions[i]),
                action_name=cb.action_names[cb.actions[i]],
                expected_return=float(cb.expected_returns[i]),
                scope=[] if np.isinf(scope).all() else scope.tolist(),
            )
        )
    return out


def cases_from_messages(cases: list[Case], dimension: int, action_names: tuple[str, ...]):
    """(problems, actions, returns, scopes) arrays from Case messages, validated."""
    problems, actions, returns, scopes = [], [], [], []
    for k, c in enumerate(cases):
        if len(c.problem) != dimension:
            raise ValueError(f"case {k}: problem has {len(c.problem)} values, the case base has {dimension}")
        if c.action_name and c.action_name not in action_names:
            raise ValueError(f"case {k}: unknown action {c.action_name!r}; known: {list(action_names)}")
        if c.scope and len(c.scope) != dimension:
            raise ValueError(f"case {k}: scope needs {dimension} radii or none")
        problems.append(list(c.problem))
        actions.append(action_names.index(c.action_name) if c.action_name else int(c.action))
        returns.append(float(c.expected_return))
        scopes.append(list(c.scope) if c.scope else [np.inf] * dimension)
    return np.array(problems).reshape(-1, dimension), np.array(actions), np.array(returns), np.array(scopes)
