"""The GAP frontier: published files converted, Lagrangian bounds certified, zero-gap proofs."""

from __future__ import annotations

import itertools
import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from test_cli import assert_one_line_error, cli

import allocbench
from allocbench.certify.family_evidence import gap_lower_bound, knapsack_lagrangian_bound
from allocbench.families import problem_data
from allocbench.instances.instance_file import load_instance
from allocbench.instances.orlib import convert_gap_path
from allocbench.solvers.exact.gap_lagrangian import _Relaxation, fixed_pairs, lp_assignment_duals, subgradient

ROOT = Path(__file__).resolve().parent.parent
GAP_HARD = ROOT / "data" / "gap-hard"


def small_gap(seed: int, m: int = 3, n: int = 7, tight: float = 0.9, integral: bool = True):
    rng = np.random.default_rng(seed)
    costs = rng.integers(10, 50, (m, n)).astype(float)
    weights = rng.integers(5, 25, (m, n)).astype(float)
    if not integral:
        weights = weights + rng.uniform(0, 1, (m, n))
    capacities = np.floor(tight * weights.sum(axis=1) / m)
    return costs, weights, capacities


def enumerated(costs, weights, capacities):
    """(least cost, every feasible assignment with its cost) by enumeration."""
    m, n = costs.shape
    found = []
    for vector in itertools.product(range(m), repeat=n):
        a = np.array(vector)
        loads = np.bincount(a, weights=weights[a, np.arange(n)], minlength=m)
        if (loads <= capacities).all():
            found.append((float(costs[a, np.arange(n)].sum()), a))
    return min((c for c, _ in found), default=math.inf), found


def published_numbers(path: Path) -> list[int]:
    return [int(token) for token in path.read_text().split()]


def test_a_converted_file_is_the_published_instance(tmp_path):
    source = GAP_HARD / "instances" / "chu1997" / "d05100"
    written, errors = convert_gap_path(source, tmp_path, None, values=GAP_HARD / "values.csv")
    assert errors == [] and [p.name for p in written] == ["d05100.json"]
    numbers = published_numbers(source)
    m, n = numbers[:2]
    document = json.loads(written[0].read_text())
    assert np.array_equal(np.array(document["costs"]).ravel(), numbers[2:2 + m * n])
    assert np.array_equal(np.array(document["weights"]).ravel(), numbers[2 + m * n:2 + 2 * m * n])
    assert document["capacities"] == numbers[2 + 2 * m * n:]
    generator = document["generator"]
    assert (generator["type"], generator["set"], generator["published_optimum"]) == ("d", "chu1997", 6353)
    assert document["reference"][0]["best"] == 6353
    data = problem_data(load_instance(written[0]), "matrix")
    assert data.shape == (5, 100)


def test_the_whole_folder_converts_with_every_published_value(tmp_path):
    out = tmp_path / "frontier"
    proc = cli("convert-gap", GAP_HARD / "instances", "--values", GAP_HARD / "values.csv", "--to", out)
    assert proc.returncode == 0, proc.stderr
    files = sorted(out.glob("*.json"))
    assert len(files) == 117
    open_ones = [f.stem for f in files if json.loads(f.read_text())["generator"]["published_status"] != "optimal"]
    assert len(open_ones) == 8  # 7 open and d401600, closed by its bound but without a stated optimum
    e = json.loads((out / "e801600.json").read_text())
    assert (len(e["costs"]), len(e["costs"][0]), e["generator"]["published_optimum"]) == (80, 1600, 176820)
    d = json.loads((out / "d201600.json").read_text())
    assert "not proven optimal" in d["reference"][0]["source"] and d["reference"][0]["best"] == 97825


def test_a_bad_file_in_a_folder_is_reported_and_the_others_are_converted(tmp_path):
    folder = tmp_path / "in"
    folder.mkdir()
    shutil.copy(GAP_HARD / "instances" / "chu1997" / "c05100", folder / "c05100")
    (folder / "broken").write_text("2 3\n1 2 3\n")
    (folder / "README.md").write_text("not data\n")
    proc = cli("convert-gap", folder, "--sense", "min", "--to", tmp_path / "out")
    assert proc.returncode == 2
    assert (tmp_path / "out" / "c05100.json").exists()
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "broken" in lines[0] and "Traceback" not in proc.stderr


@pytest.mark.parametrize("values, pattern", [
    ("instance,optimum\nc05100,x\n", r"--values: .*line 2: optimum: expected a number, got 'x'"),
    ("name,optimum\nc05100,1\n", r"--values: .*'instance' column"),
    ("instance,optimum\nother,1\n", r"c05100: --values: values\.csv has no row for instance 'c05100'"),
])
def test_bad_published_values_are_one_line_errors(tmp_path, values, pattern):
    (tmp_path / "values.csv").write_text(values)
    source = GAP_HARD / "instances" / "chu1997" / "c05100"
    proc = cli("convert-gap", source, "--sense", "min", "--values", tmp_path / "values.csv", "--to", tmp_path / "o")
    assert_one_line_error(proc, pattern)


