"""A k-d tree over case problems: exact best-case search for Eqs. 8, 11 and 14 in O(log M).

The tree splits the widest dimension at the median until a node holds ``LEAF_SIZE`` cases
and keeps every node's bounding box; widths are measured in scope radii when some are finite
(``split_weights``: an attribute with no finite radius is never split). A query walks nearer
boxes first and prunes a box when a lower bound of the cost of any case inside it exceeds the
best cost found (costs: lower is better):

* ``manhattan``: cost = sum_i |c_i - p_i|; box bound = sum_i gap_i (gap: distance of p to
  the box along i);
* ``euclidean``: cost = sqrt(sum_i (c_i - p_i)^2); box bound = sqrt(sum_i gap_i^2);
* ``gaussian``: cost = -exp(-sum_i ((c_i - p_i) / tau_i)^2), a case with any
  |c_i - p_i| > tau_i being out of scope (similarity 0); box bound =
  -exp(-sum_i (gap_i / max tau_i)^2), and a box farther than max tau_i along some i holds no
  case in scope.

Each bound is below the cost of every case in the box in floating point as well (rounding is
monotonic), and boxes whose bound equals the best cost are still visited, so the result is the
one a brute-force scan gives: the lowest cost within the threshold, the lowest case index on
ties. The search starts with the threshold as best cost, so cases beyond it are never visited.

Small case bases also get a candidate grid per metric (``build_grid``): the box around the
cases is cut into about ``GRID_CELLS_PER_CASE`` cells per case, and each cell lists the cases
that can be the best for some point inside it -- those whose lowest possible cost over the
cell (gaps to the cell) is at most the smallest highest possible cost of any case over the
cell (distances to its far corners). The best case of a point in the cell, and every case tied
with it, is in the list, so scanning the list gives the tree's answer in a few cost
evaluations. Cells are widened by a millionth of their side so that rounding in locating a
point never puts it outside its cell; points outside the grid go to the tree.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

METRICS = {"manhattan": 0, "euclidean": 1, "gaussian": 2}
LEAF_SIZE = 8
_TINY = 5e-324  # the smallest positive float: a Gaussian similarity must exceed 0


class CaseTree(NamedTuple):
    points: np.ndarray  # (M, d) case problems in tree order
    scopes: np.ndarray  # (M, d) their scope radii
    index: np.ndarray  # (M,) case index of each tree position
    lo: np.ndarray  # (K, d) node boxes
    hi: np.ndarray  # (K, d)
    start: np.ndarray  # (K,) first tree position of the node
    end: np.ndarray  # (K,) one past the last
    left: np.ndarray  # (K,) child nodes, -1 for a leaf
    right: np.ndarray  # (K,)
    scope_max: np.ndarray  # (d,) largest scope radius per attribute


@njit(cache=True)
def _build(points, weight, order, lo, hi, start, end, left, right, leaf_size):
    count = 1
    start[0], end[0] = 0, points.shape[0]
    stack = np.empty(lo.shape[0], dtype=np.int64)
    top = 0
    stack[0] = 0
    d = points.shape[1]
    while top >= 0:
        k = stack[top]
        top -= 1
        s, e = start[k], end[k]
        for j in range(d):
            lo[k, j] = np.inf
            hi[k, j] = -np.inf
        for r in range(s, e):
            for j in range(d):
                v = points[order[r], j]
                lo[k, j] = min(lo[k, j], v)
                hi[k, j] = max(hi[k, j], v)
        left[k] = right[k] = -1
        if e - s <= leaf_size:
            continue
        dim = 0
        for j in range(1, d):
            if (hi[k, j] - lo[k, j]) * weight[j] > (hi[k, dim] - lo[k, dim]) * weight[dim]:
                dim = j
        if hi[k, dim] <= lo[k, dim]:
            continue  # all cases of the node coincide
        sub = order[s:e].copy()
        perm = np.argsort(points[sub, dim], kind="mergesort")
        order[s:e] = sub[perm]
        mid = (s + e) // 2
        left[k], right[k] = count, count + 1
        start[count], end[count] = s, mid
        start[count + 1], end[count + 1] = mid, e
        top += 1
        stack[top] = count
        top += 1
        stack[top] = count + 1
        count += 2
    return count


def split_weights(scope_max: np.ndarray) -> np.ndarray:
    """Per attribute, what one unit of its extent is worth when choosing where to cut: 1 / tau
    where some scope radius is finite (an attribute without a finite radius never limits a
    Gaussian match, so cutting it would prune nothing), 1 everywhere when none is."""
    finite = np.isfinite(scope_max)
    if not finite.any():
        return np.ones(len(scope_max))
    return np.where(finite, 1.0 / np.where(finite, scope_max, 1.0), 0.0)


def build_tree(problems: np.ndarray, scopes: np.ndarray) -> CaseTree:
    """The tree of ``problems`` (M, d) with per-case scope radii ``scopes`` (M, d)."""
    problems = np.ascontiguousarray(problems, dtype=np.float64)
    m, d = problems.shape
    if m == 0:
        raise ValueError("cannot index an empty case base")
    capacity = 4 * (m // max(LEAF_SIZE // 2, 1)) + 4
    order = np.arange(m, dtype=np.int64)
    lo, hi = np.empty((capacity, d)), np.empty((capacity, d))
    start, end = np.zeros(capacity, dtype=np.int64), np.zeros(capacity, dtype=np.int64)
    left, right = np.full(capacity, -1, dtype=np.int64), np.full(capacity, -1, dtype=np.int64)
    scopes = np.ascontiguousarray(scopes, dtype=np.float64)
    k = _build(problems, split_weights(scopes.max(axis=0)), order, lo, hi, start, end, left, right, LEAF_SIZE)
    return CaseTree(
        problems[order],
        scopes[order],
        order,
        lo[:k].copy(),
        hi[:k].copy(),
        start[:k].copy(),
        end[:k].copy(),
        left[:k].copy(),
        right[:k].copy(),
        scopes.max(axis=0),
    )


@njit(cache=True, inline="always")
def _add(total, gap, scope, metric):
    """Accumulate one attribute's term of a cost (module docstring); inf once out of scope."""
    if metric == 0:
        return total + gap
    if metric == 1:
        return total + gap * gap
    if gap > scope:
        return np.inf
    scaled = gap / scope
    return total + scaled * scaled


