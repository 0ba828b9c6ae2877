"""Evidence for the gap and bottleneck families, checked by formulas that trust no solver.

gap: a certified lower bound
----------------------------
For any multipliers u >= 0 on the capacity rows, Lagrangian relaxation gives, for every feasible
assignment x (each task on one UAV, only pairs with w_ij <= B_i),

    sum_ij c_ij x_ij  >=  L(u) = sum_j min_i (c_ij + u_i w_ij) - sum_i u_i B_i

(add u_i (sum_j w_ij x_ij - B_i) <= 0 and bound each task's term by its minimum). L(u) is a lower
bound whatever u is; with the capacity duals of the LP relaxation (scipy's ``linprog``, HiGHS) it
equals the LP bound. :func:`gap_lower_bound` takes linprog's duals and evaluates L(u) itself, so
the bound is proven even if the LP solve is inaccurate (Fisher, Management Science 27(1), 1981).

bottleneck: a threshold certificate
-----------------------------------
An assignment sigma with longest flight t is bottleneck-optimal (least t, then least total) iff
(1) the pairs with c_ij < t hold no complete matching, and (2) sigma is a least-total assignment
among the pairs with c_ij <= t. (1) is certified by Koenig's theorem: a set of rows and columns
covering every pair with c_ij < t, of size below the number of pairs to serve, makes a complete
matching among them impossible; the check only tests the cover. (2) is the dual certificate of
:mod:`allocbench.certificate` on the restricted matrix.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .certificate import certify
from .families import usable_pairs

ROUNDING = 16 * np.finfo(float).eps


@dataclass(frozen=True)
class Bound:
    """A proven lower bound and how it was obtained."""

    value: float
    message: str


def lagrangian_bound(costs: NDArray[np.float64], weights: NDArray[np.float64], capacities: NDArray[np.float64],
                     multipliers: NDArray[np.float64]) -> float:
    """L(u) for u = max(multipliers, 0), less a floating-point rounding margin (-inf if a task has
    no usable pair)."""
    u = np.maximum(np.asarray(multipliers, dtype=float), 0.0)
    usable = usable_pairs(costs, weights, capacities)
    priced = np.where(usable, costs + u[:, None] * np.where(usable, weights, 0.0), np.inf)
    best = priced.min(axis=0)
    if not np.isfinite(best).all():
        return -math.inf
    value = float(best.sum() - u @ capacities)
    margin = ROUNDING * float(np.abs(best).sum() + np.abs(u * capacities).sum()) * max(1, costs.shape[1])
    return value - margin


_BOUNDS: dict[bytes, Bound] = {}  # a sweep checks every run of an instance against the same bound


def gap_lower_bound(costs: NDArray[np.float64], weights: NDArray[np.float64],
                    capacities: NDArray[np.float64]) -> Bound:
    """The LP-relaxation bound of a GAP, certified as L(u) with the LP's capacity duals (solved
    once per distinct data in a process)."""
    import hashlib
    key = hashlib.sha256(b"".join(np.ascontiguousarray(a, dtype=float).tobytes() + repr(np.shape(a)).encode()
                                  for a in (costs, weights, capacities))).digest()
    if key not in _BOUNDS:
        if len(_BOUNDS) >= 16:
            _BOUNDS.pop(next(iter(_BOUNDS)))
        _BOUNDS[key] = _lp_bound(costs, weights, capacities)
    return _BOUNDS[key]


def _lp_bound(costs: NDArray[np.float64], weights: NDArray[np.float64], capacities: NDArray[np.float64]) -> Bound:
    from scipy.optimize import linprog
    from scipy.sparse import csr_matrix
    rows, cols = np.nonzero(usable_pairs(costs, weights, capacities))
    k = len(rows)
    n_uavs, n_tasks = costs.shape
    by_task = csr_matrix((np.ones(k), (cols, np.arange(k))), shape=(n_tasks, k))
    by_uav = csr_matrix((weights[rows, cols], (rows, np.arange(k))), shape=(n_uavs, k))
    result = linprog(costs[rows, cols], A_ub=by_uav, b_ub=capacities, A_eq=by_task, b_eq=np.ones(n_tasks),
                     bounds=(0, 1), method="highs")
    if result.status == 2:
        return Bound(math.inf, "LP relaxation infeasible: no assignment fits the capacities")
    if result.status != 0 or result.ineqlin is None:
        plain = lagrangian_bound(costs, weights, capacities, np.zeros(n_uavs))
        return Bound(plain, f"LP relaxation not solved ({result.message}); bound with zero multipliers")
    value = lagrangian_bound(costs, weights, capacities, -np.asarray(result.ineqlin.marginals))
    return Bound(value, f"LP relaxation {result.fun:.10g} (linprog/HiGHS); certified bound L(u) = {value:.10g}")


@dataclass(frozen=True)
class BottleneckCertificate:
    proven: bool
    message: str
    cover_rows: tuple[int, ...] = ()
    cover_cols: tuple[int, ...] = ()


def koenig_cover(allowed: NDArray[np.bool_]) -> tuple[NDArray[np.int64], NDArray[np.int64], int]:
    """(cover rows, cover columns, matching size) of the bipartite graph of ``allowed`` pairs: a
    maximum matching (scipy) and Koenig's alternating search from the unmatched rows."""
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import maximum_bipartite_matching
    n_rows, n_cols = allowed.shape
    if not allowed.any():
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64), 0
    mate = maximum_bipartite_matching(csr_matrix(allowed), perm_type="column")  # column of each row
    row_of = np.full(n_cols, -1)
    row_of[mate[mate >= 0]] = np.flatnonzero(mate >= 0)
    seen_rows = mate < 0
    seen_cols = np.zeros(n_cols, dtype=bool)
    frontier = np.flatnonzero(seen_rows)
    while len(frontier):
        cols = np.flatnonzero(allowed[frontier].any(axis=0) & ~seen_cols)
        seen_cols[cols] = True
        nxt = row_of[cols]
        nxt = nxt[(nxt >= 0) & ~seen_rows[np.maximum(nxt, 0)]]
        seen_rows[nxt] = True
        frontier = nxt
    return np.flatnonzero(~seen_rows), np.flatnonzero(seen_cols), int((mate >= 0).sum())


