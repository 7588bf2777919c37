"""Case-base constructions from a learned source agent (paper Sec. 5.1).

The agent evaluates ``Q(s, .)`` at states sampled uniformly over the source domain; from
those samples (in sampling order) the construction keeps ``num_cases`` cases. A sample whose
actions all tie has no best and no worst action (a cell the source never visited: Q = 0 for
every action) and is never a case: every construction passes over it, and fails with a clear
error when too few samples are left (the sampler draws on past them:
``l3_agent.core.job.informative_samples``).

* ``argmax``    -- each sampled state with its best action and that action's Q (the case
  base of the paper's final L3 runs);
* ``non_worst`` -- each sampled state with a uniformly random action, rejected (next state)
  when it is the state's worst action (the authors' "luizao" file);
* ``best_q``    -- ``paper``: the ``num_cases`` states with the highest max-Q among
  ``num_cases * 1000`` samples; ``code`` (create_cases.cpp): case k is the best of samples
  ``[500 k, 500 (k+1))``;
* ``argmin``    -- each sampled state with its worst action (negative transfer, Fig. 6).
"""

from __future__ import annotations

import numpy as np

from l3_casebase.core.case_base import CaseBase

CONSTRUCTIONS = ("argmax", "non_worst", "best_q", "argmin")
BEST_Q_VARIANTS = ("paper", "code")
CODE_BEST_Q_POOL = 500
PAPER_BEST_Q_FACTOR = 1000
NON_WORST_FACTOR = 4  # samples per case offered to the rejection sampler


def required_samples(construction: str, num_cases: int, best_q_variant: str = "paper") -> int:
    """How many sampled states a construction consumes at most."""
    _check(construction, best_q_variant)
    if construction == "best_q":
        return num_cases * (PAPER_BEST_Q_FACTOR if best_q_variant == "paper" else CODE_BEST_Q_POOL)
    if construction == "non_worst":
        return num_cases * NON_WORST_FACTOR
    return num_cases


def _check(construction: str, best_q_variant: str) -> None:
    if construction not in CONSTRUCTIONS:
        raise ValueError(f"unknown construction {construction!r}; expected one of {CONSTRUCTIONS}")
    if best_q_variant not in BEST_Q_VARIANTS:
        raise ValueError(f"unknown best_q variant {best_q_variant!r}; expected one of {BEST_Q_VARIANTS}")


def build_case_base(
    *,
    name: str,
    construction: str,
    num_cases: int,
    states: np.ndarray,
    values: np.ndarray,
    source_domain: str,
    state_names: tuple[str, ...],
    action_names: tuple[str, ...],
    seed: int | None = None,
    best_q_variant: str = "paper",
    scopes: np.ndarray | None = None,
) -> CaseBase:
    """Apply ``construction`` to sampled ``states`` (M, d) and their ``values`` Q (M, A)."""
    _check(construction, best_q_variant)
    states = np.asarray(states, dtype=np.float64)
    values = np.asarray(values, dtype=np.float64)
    if num_cases < 1:
        raise ValueError("num_cases must be >= 1")
    if states.ndim != 2 or states.shape[1] != len(state_names):
        raise ValueError(f"sample states must have shape (M, {len(state_names)}), got {states.shape}")
    if values.shape != (len(states), len(action_names)):
        raise ValueError(f"sample values must have shape ({len(states)}, {len(action_names)}), got {values.shape}")
    if not (np.isfinite(states).all() and np.isfinite(values).all()):
        raise ValueError("sample states and values must be finite")
    need = required_samples(construction, num_cases, best_q_variant)
    untied = values.max(axis=1) > values.min(axis=1)
    if construction != "non_worst" and untied.sum() < need:
        raise ValueError(f"{construction} needs {need} samples whose actions do not all tie for {num_cases} cases, "
                         f"got {int(untied.sum())} of {len(states)}")  # fmt: skip
    ties = int((~untied).sum())
    sampled = len(states)
    # non_worst's proposals are drawn for every sample, so a tie passed over moves no other draw
    proposals = np.random.default_rng(seed).integers(0, len(action_names), sampled)[untied]
    states, values = states[untied], values[untied]
    rows = np.arange(len(states))
    if construction == "argmax":
        idx = rows[:num_cases]
        acts = values[idx].argmax(axis=1)
    elif construction == "argmin":
        idx = rows[:num_cases]
        acts = values[idx].argmin(axis=1)
    elif construction == "non_worst":
        keep = proposals != values.argmin(axis=1)
        idx = rows[keep][:num_cases]
        if len(idx) < num_cases:
            raise ValueError(f"non_worst kept {len(idx)} of {num_cases} cases from {len(states)} samples")
        acts = proposals[idx]
    elif best_q_variant == "paper":
        best = values.max(axis=1)
        idx = np.argsort(-best, kind="stable")[:num_cases]
        acts = values[idx].argmax(axis=1)
    else:
        pools = values[:need].max(axis=1).reshape(num_cases, CODE_BEST_Q_POOL)
        idx = np.arange(num_cases) * CODE_BEST_Q_POOL + pools.argmax(axis=1)
        acts = values[idx].argmax(axis=1)
    returns = values[idx, acts]
    meta = {"seed": seed, "samples": sampled, "tied_samples_skipped": ties}
    if construction == "best_q":
        meta["best_q_variant"] = best_q_variant
    return CaseBase(
        name,
        source_domain,
        tuple(state_names),
        tuple(action_names),
        states[idx],
        acts,
        returns,
        scopes,
        construction,
        meta,
    )