@njit(cache=True, inline="always")
def _finish(total, metric):
    if metric == 0:
        return total
    if metric == 1:
        return np.sqrt(total)
    return -np.exp(-total) if total < np.inf else np.inf


@njit(cache=True, inline="always")
def _box_bound(tree, k, p, metric):
    """A lower bound of the cost of every case in node k (gaps to its box, largest scopes)."""
    total = 0.0
    for j in range(p.shape[0]):
        total = _add(total, max(tree.lo[k, j] - p[j], p[j] - tree.hi[k, j], 0.0), tree.scope_max[j], metric)
    return _finish(total, metric)


@njit(cache=True, inline="always")
def _case_cost(tree, r, p, metric):
    total = 0.0
    for j in range(p.shape[0]):
        total = _add(total, abs(tree.points[r, j] - p[j]), tree.scopes[r, j], metric)
    return _finish(total, metric)


@njit(cache=True, inline="always")
def threshold_cost(metric, threshold):
    """The largest accepted cost: the threshold as a distance, or minus it as a similarity."""
    return threshold if metric != 2 else -max(threshold, _TINY)


GRID_CELLS_PER_CASE = 16
GRID_MAX_CASES = 2048  # the grid's build scans every case for every cell
GRID_MAX_CELLS = 1 << 16
_GRID_MARGIN = 1e-6  # of a cell's side


