"""A case base: cases (P, A, R) with scope (paper Sec. 4; Ros et al. 2009)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from l3_casebase.core.index import METRICS, CaseGrid, CaseTree, build_grid, build_tree


@dataclass
class CaseBase:
    """Cases as columns: ``problems`` (M, d), ``actions`` (M,), ``expected_returns`` (M,).

    ``scopes`` (M, d) holds per-attribute scope radii tau (Eq. 14); ``inf`` means unbounded.
    """

    name: str
    source_domain: str
    state_names: tuple[str, ...]
    action_names: tuple[str, ...]
    problems: np.ndarray
    actions: np.ndarray
    expected_returns: np.ndarray
    scopes: np.ndarray | None = None
    construction: str = "manual"
    metadata: dict = field(default_factory=dict)
    created: str = ""
    _tree: CaseTree | None = field(default=None, init=False, repr=False, compare=False)
    _grids: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        self.problems = np.asarray(self.problems, dtype=np.float64).reshape(-1, len(self.state_names))
        self.actions = np.asarray(self.actions, dtype=np.int64).reshape(-1)
        self.expected_returns = np.asarray(self.expected_returns, dtype=np.float64).reshape(-1)
        m = len(self.problems)
        if len(self.actions) != m or len(self.expected_returns) != m:
            raise ValueError("problems, actions and expected_returns need one row per case")
        if m and (self.actions.min() < 0 or self.actions.max() >= len(self.action_names)):
            raise ValueError(f"case actions must be indices into {list(self.action_names)}")
        if not np.isfinite(self.problems).all() or not np.isfinite(self.expected_returns).all():
            raise ValueError("case problems and expected returns must be finite")
        if self.scopes is None:
            self.scopes = np.full(self.problems.shape, np.inf)
        else:
            scopes = np.asarray(self.scopes, dtype=np.float64)
            if scopes.size == 0 and m == 0:  # no cases, no scopes (an empty insert)
                scopes = scopes.reshape(self.problems.shape)
            self.scopes = np.broadcast_to(scopes, self.problems.shape).copy()
            if (self.scopes <= 0).any():
                raise ValueError("scope radii must be positive")

    def __len__(self) -> int:
        return len(self.problems)

    @property
    def dimension(self) -> int:
        return len(self.state_names)

    def tree(self) -> CaseTree:
        """The k-d tree of the problems (built on first use; cases are never edited in place)."""
        if self._tree is None:
            self._tree = build_tree(self.problems, self.scopes)
        return self._tree

    def grid(self, similarity: str) -> CaseGrid:
        """The candidate grid for ``similarity`` (``index.build_grid``; built on first use)."""
        if similarity not in self._grids:
            self._grids[similarity] = build_grid(self.tree(), METRICS[similarity])
        return self._grids[similarity]

    def extended(self, problems, actions, expected_returns, scopes=None) -> CaseBase:
        """A copy with the given cases appended."""
        new = CaseBase(
            self.name,
            self.source_domain,
            self.state_names,
            self.action_names,
            problems,
            actions,
            expected_returns,
            scopes,
        )
        return CaseBase(
            self.name,
            self.source_domain,
            self.state_names,
            self.action_names,
            np.vstack([self.problems, new.problems]),
            np.concatenate([self.actions, new.actions]),
            np.concatenate([self.expected_returns, new.expected_returns]),
            np.vstack([self.scopes, new.scopes]),
            self.construction,
            dict(self.metadata),
            self.created,
        )
