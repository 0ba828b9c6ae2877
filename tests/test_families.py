"""gap and bottleneck: optima by enumeration, engine agreement, the independent checks, bad inputs."""

from __future__ import annotations

import itertools
import json
import math

import numpy as np
import pytest
from test_cli import assert_one_line_error, cli

import allocbench
from allocbench.certify.family_evidence import (
    certify_bottleneck,
    gap_lower_bound,
    koenig_cover,
    lagrangian_bound,
    verify_cover,
)
from allocbench.core.problem import Problem
from allocbench.families import ProblemData, check_solution
from allocbench.solvers import SOLVERS

GAP_EXACT = [n for n, s in SOLVERS.items() if s.kind == "exact" and s.supports("gap")]
GAP_HEURISTICS = [n for n, s in SOLVERS.items() if s.kind == "heuristic" and s.supports("gap")]
BOTTLENECK_EXACT = [n for n, s in SOLVERS.items() if s.kind == "exact" and s.supports("bottleneck")]


def gap_case(seed: int, m: int = 3, n: int = 7, tight: float = 0.8):
    rng = np.random.default_rng(seed)
    costs = rng.integers(10, 50, (m, n)).astype(float)
    weights = rng.integers(5, 25, (m, n)).astype(float)
    capacities = np.floor(tight * weights.sum(axis=1) / m)
    return costs, weights, capacities


def gap_brute(costs, weights, capacities):
    m, n = costs.shape
    best = math.inf
    for vector in itertools.product(range(m), repeat=n):
        a = np.array(vector)
        loads = np.bincount(a, weights=weights[a, np.arange(n)], minlength=m)
        if (loads <= capacities).all():
            best = min(best, float(costs[a, np.arange(n)].sum()))
    return best


def bottleneck_brute(costs):
    n_uavs, n_tasks = costs.shape
    best = None
    if n_uavs <= n_tasks:
        choices = itertools.permutations(range(n_tasks), n_uavs)
        pairs = lambda p: [(i, p[i]) for i in range(n_uavs)]  # noqa: E731
    else:
        choices = itertools.permutations(range(n_uavs), n_tasks)
        pairs = lambda p: [(p[j], j) for j in range(n_tasks)]  # noqa: E731
    for p in choices:
        flights = [costs[i, j] for i, j in pairs(p)]
        if not all(np.isfinite(flights)):
            continue
        key = (max(flights), sum(flights))
        best = key if best is None or key[0] < best[0] or (key[0] == best[0] and key[1] < best[1] - 1e-9) else best
    return best


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("solver", GAP_EXACT)
def test_gap_engines_find_the_enumerated_optimum(solver, seed):
    costs, weights, capacities = gap_case(seed)
    optimum = gap_brute(costs, weights, capacities)
    result = allocbench.solve(costs, solver=solver, problem="gap", weights=weights, capacities=capacities)
    if math.isinf(optimum):  # the ranges admit no assignment: the engines say so, nothing is proven
        assert result.status in ("infeasible", "error") and not result.proven
        return
    assert result.cost == pytest.approx(optimum, rel=1e-12)
    assert result.proven
    assert check_solution(ProblemData("gap", costs, weights, capacities), result.assignment).feasible
    assert result.lower_bound <= optimum + 1e-9


def test_gap_lower_bound_holds_and_is_certified():
    for seed in range(10):
        costs, weights, capacities = gap_case(seed, m=3, n=6)
        optimum = gap_brute(costs, weights, capacities)
        if math.isinf(optimum):
            continue
        bound = gap_lower_bound(costs, weights, capacities)
        assert bound.value <= optimum + 1e-9
        # any multipliers give a bound: the certificate does not depend on linprog being right
        for u in (np.zeros(3), np.full(3, 0.5), np.array([3.0, 0.0, 1.0])):
            assert lagrangian_bound(costs, weights, capacities, u) <= optimum + 1e-9


def test_gap_uav_with_no_task_and_infeasible_ranges():
    costs = np.array([[1.0, 1.0, 1.0], [50.0, 50.0, 50.0]])
    weights = np.ones((2, 3))
    result = allocbench.solve(costs, problem="gap", weights=weights, capacities=[3, 3])
    assert result.assignment == (0, 0, 0) and result.cost == 3 and result.proven  # UAV 1 flies nothing
    tight = allocbench.solve(costs, problem="gap", weights=weights, capacities=[1, 1])
    assert tight.status == "infeasible" and not tight.proven and math.isinf(tight.cost)


