"""Dual certificates of optimality for assignments, computed and checked without any solver.

The model
---------
For costs ``c`` (n_uavs x n_tasks, inf = forbidden) with n_uavs <= n_tasks, every UAV gets one
task and every task at most one UAV:

    min  sum_ij c_ij x_ij   s.t.  sum_j x_ij = 1 (each UAV i),  sum_i x_ij <= 1 (each task j),  x >= 0.

Its LP dual is

    max  sum_i u_i + sum_j v_j   s.t.  u_i + v_j <= c_ij (finite c_ij),  v_j <= 0.

The constraint matrix is totally unimodular, so an assignment sigma is optimal if and only if there
are (u, v) feasible for the dual with sum u + sum v = cost(sigma) (weak duality gives >=, strong
duality gives equality) [1]_. Complementary slackness fixes u_i = c_{i sigma(i)} - v_{sigma(i)} and
v_j = 0 for every task j left unserved, so the dual constraints become a system of difference
constraints on v alone:

    v_j - v_{sigma(i)} <= c_ij - c_{i sigma(i)}     (every UAV i, every finite c_ij)
    v_j <= 0 (every task),  v_j >= 0 (every unserved task).

It is feasible exactly when the graph with an edge sigma(i) -> j of weight c_ij - c_{i sigma(i)}
(plus a source tied to the unserved tasks) has no negative cycle; a negative cycle is an
alternating cycle, or an alternating path from an unserved task, that lowers the cost, i.e. the
assignment is not optimal [2]_. Bellman-Ford from the source gives the shortest-path potentials v
in at most n_tasks + 1 rounds; each round is one vectorised (n_uavs x n_tasks) relaxation. From
COMPILED_FROM tasks on, a compiled queue-based Bellman-Ford (SPFA, in
:mod:`allocbench.certify.certificate_kernel`) finds the same potentials in a fraction of the time.

When n_uavs > n_tasks the roles swap: we certify the transposed problem and swap (u, v) back,
so there u_i <= 0 and u_i = 0 for every UAV left without a task.

Checking is separate from computing: :func:`verify` takes any (u, v) and tests dual feasibility,
the sign conditions, and sum u + sum v = cost within 1e-9 relative. It trusts nothing but the costs
and the assignment. Every tolerance is a floating-point rounding bound on the very numbers a check
combines (``ROUNDING`` times |c_ij| + |u_i| + |v_j| for a constraint), never a share of the largest
entry, so a huge entry elsewhere in the matrix (a big-M forbidden pair) cannot hide a violated
constraint among the small ones.

References
----------
.. [1] R. Burkard, M. Dell'Amico and S. Martello, *Assignment Problems*, SIAM (2009/2012),
   Chapter 4 (the linear sum assignment problem, its LP dual and complementary slackness).
.. [2] R. K. Ahuja, T. L. Magnanti and J. B. Orlin, *Network Flows*, Prentice Hall (1993),
   Chapter 9 (negative cycle optimality conditions) and Chapter 5 (Bellman-Ford).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

ROUNDING = 16 * np.finfo(float).eps  # bound on the relative rounding of a few float64 additions
GAP_RTOL = 1e-9                      # sum u + sum v must equal the cost within this relative tolerance
COMPILED_FROM = 200                  # tasks from which the compiled search (numba) finds the potentials
VERIFY_ROWS = 64                     # rows of the cost matrix checked at a time


@dataclass(frozen=True)
class Certificate:
    """Dual potentials for an assignment and the outcome of checking them."""

    proven: bool
    u: NDArray[np.float64] | None
    v: NDArray[np.float64] | None
    primal_cost: float
    dual_value: float
    max_violation: float
    message: str


def _to_rows(costs: NDArray[np.float64], assignment: tuple[int | None, ...]) -> NDArray[np.int64] | None:
    """Task index of every UAV as an int array, or None when the assignment is not complete."""
    n_uavs, n_tasks = costs.shape
    if len(assignment) != n_uavs:
        return None
    sigma = np.array([-1 if j is None else j for j in assignment], dtype=np.int64)
    used = sigma[sigma >= 0]
    if (used >= n_tasks).any() or len(np.unique(used)) != len(used) or len(used) != min(n_uavs, n_tasks):
        return None
    return sigma


def potentials(costs: NDArray[np.float64], assignment: tuple[int | None, ...], compiled: bool | None = None
               ) -> tuple[NDArray[np.float64], NDArray[np.float64]] | None:
    """Shortest-path dual potentials (u, v) for ``assignment``; None if it is provably not optimal
    (a negative alternating cycle exists) or not a complete assignment. ``compiled`` chooses the
    compiled search (True), the numpy rounds (False) or by size (None: from COMPILED_FROM tasks)."""
    costs = np.asarray(costs, dtype=float)
    if costs.shape[0] > costs.shape[1]:
        sigma_t: list[int | None] = [None] * costs.shape[1]
        for i, j in enumerate(assignment):
            if j is not None and 0 <= j < costs.shape[1]:
                sigma_t[j] = i
        found = potentials(costs.T, tuple(sigma_t), compiled)
        return None if found is None else (found[1], found[0])
    sigma = _to_rows(costs, assignment)
    if sigma is None:
        return None
    n_uavs, n_tasks = costs.shape
    own = costs[np.arange(n_uavs), sigma]
    if not np.isfinite(own).all():
        return None
    if compiled if compiled is not None else n_tasks >= COMPILED_FROM:
        from allocbench.core.compiled import kernel
        spfa_potentials = kernel("allocbench.certify.certificate_kernel", "spfa_potentials")
        if spfa_potentials is not None:  # else numba is unavailable: the numpy rounds find the same potentials
            v = spfa_potentials(costs, sigma, own, ROUNDING)
            return None if v is None else (own - v[sigma], v)
    weight = costs - own[:, None]  # inf stays inf: no edge
    unserved = np.ones(n_tasks, dtype=bool)
    unserved[sigma] = False
    v = np.zeros(n_tasks)
    task_row = np.full(n_tasks, -1)
    task_row[sigma] = np.arange(n_uavs)
    active = np.arange(n_uavs)  # rows whose edges may relax something: all, in the first round
    for _ in range(n_tasks + 1):
        # Only edges leaving a task whose potential fell last round can relax anything now.
        sums = v[sigma[active]][:, None] + weight[active]
        best = sums.argmin(axis=0)
        columns = np.arange(n_tasks)
        candidate = sums[best, columns]
        rows = active[best]
        # the rounding of this very candidate, not a share of the largest entry in the matrix
        with np.errstate(invalid="ignore"):
            tol = ROUNDING * (np.abs(v[sigma[rows]]) + np.abs(costs[rows, columns]) + np.abs(own[rows]) + np.abs(v))
        improve = candidate < v - np.where(np.isfinite(tol), tol, 0.0)
        if not improve.any():
            u = own - v[sigma]
            return u, v
        if (improve & unserved).any():
            return None  # an alternating path from an unserved task lowers the cost
        v = np.where(improve, candidate, v)
        active = task_row[np.flatnonzero(improve)]
        active = active[active >= 0]
        if len(active) == 0:
            return own - v[sigma], v
    return None  # still relaxing after n_tasks + 1 rounds: a negative cycle


def verify(costs: NDArray[np.float64], assignment: tuple[int | None, ...],
           u: NDArray[np.float64], v: NDArray[np.float64]) -> Certificate:
    """Check that (u, v) proves ``assignment`` optimal for ``costs`` (independently of their origin)."""
    costs = np.asarray(costs, dtype=float)
    n_uavs, n_tasks = costs.shape
    sigma = _to_rows(costs, assignment)
    if sigma is None:
        return Certificate(False, u, v, float("nan"), float("nan"), float("inf"),
                           "not a complete assignment")
    rows = np.flatnonzero(sigma >= 0)
    primal = float(costs[rows, sigma[rows]].sum())
    if not np.isfinite(primal):
        return Certificate(False, u, v, primal, float("nan"), float("inf"), "assignment uses a forbidden pair")
    u = np.asarray(u, dtype=float)
    v = np.asarray(v, dtype=float)
    if u.shape != (n_uavs,) or v.shape != (n_tasks,) or not (np.isfinite(u).all() and np.isfinite(v).all()):
        return Certificate(False, u, v, primal, float("nan"), float("inf"), "potentials have the wrong shape")
    if np.isnan(costs).any() or (costs == -np.inf).any():
        return Certificate(False, u, v, primal, float("nan"), float("inf"), "costs hold NaN or -inf")
    # In row blocks that stay in cache. A forbidden pair (c = inf) has slack inf and excess -inf,
    # so it constrains nothing, as it must.
    worst, least_slack = -np.inf, np.inf
    for lo in range(0, n_uavs, VERIFY_ROWS):
        block, u_block = costs[lo:lo + VERIFY_ROWS], u[lo:lo + VERIFY_ROWS, None]
        slack = block - u_block
        slack -= v[None, :]
        # the assigned pairs are tight up to rounding: check them here, then set them aside, so
        # the block's minimum is usually >= 0 and no search for negative slacks is needed
        local = np.flatnonzero(sigma[lo:lo + VERIFY_ROWS] >= 0)
        tasks = sigma[lo + local]
        tight = slack[local, tasks]
        if len(tight):
            bound = ROUNDING * (np.abs(block[local, tasks]) + np.abs(u_block[local, 0]) + np.abs(v[tasks]))
            worst = max(worst, float((-tight - bound).max()))
            least_slack = min(least_slack, float(tight.min()))
            slack[local, tasks] = np.inf
        low = float(slack.min())
        least_slack = min(least_slack, low)
        if low < 0:  # only a negative slack can exceed its rounding bound
            r, k = np.nonzero(slack < 0)
            bound = ROUNDING * (np.abs(block[r, k]) + np.abs(u_block[r, 0]) + np.abs(v[k]))
            worst = max(worst, float((-slack[r, k] - bound).max()))  # > 0: beyond what rounding explains
    violation = max(0.0, -least_slack)
    sign = v if n_uavs < n_tasks else u if n_uavs > n_tasks else np.zeros(0)
    if sign.size and float(sign.max()) > 0:
        worst = max(worst, float(sign.max()))
        violation = max(violation, float(sign.max()))
    dual = float(u.sum() + v.sum())
    if worst > 0:
        return Certificate(False, u, v, primal, dual, violation,
                           f"dual infeasible: a constraint is violated by {violation:.3g}")
    magnitude = float(np.abs(u).sum() + np.abs(v).sum() + np.abs(costs[rows, sigma[rows]]).sum())
    if abs(dual - primal) > GAP_RTOL * max(1.0, abs(primal)) + ROUNDING * (n_uavs + n_tasks) * magnitude:
        return Certificate(False, u, v, primal, dual, violation,
                           f"duality gap {primal - dual:.6g}: the assignment is not optimal")
    return Certificate(True, u, v, primal, dual, violation, "optimal: dual certificate verified")


def certify(costs: NDArray[np.float64], assignment: tuple[int | None, ...]) -> Certificate:
    """Compute potentials from the costs and assignment alone, then verify them."""
    costs = np.asarray(costs, dtype=float)
    found = potentials(costs, assignment)
    if found is None:
        sigma = _to_rows(costs, assignment)
        reason = ("not a complete assignment" if sigma is None
                  else "a negative alternating cycle exists: the assignment is not optimal")
        return Certificate(False, None, None, float("nan"), float("nan"), float("inf"), reason)
    return verify(costs, assignment, *found)
