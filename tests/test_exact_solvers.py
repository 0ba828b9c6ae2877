"""One table of cases run against every exact solver (after scipy's test_linear_assignment.py),
brute force on small instances, cross-solver agreement, and the certificate's independence."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

import allocbench
from allocbench.certify.certificate import certify, potentials, verify
from allocbench.solvers import SOLVERS
from allocbench.solvers.base import InfeasibleError, check_cost_matrix

EXACT = [name for name, spec in SOLVERS.items() if spec.kind == "exact" and spec.supports("lap")]
INF = math.inf

# (name, costs, optimum, one optimal assignment or None when ties make it ambiguous)
CASES = [
    ("square", [[400, 150, 400], [400, 450, 600], [300, 225, 300]], 850, (1, 0, 2)),
    ("wide", [[10, 23, 17, 42], [13, 21, 10, 11]], 20, (0, 2)),
    ("tall", [[10, 13], [23, 21], [17, 10], [42, 11]], 20, (0, None, 1, None)),
    ("ties", [[1, 1, 1], [1, 1, 1], [1, 1, 1]], 3, None),
    ("inf entries", [[INF, 2, 7], [3, INF, 1], [4, 5, INF]], 2 + 1 + 4, (1, 2, 0)),
    ("inf rectangular", [[INF, 1, INF, 9], [2, INF, INF, 3]], 3, (1, 0)),
    ("one by one", [[3.5]], 3.5, (0,)),
    ("integers", [[4, 1, 3], [2, 0, 5], [3, 2, 2]], 5, (1, 0, 2)),
    ("floats", [[0.25, 1.5], [0.75, 0.125]], 0.375, (0, 1)),
    ("negative", [[-1.0, -5.0], [-3.0, -2.0]], -8.0, (1, 0)),
    ("12th significant digit", [[1.00000000002, 1.00000000001], [1.00000000001, 1.00000000003]],
     2.00000000002, (1, 0)),
]


def assert_optimal(result, costs, optimum, assignment):
    assert result.status == "optimal", result.message
    assert result.proven, result.message
    assert result.cost == pytest.approx(optimum, rel=1e-14, abs=1e-14)
    if assignment is not None:
        assert result.assignment == assignment
    used = [j for j in result.assignment if j is not None]
    assert len(used) == len(set(used)) == min(np.shape(costs))


@pytest.mark.parametrize("solver", EXACT)
@pytest.mark.parametrize("name, costs, optimum, assignment", CASES, ids=[c[0] for c in CASES])
def test_case_table(solver, name, costs, optimum, assignment):
    assert_optimal(allocbench.solve(costs, solver=solver), costs, optimum, assignment)


@pytest.mark.parametrize("solver", EXACT + ["paper-de", "memetic-de", "greedy", "random-search"])
def test_infeasible_is_a_clear_error(solver):
    costs = [[1, INF, INF], [2, INF, INF], [INF, 3, 4]]  # tasks 0 can take one of UAVs 0/1 only
    with pytest.raises(InfeasibleError, match="cost matrix is infeasible: no complete assignment exists"):
        allocbench.solve(costs, solver=solver)


@pytest.mark.parametrize("costs, match", [
    ([[1, INF], [2, INF]], "task 1 cannot be reached by any UAV"),
    ([[INF, INF, INF], [1, 2, 3]], "UAV 0 can reach no task"),
    ([[1, float("nan")]], r"NaN at \[0, 1\]"),
    ([[1, -INF]], r"-inf at \[0, 1\]"),
    ([[]], "must be 2-D and non-empty"),
    ([1, 2, 3], "must be 2-D and non-empty"),
    ([[1, 2], [3]], "must be a rectangular 2-D array of numbers"),
    ([[1, "x"]], "must be a rectangular 2-D array of numbers"),
])
def test_bad_matrices_rejected(costs, match):
    with pytest.raises(ValueError, match=match):
        check_cost_matrix(costs)


def test_none_means_forbidden_like_inf():
    result = allocbench.solve([[None, 2.0], [1.0, 5.0]], solver="lsa")
    assert result.assignment == (1, 0) and result.cost == 3.0 and result.proven


def brute_force(costs):
    n, m = costs.shape
    if n <= m:
        return min(sum(costs[i, p[i]] for i in range(n)) for p in itertools.permutations(range(m), n))
    return min(sum(costs[p[j], j] for j in range(m)) for p in itertools.permutations(range(n), m))


@pytest.mark.parametrize("shape", [(4, 4), (5, 5), (6, 6), (3, 5), (5, 3), (6, 2)])
def test_lsa_against_brute_force(shape):
    rng = np.random.default_rng(sum(shape) * 1009)
    for _ in range(5):
        costs = rng.integers(0, 20, shape).astype(float)
        costs[rng.random(shape) < 0.15] = INF
        try:
            check_cost_matrix(costs)
        except InfeasibleError:
            continue
        result = allocbench.solve(costs, solver="lsa")
        assert result.proven and result.cost == pytest.approx(brute_force(costs))


def test_all_exact_solvers_agree_on_200_random_instances():
    rng = np.random.default_rng(12342309)
    for trial in range(200):
        n, m = rng.integers(1, 9, 2)
        costs = rng.uniform(0, 100, (n, m))
        if trial % 3 == 0:
            costs = np.round(costs)        # ties
        if trial % 4 == 1:
            costs[rng.random((n, m)) < 0.2] = INF
        try:
            check_cost_matrix(costs)
        except InfeasibleError:
            continue
        values = {}
        for solver in EXACT:
            result = allocbench.solve(costs, solver=solver)
            assert result.proven, (solver, trial, result.message)
            values[solver] = result.cost
        lo, hi = min(values.values()), max(values.values())
        assert hi - lo <= 1e-9 * max(1, abs(lo)), (trial, values)


# -- the certificate ------------------------------------------------------------------------

def test_certificate_accepts_the_optimum_and_rejects_every_one_swap_neighbour():
    rng = np.random.default_rng(5)
    costs = rng.uniform(0, 10, (7, 7))
    best = allocbench.solve(costs, solver="lsa")
    cert = certify(costs, best.assignment)
    assert cert.proven and cert.dual_value == pytest.approx(best.cost, rel=1e-12)
    assert (cert.u[:, None] + cert.v[None, :] <= costs + 1e-12).all()
    rejected = 0
    for i, j in itertools.combinations(range(7), 2):
        swapped = list(best.assignment)
        swapped[i], swapped[j] = swapped[j], swapped[i]
        if allocbench.solvers.base.assignment_cost(costs, tuple(swapped)) > best.cost + 1e-12:
            assert not certify(costs, tuple(swapped)).proven
            rejected += 1
    assert rejected == 21


@pytest.mark.parametrize("shape", [(4, 7), (7, 4)])
def test_certificate_rectangular_duals_have_the_right_signs(shape):
    rng = np.random.default_rng(11)
    costs = rng.uniform(0, 10, shape)
    best = allocbench.solve(costs, solver="lsa")
    cert = certify(costs, best.assignment)
    assert cert.proven
    if shape[0] < shape[1]:
        unserved = sorted(set(range(shape[1])) - set(best.assignment))
        assert (cert.v <= 1e-12).all() and np.allclose(cert.v[unserved], 0)
    else:
        idle = [i for i, j in enumerate(best.assignment) if j is None]
        assert (cert.u <= 1e-12).all() and np.allclose(cert.u[idle], 0)
    # a suboptimal rectangular assignment: move one UAV to a worse free task / idle a better UAV
    worse = list(best.assignment)
    if shape[0] < shape[1]:
        free = [j for j in range(shape[1]) if j not in worse]
        i = int(np.argmin([costs[i, worse[i]] for i in range(shape[0])]))
        worse[i] = max(free, key=lambda j: costs[i, j])
    else:
        i_idle = next(i for i, j in enumerate(worse) if j is None)
        i_busy = next(i for i, j in enumerate(worse) if j is not None and costs[i_idle, j] > costs[i, j])
        worse[i_idle], worse[i_busy] = worse[i_busy], None
    assert not certify(costs, tuple(worse)).proven


def test_verify_rejects_forged_potentials():
    costs = np.array([[4.0, 1.0], [2.0, 3.0]])
    assert verify(costs, (1, 0), np.array([1.0, 2.0]), np.array([0.0, 0.0])).proven
    # claims a dual value equal to a worse assignment's cost: infeasible somewhere
    forged = verify(costs, (0, 1), np.array([4.0, 3.0]), np.array([0.0, 0.0]))
    assert not forged.proven and "dual infeasible" in forged.message
    # feasible but too small: a duality gap
    gap = verify(costs, (0, 1), np.array([1.0, 2.0]), np.array([0.0, 0.0]))
    assert not gap.proven and "duality gap" in gap.message


def test_potentials_return_none_for_a_non_optimal_assignment():
    costs = np.array([[1.0, 2.0], [2.0, 1.0]])
    assert potentials(costs, (1, 0)) is None
    assert potentials(costs, (0, 1)) is not None


def test_certificate_is_independent_of_solvers():
    import ast
    import inspect

    import allocbench.certify.certificate as module
    tree = ast.parse(inspect.getsource(module))
    imported = {alias.name for node in ast.walk(tree) if isinstance(node, (ast.Import, ast.ImportFrom))
                for alias in node.names} | {node.module for node in ast.walk(tree)
                                            if isinstance(node, ast.ImportFrom) and node.module}
    assert not any(name and ("solver" in name or "scipy" in name or "ortools" in name or "cvxpy" in name)
                   for name in imported), imported


def test_scaled_ortools_reports_when_its_optimum_is_not_the_float_optimum():
    # Two assignments whose costs differ by less than OR-Tools' integer resolution after scaling:
    # the re-scored result must either be proven (it found the float optimum) or say it is not.
    base = 1e12
    costs = np.array([[base, base + 1e-3], [base + 1e-3, base + 3e-3]])
    result = allocbench.solve(costs, solver="ortools-lsa")
    if result.proven:
        assert result.cost == pytest.approx(allocbench.solve(costs, solver="lsa").cost, rel=0, abs=1e-6)
    else:
        assert "not optimal" in result.message or "infeasible" in result.message


@pytest.mark.parametrize("seed, shape", [(0, (250, 250)), (1, (220, 300)), (2, (300, 240)), (3, (60, 60))])
def test_compiled_potentials_prove_every_optimum_and_reject_a_perturbed_one(seed, shape):
    """The compiled search (numba SPFA) against the numpy Bellman-Ford rounds: both potentials
    verify the LSA optimum, agree to rounding, and no potentials prove a worsened assignment."""
    from scipy.optimize import linear_sum_assignment
    rng = np.random.default_rng(seed)
    a, b = rng.uniform(0, 1000, (shape[0], 2)), rng.uniform(0, 1000, (shape[1], 2))
    costs = np.hypot(a[:, None, 0] - b[None, :, 0], a[:, None, 1] - b[None, :, 1])
    costs[rng.random(shape) < 0.05] = np.inf  # forbidden pairs
    costs[0, :] = np.where(np.isinf(costs[0]), 1e6, costs[0])  # keep it feasible
    rows, cols = linear_sum_assignment(np.where(np.isinf(costs), 1e12, costs))
    assignment = [None] * shape[0]
    for i, j in zip(rows, cols):
        assignment[i] = int(j)
    assignment = tuple(assignment)
    compiled, numpy_rounds = potentials(costs, assignment, compiled=True), potentials(costs, assignment, compiled=False)
    assert verify(costs, assignment, *compiled).proven and verify(costs, assignment, *numpy_rounds).proven
    np.testing.assert_allclose(compiled[1], numpy_rounds[1], rtol=0, atol=1e-9 * np.abs(costs[np.isfinite(costs)]).max())
    served = [i for i, j in enumerate(assignment) if j is not None]
    for i, k in zip(served[:5], served[5:10]):  # swapping two UAVs' tasks: never proven
        worse = list(assignment)
        worse[i], worse[k] = worse[k], worse[i]
        if np.isfinite(costs[i, worse[i]]) and np.isfinite(costs[k, worse[k]]) and \
                costs[i, worse[i]] + costs[k, worse[k]] > costs[i, assignment[i]] + costs[k, assignment[k]] + 1e-6:
            assert potentials(costs, tuple(worse), compiled=True) is None
            assert not certify(costs, tuple(worse)).proven


@pytest.mark.parametrize("seed, shape, high", [(4, (300, 300), 5), (5, (240, 320), 3), (6, (320, 250), 50),
                                               (7, (600, 600), 1000)])
def test_compiled_potentials_on_ties_and_wrong_assignments(seed, shape, high):
    """Integer costs with many ties (degenerate duals) and a larger matrix: the compiled search
    (constraint generation with parent-cycle detection) proves the optimum, agrees with the numpy
    rounds, and refutes a random permutation and a rotation of three tasks."""
    from scipy.optimize import linear_sum_assignment
    rng = np.random.default_rng(seed)
    costs = rng.integers(0, high, shape).astype(float)
    rows, cols = linear_sum_assignment(costs)
    assignment = [None] * shape[0]
    for i, j in zip(rows, cols):
        assignment[i] = int(j)
    assignment = tuple(assignment)
    compiled, numpy_rounds = potentials(costs, assignment, compiled=True), potentials(costs, assignment, compiled=False)
    assert verify(costs, assignment, *compiled).proven
    np.testing.assert_allclose(compiled[1], numpy_rounds[1], rtol=0, atol=1e-9 * high)
    served = [i for i, j in enumerate(assignment) if j is not None]
    shuffled = list(assignment)
    picked = rng.permutation(served)
    for a, b in zip(served, picked):
        shuffled[a] = assignment[b]
    if costs[served, [shuffled[i] for i in served]].sum() > costs[served, [assignment[i] for i in served]].sum():
        assert potentials(costs, tuple(shuffled), compiled=True) is None
    for start in range(0, 30, 3):
        a, b, c = served[start:start + 3]
        rotated = list(assignment)
        rotated[a], rotated[b], rotated[c] = assignment[b], assignment[c], assignment[a]
        worse = costs[[a, b, c], [rotated[a], rotated[b], rotated[c]]].sum() > \
            costs[[a, b, c], [assignment[a], assignment[b], assignment[c]]].sum() + 1e-9
        if worse:
            assert potentials(costs, tuple(rotated), compiled=True) is None
            assert not certify(costs, tuple(rotated)).proven


@pytest.mark.parametrize("passes", [0, 1])
def test_the_dense_fallback_finds_the_same_potentials(monkeypatch, passes):
    """After MAX_PASSES rounds of constraint generation the dense search finishes: same labels,
    and it refutes a rotated (worse) assignment on its own."""
    from scipy.optimize import linear_sum_assignment

    import allocbench.certify.certificate_kernel as kernel
    rng = np.random.default_rng(14)
    costs = rng.uniform(0, 1, (300, 300))
    sigma = linear_sum_assignment(costs)[1].astype(np.int64)
    own = costs[np.arange(300), sigma]
    generated = kernel.spfa_potentials(costs, sigma, own, 3.5e-15)
    monkeypatch.setattr(kernel, "MAX_PASSES", passes)
    fallback = kernel.spfa_potentials(costs, sigma, own, 3.5e-15)
    np.testing.assert_allclose(fallback, generated, rtol=0, atol=1e-12)
    rotated = sigma.copy()
    rotated[[0, 1, 2]] = sigma[[1, 2, 0]]
    if costs[[0, 1, 2], rotated[:3]].sum() > own[:3].sum() + 1e-9:
        assert kernel.spfa_potentials(costs, rotated, costs[np.arange(300), rotated], 3.5e-15) is None