@pytest.mark.parametrize("solver", GAP_HEURISTICS)
def test_gap_heuristics_are_feasible_counted_and_reproducible(solver):
    costs, weights, capacities = gap_case(3, m=4, n=12, tight=1.0)
    budget = 1000 if SOLVERS[solver].requires else 3000  # another library's ask and tell: ms per candidate
    runs = [allocbench.solve(costs, solver=solver, problem="gap", weights=weights, capacities=capacities, seed=7,
                             budget=budget) for _ in range(2)]
    assert runs[0].assignment == runs[1].assignment and runs[0].cost == runs[1].cost
    assert runs[0].nfe <= budget
    if math.isfinite(runs[0].cost):
        checked = check_solution(ProblemData("gap", costs, weights, capacities), runs[0].assignment)
        assert checked.feasible and checked.cost == pytest.approx(runs[0].cost)
        assert runs[0].cost >= runs[0].lower_bound - 1e-9


def test_gap_tabu_reaches_the_optimum_on_small_cases():
    hits = tried = 0
    for seed in range(8):
        costs, weights, capacities = gap_case(seed, tight=0.9)
        optimum = gap_brute(costs, weights, capacities)
        if math.isinf(optimum):
            continue
        tried += 1
        result = allocbench.solve(costs, solver="gap-tabu", problem="gap", weights=weights, capacities=capacities,
                                  seed=0, budget=5000)
        hits += result.cost <= optimum * (1 + 1e-9)
    assert tried >= 4 and hits >= tried - 1


def test_gap_penalty_orders_infeasible_after_feasible():
    costs, weights, capacities = gap_case(1, tight=1.0)
    problem = Problem(costs, family="gap", weights=weights, capacities=capacities)
    rng = np.random.default_rng(0)
    vectors = rng.integers(0, 3, (500, 7))
    values = problem.evaluate_many(vectors)
    data = ProblemData("gap", costs, weights, capacities)
    feasible = np.array([check_solution(data, tuple(v)).feasible for v in vectors])
    assert feasible.any() and (~feasible).any()
    assert values[feasible].max() < values[~feasible].min()
    assert problem.log.best_cost == pytest.approx(values[feasible].min())


@pytest.mark.parametrize("shape", [(5, 5), (4, 6), (6, 4)])
@pytest.mark.parametrize("seed", range(4))
def test_bottleneck_solvers_match_enumeration(shape, seed):
    rng = np.random.default_rng(seed)
    costs = rng.integers(1, 12, shape).astype(float)  # small integers: many ties in the longest flight
    costs[rng.random(shape) < 0.15] = np.inf
    expected = bottleneck_brute(costs)
    if expected is None:
        pytest.skip("no complete assignment")
    for solver in BOTTLENECK_EXACT:
        result = allocbench.solve(costs, solver=solver, problem="bottleneck")
        assert (result.cost, result.total) == pytest.approx(expected), solver
        assert result.proven, (solver, result.message)


@pytest.mark.parametrize("seed", range(40))
def test_bottleneck_augmenting_search_equals_the_binary_search(seed):
    from allocbench.solvers.exact.bottleneck import bottleneck_value, bottleneck_value_bisect
    from allocbench.solvers.exact.bottleneck_kernel import minimax_threshold
    rng = np.random.default_rng(seed)
    shape = tuple(rng.integers(1, 30, 2))
    costs = rng.integers(0, 8, shape).astype(float) if seed % 2 else rng.uniform(0, 100, shape)
    costs[rng.random(shape) < 0.25] = np.inf
    served = costs if shape[0] <= shape[1] else costs.T
    value, match = minimax_threshold(np.ascontiguousarray(served))
    try:
        reference = bottleneck_value_bisect(costs)
        complete = matching_is_complete(costs)
    except ValueError:
        complete = False
    if not complete:
        assert value == np.inf
        with pytest.raises(ValueError, match="no complete assignment"):
            bottleneck_value(costs)
        return
    assert bottleneck_value(costs) == reference == value
    assert len(set(match.tolist())) == len(match) and all(served[i, j] <= value for i, j in enumerate(match))