class CaseGrid(NamedTuple):
    """Candidate lists per cell of a regular grid (module docstring); ``metric`` -1: no grid."""

    metric: int
    lo: np.ndarray  # (d,) grid corner
    side: np.ndarray  # (d,) cell side per attribute
    inv_side: np.ndarray  # (d,)
    cells: np.ndarray  # (d,) cells per attribute (the last attribute varies fastest)
    first: np.ndarray  # (C + 1,) cell c lists members[first[c]:first[c + 1]]
    members: np.ndarray  # tree positions


NO_GRID = CaseGrid(-1, np.zeros(1), np.ones(1), np.ones(1), np.zeros(1, dtype=np.int64), np.zeros(1, dtype=np.int64),
                   np.zeros(0, dtype=np.int64))  # fmt: skip


@njit(cache=True)
def _cell_bounds(tree, r, lo, hi, metric):
    """(lowest, highest) cost of tree position r over the box [lo, hi] (rounding-safe)."""
    low = high = 0.0
    for j in range(lo.shape[0]):
        c = tree.points[r, j]
        low = _add(low, max(lo[j] - c, c - hi[j], 0.0), tree.scopes[r, j], metric)
        high = _add(high, max(abs(c - lo[j]), abs(hi[j] - c)), tree.scopes[r, j], metric)
    return _finish(low, metric), _finish(high, metric)


@njit(cache=True)
def _grid_lists(tree, metric, corner, side, cells, first, members):
    """Count (``members`` empty) or fill each cell's candidates; returns the total."""
    d = corner.shape[0]
    m = tree.points.shape[0]
    lo, hi = np.empty(d), np.empty(d)
    low = np.empty(m)
    total = 0
    for cell in range(first.shape[0] - 1):
        rest = cell
        for j in range(d - 1, -1, -1):
            k = rest % cells[j]
            rest //= cells[j]
            margin = _GRID_MARGIN * side[j]
            lo[j] = corner[j] + k * side[j] - margin
            hi[j] = corner[j] + (k + 1) * side[j] + margin
        best_high = np.inf
        for r in range(m):
            low[r], high = _cell_bounds(tree, r, lo, hi, metric)
            best_high = min(best_high, high)
        first[cell] = total
        for r in range(m):
            if low[r] <= best_high:
                if members.shape[0]:
                    members[total] = r
                total += 1
    first[first.shape[0] - 1] = total
    return total


def build_grid(tree: CaseTree, metric: int) -> CaseGrid:
    """The candidate grid of ``tree`` for ``metric``, or ``NO_GRID`` when the case base is too
    large for it or its attributes are not all spread out."""
    m, d = tree.points.shape
    if m > GRID_MAX_CASES:
        return NO_GRID
    lo, hi = tree.points.min(axis=0), tree.points.max(axis=0)
    width = hi - lo
    if (width <= 0).any():
        return NO_GRID
    lo, width = lo - 0.05 * width, 1.1 * width
    # cells square in the metric's units: for gaussian the scope radii, an attribute without a
    # finite radius left whole (one cell); raw units otherwise
    units = width * (split_weights(tree.scope_max) if metric == METRICS["gaussian"] else np.ones(d))
    cut = units > 0
    target = min(GRID_CELLS_PER_CASE * m, GRID_MAX_CELLS)
    step = (np.prod(units[cut]) / target) ** (1.0 / cut.sum())
    cells = np.where(cut, np.maximum(1, np.floor(units / step)), 1).astype(np.int64)
    side = width / cells
    first = np.zeros(int(np.prod(cells)) + 1, dtype=np.int64)
    total = _grid_lists(tree, metric, lo, side, cells, first, np.zeros(0, dtype=np.int64))
    members = np.empty(total, dtype=np.int64)
    _grid_lists(tree, metric, lo, side, cells, first, members)
    return CaseGrid(metric, lo, side, 1.0 / side, cells, first, members)


STACK_SIZE = 64  # node stack of a search: the depth of a median-split tree is log2(M / LEAF_SIZE)