def verify_cover(allowed: NDArray[np.bool_], rows: NDArray[np.int64], cols: NDArray[np.int64], needed: int) -> str:
    """'' if rows x cols cover every allowed pair with fewer than ``needed`` lines, else why not."""
    covered = np.zeros(allowed.shape, dtype=bool)
    covered[rows, :] = True
    covered[:, cols] = True
    if (allowed & ~covered).any():
        i, j = np.argwhere(allowed & ~covered)[0]
        return f"the cover misses pair ({i}, {j})"
    if len(rows) + len(cols) >= needed:
        return f"the cover has {len(rows) + len(cols)} lines, not fewer than {needed}"
    return ""


def certify_bottleneck(costs: NDArray[np.float64], assignment: tuple[int | None, ...]) -> BottleneckCertificate:
    """Prove (or refute) that ``assignment`` is bottleneck-optimal, ties broken by the least total."""
    pairs = [(i, j) for i, j in enumerate(assignment) if j is not None]
    if not pairs:
        return BottleneckCertificate(False, "the assignment serves no pair")
    longest = max(float(costs[i, j]) for i, j in pairs)
    below = np.isfinite(costs) & (costs < longest)
    needed = min(costs.shape)
    rows, cols, matched = koenig_cover(below)
    if matched >= needed:
        return BottleneckCertificate(False, f"not optimal: a complete assignment with every flight shorter than "
                                            f"{longest:.10g} exists")
    why = verify_cover(below, rows, cols, needed)
    if why:
        return BottleneckCertificate(False, f"threshold certificate failed: {why}")
    total = certify(np.where(costs <= longest, costs, np.inf), assignment)
    if not total.proven:
        return BottleneckCertificate(False, f"longest flight {longest:.10g} is optimal (a cover of "
                                            f"{len(rows) + len(cols)} lines), but not the least total at it: "
                                            f"{total.message}", tuple(rows.tolist()), tuple(cols.tolist()))
    return BottleneckCertificate(True, f"bottleneck certificate verified: no complete assignment below "
                                       f"{longest:.10g} (a cover of {len(rows) + len(cols)} < {needed} lines), and "
                                       f"{total.message}", tuple(rows.tolist()), tuple(cols.tolist()))