def test_bottleneck_without_a_complete_assignment_is_refused():
    from allocbench.solvers.exact.bottleneck import bottleneck_value
    hall = np.array([[1.0, np.inf, 3.0], [2.0, np.inf, np.inf], [4.0, np.inf, np.inf]])  # rows 1, 2 share one column
    with pytest.raises(ValueError, match="no complete assignment"):
        bottleneck_value(hall)
    assert bottleneck_value(hall[:1]) == 1.0 and bottleneck_value(hall[:, [0, 2]].T) == 3.0


def matching_is_complete(costs):
    from allocbench.solvers.exact.bottleneck import matching_size
    return matching_size(np.isfinite(costs)) == min(costs.shape)


def test_bottleneck_certificate_refutes_worse_assignments():
    costs = np.array([[1.0, 9.0, 5.0], [9.0, 2.0, 5.0], [5.0, 9.0, 3.0]])
    assert certify_bottleneck(costs, (0, 1, 2)).proven
    worse_max = certify_bottleneck(costs, (2, 1, 0))  # longest 5: a 3 exists
    assert not worse_max.proven and "shorter than" in worse_max.message
    ties = np.array([[4.0, 4.0], [4.0, 1.0]])
    assert certify_bottleneck(ties, (0, 1)).proven        # max 4, total 5
    assert not certify_bottleneck(ties, (1, 0)).proven    # max 4, total 8: the tie-break fails
    allowed = costs < 5
    rows, cols, matched = koenig_cover(allowed)
    assert verify_cover(allowed, rows, cols, 4) == "" and matched == len(rows) + len(cols)
    assert verify_cover(allowed, rows[:0], cols[:0], 4) != ""


def test_bottleneck_heuristic_counts_and_ties_by_total():
    costs = np.array([[4.0, 4.0], [4.0, 1.0]])
    problem = Problem(costs, family="bottleneck")
    assert problem.evaluate([1, 0]) == 4.0 and problem.evaluate([0, 1]) == 4.0
    assert tuple(problem.log.best_tasks) == (0, 1) and problem.log.best_total == 5.0


def gap_doc(**changes):
    doc = {"name": "g", "problem": "gap", "uavs": [[0, 0], [0, 100]], "tasks": [[100, 0], [100, 100], [50, 50]],
           "ranges": [600, 600], "services": [0, 0, 10]}
    doc.update(changes)
    return doc


@pytest.mark.parametrize("change, pattern", [
    (dict(ranges=[-5, 600]), r"ranges\[0\]: must be > 0"),
    (dict(ranges=[600]), r"ranges: has 1 entries, expected one per UAV \(2\)"),
    (dict(ranges=[10, 10]), r"tasks\[0\]: no UAV can fly this task within its range"),
    (dict(services=[0, -1, 0]), r"services\[1\]: must be >= 0"),
    (dict(problem="tsp"), r"problem: unknown problem \"tsp\""),
    (dict(problem="lap"), r"ranges: belongs only to a coordinate gap instance"),
    (dict(ranges=None), r"ranges: expected a list"),
])
def test_bad_gap_instances_are_rejected_by_field(write_instance, change, pattern):
    doc = gap_doc(**change)
    path = write_instance(doc)
    proc = cli("solve", path)
    assert_one_line_error(proc, pattern)


@pytest.mark.parametrize("change, pattern", [
    (dict(weights=[[1, 2]]), r"weights: has 1 rows, expected one per UAV like costs \(2\)"),
    (dict(weights=[[1, 2], [1]]), r"weights\[1\]: expected a list of 2 numbers"),
    (dict(weights=[[1, -2], [1, 1]]), r"weights\[0\]\[1\]: must be >= 0"),
    (dict(capacities=[1]), r"capacities: has 1 entries"),
    (dict(capacities=[0.5, 0.5]), r"weights\[\*\]\[0\]: task 0 fits no UAV"),
    (dict(weights=None), r"weights: expected a list"),
])
def test_bad_matrix_gap_instances_are_rejected_by_field(write_instance, change, pattern):
    doc = {"name": "mg", "problem": "gap", "costs": [[1, 2], [3, 4]], "weights": [[1, 1], [1, 1]],
           "capacities": [2, 2], **change}
    proc = cli("solve", write_instance(doc))
    assert_one_line_error(proc, pattern)


