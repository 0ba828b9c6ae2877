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
:mod:`allocbench.certify.certificate` on the restricted matrix.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from allocbench.certify.certificate import certify

ROUNDING = 16 * np.finfo(float).eps


def usable_pairs(costs: NDArray[np.float64], weights: NDArray[np.float64],
                 capacities: NDArray[np.float64]) -> NDArray[np.bool_]:
    """gap: the pairs any feasible solution may use (finite cost and weight, weight within the
    UAV's capacity); every engine, bound and heuristic restricts itself to these."""
    return np.isfinite(costs) & np.isfinite(weights) & (weights <= capacities[:, None])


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


KNAPSACK_MAX_CAPACITY = 10 ** 5  # larger integer capacities are bounded by the LP-relaxed knapsack


def _knapsack_upper(profits: NDArray[np.float64], weights: NDArray[np.float64], capacity: float) -> float:
    """An upper bound on a 0-1 knapsack's best profit: exact (dynamic programming over the capacity)
    for integral weights and capacity, else the LP relaxation (Dantzig's bound)."""
    keep = (profits > 0) & (weights <= capacity)
    profits, weights = profits[keep], weights[keep]
    if not profits.size:
        return 0.0
    if (np.all(weights == np.rint(weights)) and float(capacity) == math.floor(capacity)
            and capacity <= KNAPSACK_MAX_CAPACITY):
        size = int(capacity) + 1
        value = np.zeros(size)
        for profit, weight in zip(profits.tolist(), weights.astype(np.int64).tolist()):
            if weight == 0:
                value = value + profit
                continue
            shifted = np.full(size, -np.inf)
            shifted[weight:] = value[:size - weight] + profit
            value = np.maximum(value, shifted)
        return float(value[-1])
    ratio = profits / np.where(weights > 0, weights, 1.0)
    ratio[weights == 0] = np.inf
    total, room = 0.0, float(capacity)
    for k in np.argsort(-ratio, kind="stable"):
        if weights[k] <= room:
            total, room = total + profits[k], room - weights[k]
        else:
            return total + profits[k] * room / weights[k]
    return total


def knapsack_lagrangian_bound(costs: NDArray[np.float64], weights: NDArray[np.float64],
                              capacities: NDArray[np.float64], multipliers: NDArray[np.float64]) -> float:
    """The Lagrangian bound of the assignment rows for multipliers u (any sign), less a rounding
    margin: every feasible assignment costs at least

        L(u) = sum_j u_j - sum_i max { sum_j (u_j - c_ij) x_ij : sum_j w_ij x_ij <= B_i, x in {0, 1} }

    over the usable pairs (add u_j (1 - sum_i x_ij) = 0 and split by UAV). Each knapsack is solved
    exactly for integral weights and capacity, else bounded by its LP relaxation; either way L(u)
    is a bound. This function is the certificate of :mod:`allocbench.solvers.exact.gap_lagrangian` and
    shares no code with it (Ross and Soland, Math. Programming 8, 1975)."""
    u = np.asarray(multipliers, dtype=float)
    usable = usable_pairs(costs, weights, capacities)
    if u.shape != (costs.shape[1],) or not np.isfinite(u).all():
        return -math.inf
    if not usable.any(axis=0).all():
        return math.inf  # a task no UAV can take: no feasible assignment
    n_uavs, n_tasks = costs.shape
    total, scale = float(u.sum()), float(np.abs(u).sum())
    for i in range(n_uavs):
        profits = np.where(usable[i], u - np.where(usable[i], costs[i], 0.0), -np.inf)
        total -= _knapsack_upper(profits, np.where(usable[i], weights[i], np.inf), float(capacities[i]))
        scale += float(np.maximum(profits, 0.0).sum())
    # each profit u_j - c_ij is rounded once (relative eps), and each of the n_uavs + 1 sums adds at
    # most n_tasks terms: the computed L(u) is within (n_tasks + n_uavs + 2) eps times the sizes summed
    return total - 2 * (n_tasks + n_uavs + 2) * np.finfo(float).eps * scale


PROOF_RTOL = 1e-9  # a gap solution within this share of the certified bound is proven optimal


def proven_at_most(costs: NDArray[np.float64], weights: NDArray[np.float64], capacities: NDArray[np.float64],
                   bound: float) -> float:
    """The largest cost at which a feasible gap solution is proven optimal by a certified ``bound``:
    the bound (plus a rounding share), or with integral costs the bound rounded up, since every
    assignment then costs an integer (sums exact below 2^52)."""
    if not math.isfinite(bound):
        return bound
    usable = usable_pairs(costs, weights, capacities)
    values = costs[usable]
    integral = bool(values.size and np.all(values == np.rint(values))
                    and np.abs(values).max() * values.size < 2.0 ** 52)
    floor = math.ceil(bound - PROOF_RTOL * max(1.0, abs(bound))) if integral else bound
    return floor + PROOF_RTOL * max(1.0, abs(floor))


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
    """The threshold certificate's outcome: proven or not, why, and the Koenig cover it checked."""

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