def test_a_file_without_a_sense_is_refused(tmp_path):
    proc = cli("convert-gap", GAP_HARD / "instances" / "chu1997" / "c05100", "--to", tmp_path)
    assert_one_line_error(proc, r"c05100: sense: not given \(--sense\) and not in --values")


@pytest.mark.parametrize("seed", range(6))
def test_the_lagrangian_bound_lies_between_the_lp_bound_and_the_optimum(seed):
    costs, weights, capacities = small_gap(seed)
    optimum, _ = enumerated(costs, weights, capacities)
    assert math.isfinite(optimum)
    lp = gap_lower_bound(costs, weights, capacities).value
    duals, lp_value = lp_assignment_duals(costs, weights, capacities)
    assert lp == pytest.approx(lp_value, rel=1e-7)
    at_duals = knapsack_lagrangian_bound(costs, weights, capacities, duals)
    relaxed = subgradient(costs, weights, capacities, duals, 200)
    best = knapsack_lagrangian_bound(costs, weights, capacities, relaxed.multipliers)
    # integral knapsacks: the bound at the LP duals is already at least the LP bound (Geoffrion 1974)
    assert lp - 1e-6 <= at_duals <= best + 1e-9
    assert best <= optimum + 1e-9
    if relaxed.incumbent is not None:
        assert relaxed.incumbent_cost >= optimum


@settings(max_examples=40, deadline=None)
@given(case=st.integers(0, 7), seed=st.integers(0, 10 ** 6), spread=st.floats(0.0, 60.0))
def test_any_multipliers_give_a_bound_no_higher_than_the_optimum(case, seed, spread):
    costs, weights, capacities = small_gap(case, m=3, n=6)  # cases 0-7 are feasible
    optimum, _ = enumerated(costs, weights, capacities)
    assert math.isfinite(optimum)
    u = np.random.default_rng(seed).normal(20.0, spread + 1e-9, costs.shape[1])
    assert knapsack_lagrangian_bound(costs, weights, capacities, u) <= optimum + 1e-9


def test_fractional_weights_fall_back_to_the_lp_bound():
    costs, weights, capacities = small_gap(3, integral=False)
    lp = gap_lower_bound(costs, weights, capacities).value
    duals, _ = lp_assignment_duals(costs, weights, capacities)
    assert knapsack_lagrangian_bound(costs, weights, capacities, duals) == pytest.approx(lp, rel=1e-7)
    assert not _Relaxation(costs, weights, capacities).exact


def test_the_certifier_refuses_malformed_multipliers():
    costs, weights, capacities = small_gap(1)
    assert knapsack_lagrangian_bound(costs, weights, capacities, np.zeros(3)) == -math.inf
    assert knapsack_lagrangian_bound(costs, weights, capacities, np.full(7, np.nan)) == -math.inf


@pytest.mark.parametrize("seed", range(4))
def test_reduced_cost_fixing_removes_only_pairs_of_no_cheaper_solution(seed):
    costs, weights, capacities = small_gap(seed)
    optimum, solutions = enumerated(costs, weights, capacities)
    duals, _ = lp_assignment_duals(costs, weights, capacities)
    relaxed = subgradient(costs, weights, capacities, duals, 100)
    cutoff = optimum + 3  # pretend the incumbent were 3 worse: every optimal pair must survive
    fixed = fixed_pairs(costs, weights, capacities, relaxed.multipliers, cutoff)
    for cost, a in solutions:
        if cost < cutoff:
            assert not fixed[a, np.arange(len(a))].any()


def test_compiled_and_numpy_knapsacks_agree_bit_for_bit(converted):
    data = problem_data(load_instance(converted("d10200")), "matrix")
    relaxation = _Relaxation(data.costs, data.weights, data.capacities)
    u = lp_assignment_duals(data.costs, data.weights, data.capacities)[0]
    u = u + np.random.default_rng(7).normal(0, 3, u.shape)
    numpy_path, compiled_path = relaxation.evaluate(u, compiled=False), relaxation.evaluate(u)
    assert numpy_path[0] == compiled_path[0]
    assert np.array_equal(numpy_path[1], compiled_path[1]) and np.array_equal(numpy_path[2], compiled_path[2])


@pytest.fixture(scope="module")
def converted(tmp_path_factory):
    """The instance file of a published problem, converted once per module with its values."""
    folder = tmp_path_factory.mktemp("gap-frontier")

    def path_of(name: str) -> Path:
        target = folder / f"{name}.json"
        if not target.exists():
            source = next((GAP_HARD / "instances").rglob(name))
            convert_gap_path(source, folder, None, values=GAP_HARD / "values.csv")
        return target
    return path_of