@njit(cache=True, inline="always")
def _grid_cell(grid, p):
    """The grid cell holding p, or -1 outside the grid."""
    cell = 0
    for j in range(p.shape[0]):
        x = (p[j] - grid.lo[j]) * grid.inv_side[j]
        if not (x >= 0.0 and x < grid.cells[j]):
            return -1
        cell = cell * grid.cells[j] + np.int64(x)
    return cell


@njit(cache=True, inline="always")
def _better(tree, r, p, metric, best_cost, best):
    """(cost, case index) of tree position r if it beats the best so far (lower cost, then
    lower case index), else the best so far."""
    cost = _case_cost(tree, r, p, metric)
    if cost < best_cost or (cost == best_cost and tree.index[r] < best):
        return cost, tree.index[r]
    return best_cost, best


@njit(cache=True, inline="always")
def nearest(tree, grid, p, metric, bound, stack):
    """(case index, cost) of the best case with cost <= ``bound``; (-1, inf) if there is none.

    Scans p's grid cell when ``grid`` was built for ``metric``, else walks the tree; ``stack``
    is scratch space of ``STACK_SIZE`` int64 (callers in hot loops reuse one).
    """
    none = tree.index.shape[0]  # above every case index: the first case at the bound wins
    best_cost, best = bound, none
    cell = _grid_cell(grid, p) if grid.metric == metric else -1
    if cell >= 0:
        for q in range(grid.first[cell], grid.first[cell + 1]):
            best_cost, best = _better(tree, grid.members[q], p, metric, best_cost, best)
    else:
        top = 0
        stack[0] = 0
        while top >= 0:
            k = stack[top]
            top -= 1
            if _box_bound(tree, k, p, metric) > best_cost:
                continue
            if tree.left[k] < 0:
                for r in range(tree.start[k], tree.end[k]):
                    best_cost, best = _better(tree, r, p, metric, best_cost, best)
                continue
            near, far = tree.left[k], tree.right[k]
            if _box_bound(tree, far, p, metric) < _box_bound(tree, near, p, metric):
                near, far = far, near
            stack[top + 1] = far
            stack[top + 2] = near
            top += 2
    if best == none:
        return -1, np.inf
    return best, best_cost


@njit(cache=True, inline="always")
def best_case_and_sum(tree, grid, problem, projections, metric, bound, point, stack, values):
    """``best_case``, and the sum of ``values[c]`` over each projection's nearest case ``c`` (a
    projection no case is near adds 0; ``values`` empty: the sum is 0) from the same queries."""
    best, best_cost, best_p, total = -1, np.inf, -1, 0.0
    for k in range(projections.shape[0]):
        for j in range(projections.shape[1]):
            point[j] = problem[projections[k, j]]
        case, cost = nearest(tree, grid, point, metric, bound, stack)
        if case < 0:
            continue
        if values.shape[0]:
            total += values[case]
        if cost < best_cost:
            best, best_cost, best_p = case, cost, k
    return best, best_cost, best_p, total


_NO_VALUES = np.zeros(0)


@njit(cache=True, inline="always")
def best_case(tree, grid, problem, projections, metric, bound, point, stack):
    """Eq. 11: the best case over the projections of one problem (earliest projection on ties).

    Returns (case index or -1, cost, projection index or -1). ``point`` (d,) and ``stack``
    (``STACK_SIZE``,) are scratch space.
    """
    best, best_cost, best_p, _ = best_case_and_sum(tree, grid, problem, projections, metric, bound, point, stack,
                                                   _NO_VALUES)  # fmt: skip
    return best, best_cost, best_p


@njit(cache=True)
def query_many(tree, grid, problems, projections, metric, threshold, case, cost, projection):
    bound = threshold_cost(metric, threshold)
    point = np.empty(projections.shape[1])
    stack = np.empty(STACK_SIZE, dtype=np.int64)
    for i in range(problems.shape[0]):
        case[i], cost[i], projection[i] = best_case(tree, grid, problems[i], projections, metric, bound, point, stack)