def test_solve_cli_gap_and_bottleneck_defaults(write_instance):
    doc = {"name": "mg", "problem": "gap", "costs": [[1, 9, 9], [9, 1, 2]], "weights": [[2, 2, 2], [2, 2, 2]],
           "capacities": [2, 4]}
    out = json.loads(cli("solve", write_instance(doc), "--json").stdout)
    assert out["solver"] == "milp-cvxpy" and out["problem"] == "gap"
    assert out["assignment"] == [0, 1, 1] and out["cost"] == 4 and out["proven"] and out["lower_bound"] <= 4
    bdoc = {"name": "b", "problem": "bottleneck", "costs": [[4, 4], [4, 1]]}
    out = json.loads(cli("solve", write_instance(bdoc, "b.json"), "--json").stdout)
    assert out["solver"] == "bottleneck-threshold" and out["cost"] == 4 and out["total"] == 5 and out["proven"]
    refused = cli("solve", write_instance(bdoc, "b.json"), "--solver", "lsa")
    assert_one_line_error(refused, r"solver lsa does not solve problem 'bottleneck'")


@pytest.mark.parametrize("layout", ["corridor", "uniform"])
def test_generated_gap_instance_is_feasible_and_binds(tmp_path, layout):
    from allocbench.families import problem_data
    proc = cli("generate", "--layout", layout, "--problem", "gap", "--n-uavs", "4", "--n-tasks", "16",
               "--zones", "2", "--seed", "3", "--out", tmp_path)
    assert proc.returncode == 0, proc.stderr
    inst = allocbench.load_instance(proc.stdout.split()[0])
    assert inst.problem == "gap" and inst.generator["tightness"] == 0.8
    for model in ("euclidean", "fast", "exact"):
        data = problem_data(inst, model)
        result = allocbench.solve(data, time_limit_s=30)
        assert result.proven and check_solution(data, result.assignment).feasible
        nearest = data.costs.argmin(axis=0)  # every task on its cheapest UAV: the range must bind
        assert not check_solution(data, tuple(int(i) for i in nearest)).feasible


def test_gap_beyond_the_engines_is_bounds_only_not_a_failed_check(tmp_path):
    """Every engine stopped at its time limit: the sweep exits 0, says so, and never calls it optimal."""
    from allocbench.harness.sweep import SweepConfig, run_sweep
    folder = tmp_path / "in"
    proc = cli("generate", "--layout", "corridor", "--problem", "gap", "--n-uavs", "20", "--n-tasks", "200",
               "--zones", "3", "--seed", "23", "--out", folder)
    assert proc.returncode == 0, proc.stderr
    path = next(folder.glob("*.json"))
    doc = json.loads(path.read_text())
    path.write_text(json.dumps({**doc, "models": ["exact"]}))
    outcome = run_sweep(SweepConfig(instances=str(folder), out=str(tmp_path / "out"), runs=1, time_limit_s=1.0,
                                    solvers=("milp-cvxpy", "milp-ortools", "gap-tabu"), plots=False))
    assert outcome.problems == [] and len(outcome.unproven) == 1
    assert "never called optimal" in outcome.unproven[0]
    report = outcome.report.read_text()
    assert "0 of 1 instance x model optima are proven" in report and "gap at most" in report


def test_highs_rounding_residue_is_a_zero_gap():
    """HiGHS stopped at Optimal with mip_gap 1.86e-16 on this type C instance (Chu and Beasley's
    definition, 8 x 40): that is rounding, and the optimum is proven (SCIP agrees)."""
    rng = np.random.default_rng(8040)
    weights = rng.integers(5, 26, (8, 40)).astype(float)
    costs = rng.integers(10, 51, (8, 40)).astype(float)
    capacities = np.floor(0.8 * weights.sum(axis=1) / 8)
    results = [allocbench.solve(costs, solver=s, problem="gap", weights=weights, capacities=capacities,
                                time_limit_s=30) for s in ("milp-cvxpy", "milp-ortools")]
    assert [r.status for r in results] == ["optimal", "optimal"] and all(r.proven for r in results)
    assert results[0].cost == results[1].cost == 612