@pytest.mark.parametrize("engine", ["highs", "cpsat"])
@pytest.mark.parametrize("seed", range(5))
def test_gap_lagrange_proves_the_enumerated_optimum(engine, seed):
    costs, weights, capacities = small_gap(seed, tight=0.85)
    optimum, _ = enumerated(costs, weights, capacities)
    result = allocbench.solve(costs, solver=f"gap-lagrange[engine={engine}]", problem="gap", weights=weights,
                              capacities=capacities)
    if math.isinf(optimum):  # seed 1 at this tightness: no assignment fits
        assert (result.status, result.cost) == ("infeasible", math.inf)
        return
    assert (result.status, result.proven, result.cost) == ("optimal", True, optimum)
    assert result.lower_bound <= optimum + 1e-9


def test_gap_lagrange_says_infeasible_where_no_assignment_fits():
    costs, weights, capacities = small_gap(1, tight=0.5)
    assert enumerated(costs, weights, capacities)[0] == math.inf
    result = allocbench.solve(costs, solver="gap-lagrange", problem="gap", weights=weights, capacities=capacities)
    assert result.status == "infeasible" and result.cost == math.inf


@pytest.mark.parametrize("name, optimum", [("gap1-0", 261), ("gap12-4", 945), ("c05100", 1931), ("a10200", 2623)])
def test_published_optima_are_proven_at_zero_gap(name, optimum, converted):
    data = problem_data(load_instance(converted(name)), "matrix")
    result = allocbench.solve(data, solver="gap-lagrange", time_limit_s=120)
    assert (result.status, result.proven, result.cost) == ("optimal", True, optimum)
    assert result.lower_bound <= optimum
    # the certified bound in the record is the best of the LP bound and the recomputed Lagrangian one
    assert result.lower_bound >= gap_lower_bound(data.costs, data.weights, data.capacities).value


def test_a_heuristic_at_the_rounded_bound_is_proven_for_integral_costs(converted):
    data = problem_data(load_instance(converted("a10200")), "matrix")  # LP bound 2623 = the optimum
    result = allocbench.solve(data, solver="gap-tabu", seed=1)
    assert result.cost >= 2623
    assert result.proven == (result.cost == 2623)


def test_gap_anneal_is_counted_reproducible_and_the_same_compiled_or_not(converted):
    from allocbench.core.problem import Problem
    from allocbench.solvers.heuristics.gap_anneal import gap_anneal
    data = problem_data(load_instance(converted("c05100")), "matrix")
    first = allocbench.solve(data, solver="gap-anneal", seed=11, budget=3000)
    again = allocbench.solve(data, solver="gap-anneal", seed=11, budget=3000)
    assert first.assignment == again.assignment and first.nfe == again.nfe <= 3000
    assert first.status == "feasible" and first.cost >= 1931
    runs = []
    for compiled in (True, False):
        problem = Problem.from_data(data, budget=300)
        runs.append(tuple(gap_anneal(problem, np.random.default_rng(5), compiled=compiled)))
    assert runs[0] == runs[1]


@pytest.mark.parametrize("solver, message", [
    ("gap-anneal[penalty_low=2]", r"gap-anneal: need 0 < penalty_low <= 1 <= penalty_high, got 2\.0 and 10\.0"),
    ("gap-anneal[end_temperature=1,start_temperature=0.5]", r"need 0 < end_temperature <= start_temperature"),
    ("gap-anneal[candidates=0]", r"gap-anneal: candidates must be at least 1, got 0"),
    ("gap-lagrange[iterations=0]", r"gap-lagrange: iterations must be at least 1, got 0"),
    ("gap-lagrange[engine=glpk]", r"engine"),
])
def test_bad_parameters_of_the_frontier_solvers_are_one_line_errors(solver, message):
    instance = ROOT / "instances" / "gap-frontier" / "c05100.json"
    assert_one_line_error(cli("solve", instance, "--solver", solver), message)


def test_a_published_type_is_its_own_source_and_the_committed_report_has_the_frontier_section():
    from allocbench.analysis.profiles import source_of
    labels = {source_of(load_instance(p)) for p in sorted((ROOT / "instances" / "gap-frontier").glob("*.json"))}
    assert labels == {f"gap or-library type {t}" for t in "ABCDE"}
    report = (ROOT / "reports" / "main" / "report.md").read_text()
    section = report.split("### The published GAP instances, per type and size", 1)[1].split("\n## ", 1)[0]
    rows = [line.split(" | ") for line in section.splitlines() if line[:4] in {f"| {t} " for t in "ABCDE"}]
    summary = [r for r in rows if r[3].count(" of ") == 1 and r[4].count(" of ") == 1]
    assert sorted(r[0][2] for r in summary) == list("ABCDE")
    for row in summary:
        proven, instances = map(int, row[3].split(" of "))
        equal, of = map(int, row[4].split(" of "))
        assert proven <= instances and of == proven and equal == proven  # every proof is the published optimum


def test_gap_anneal_under_a_time_limit_does_not_depend_on_the_clock(converted):
    data = problem_data(load_instance(converted("d05100")), "matrix")
    runs = {allocbench.solve(data, solver="gap-anneal", seed=3, budget=4000, time_limit_s=limit).assignment
            for limit in (0.5, 30.0, None)}
    assert len(runs) == 1
