"""Heuristics: the paper's worked examples, budgets, determinism, validity, and never beating the optimum."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import allocbench
from allocbench.solvers import SOLVERS
from allocbench.solvers.base import AssignmentProblem, assignment_cost
from allocbench.solvers.heuristics.memetic_de import EntryBudget, two_exchange
from allocbench.solvers.heuristics.paper_de import DEConfig, distinct_donors, rank_repair, run_paper_de

HEURISTICS = [name for name, spec in SOLVERS.items() if spec.kind == "heuristic" and spec.supports("lap")]


def budget_for(solver: str, budget: int) -> int:
    """The budget of a case, at most 1,321 for another library's optimizer: their ask and tell cost
    milliseconds per candidate, and these properties do not depend on the budget's size."""
    return min(budget, 1321) if SOLVERS[solver].requires else budget

PAPER_D = np.array([[9, 5, 3, 2, 3], [3, 5, 6, 7, 2], [3, 2, 8, 9, 6], [4, 1, 3, 7, 4], [3, 7, 8, 3, 1]], float)


def test_paper_fitness_example_is_22():
    # Section IV.A(6): x = [3 5 1 4 2] (1-based) on the 5 x 5 matrix D has fitness 3 + 2 + 3 + 7 + 7 = 22
    x = np.array([3, 5, 1, 4, 2]) - 1
    assert AssignmentProblem(PAPER_D).evaluate(x) == 22
    assert assignment_cost(PAPER_D, tuple(int(j) for j in x)) == 22


def test_paper_rank_repair_example():
    # Section IV.A(2): x_i1 = [3 5 1 4 2], x_i2 = [1 5 4 2 3], x_i3 = [4 1 2 3 5], F = 0.5
    x1, x2, x3 = (np.array(v, float) for v in ([3, 5, 1, 4, 2], [1, 5, 4, 2, 3], [4, 1, 2, 3, 5]))
    mutant = x3 + 0.5 * (x1 - x2)
    assert mutant.tolist() == [5, 1, 0.5, 4, 4.5]
    assert (rank_repair(mutant[None])[0] + 1).tolist() == [5, 2, 1, 3, 4]


def test_rank_repair_always_gives_permutations():
    rng = np.random.default_rng(0)
    ranks = rank_repair(rng.normal(size=(200, 9)).round(1))  # rounding forces ties
    assert (np.sort(ranks, axis=1) == np.arange(9)).all()


def test_donors_are_distinct_and_never_the_target():
    rng = np.random.default_rng(1)
    for size in (4, 5, 100):
        donors = distinct_donors(rng, size)
        target = np.arange(size)[:, None]
        assert (donors != target).all()
        assert (donors[:, 0] != donors[:, 1]).all() and (donors[:, 0] != donors[:, 2]).all()
        assert (donors[:, 1] != donors[:, 2]).all()


def test_donors_are_uniform():
    rng = np.random.default_rng(2)
    counts = np.zeros((3, 5))
    for _ in range(4000):
        donors = distinct_donors(rng, 5)
        for role in range(3):
            counts[role] += np.bincount(donors[:, role], minlength=5)
    # every index is a donor equally often in every role (each target excludes itself)
    expected = counts.sum(axis=1, keepdims=True) / 5
    assert np.abs(counts / expected - 1).max() < 0.03


def test_paper_de_counts_evaluations_like_algorithm_1():
    costs = np.random.default_rng(3).uniform(0, 10, (10, 10))
    problem = AssignmentProblem(costs, budget=20_000)
    run_paper_de(problem, np.random.default_rng(0))
    assert problem.evaluations == 20_000              # 100 initial + 199 generations of 100, counted by the problem
    result = allocbench.solve(costs, solver="paper-de", seed=0)
    assert result.nfe == 20_000 and 1 <= result.nfe_to_best <= result.nfe
    assert result.history[-1][:2] == (20_000, pytest.approx(result.cost))
    assert all(b[2] >= a[2] >= 0 for a, b in zip(result.history, result.history[1:]))  # time-stamped
    assert all(b[1] < a[1] and b[0] > a[0] for a, b in zip(result.history[:-2], result.history[1:-1]))


def test_paper_de_population_must_fit_the_budget():
    with pytest.raises(ValueError, match="smaller than the population"):
        run_paper_de(AssignmentProblem(np.ones((3, 3)), budget=50), np.random.default_rng(0), DEConfig())


@pytest.mark.parametrize("solver", HEURISTICS)
@pytest.mark.parametrize("shape", [(6, 6), (4, 7), (7, 4)])
def test_same_seed_same_result(solver, shape):
    costs = np.random.default_rng(4).uniform(0, 50, shape)
    budget = 300 if SOLVERS[solver].requires else 1000
    first = allocbench.solve(costs, solver=solver, seed=123, budget=budget)
    second = allocbench.solve(costs, solver=solver, seed=123, budget=budget)
    assert first.assignment == second.assignment and first.cost == second.cost
    assert first.nfe == second.nfe and [h[:2] for h in first.history] == [h[:2] for h in second.history]


@pytest.mark.parametrize("solver", [s for s in HEURISTICS if not SOLVERS[s].deterministic])
def test_different_seeds_explore_differently(solver):
    costs = np.random.default_rng(5).uniform(0, 50, (30, 30))
    results = {tuple(h[:2] for h in allocbench.solve(costs, solver=solver, seed=s, budget=1000).history)
               for s in range(4)}  # evaluations and costs only: the timestamps always differ
    assert len(results) > 1


@pytest.mark.parametrize("solver", HEURISTICS)
@pytest.mark.parametrize("budget", [100, 1000, 4321])
def test_budget_is_never_exceeded(solver, budget):
    costs = np.random.default_rng(6).uniform(0, 50, (12, 12))
    budget = budget_for(solver, budget)
    result = allocbench.solve(costs, solver=solver, seed=0, budget=budget)
    assert 1 <= result.nfe <= budget
    assert all(point[0] <= budget for point in result.history)


@settings(max_examples=25)
@given(st.integers(1, 9), st.integers(1, 9), st.integers(0, 2**31), st.sampled_from(HEURISTICS))
def test_valid_assignment_never_below_the_optimum(n_uavs, n_tasks, seed, solver):
    rng = np.random.default_rng(seed)
    costs = rng.uniform(0, 100, (n_uavs, n_tasks))
    result = allocbench.solve(costs, solver=solver, seed=seed, budget=500)
    optimum = allocbench.solve(costs, solver="lsa").cost
    used = [j for j in result.assignment if j is not None]
    assert len(result.assignment) == n_uavs and len(used) == len(set(used)) == min(n_uavs, n_tasks)
    assert result.cost == pytest.approx(assignment_cost(costs, result.assignment), rel=1e-12)
    assert result.cost >= optimum * (1 - 1e-12)
    assert result.proven == (result.cost <= optimum * (1 + 1e-9))


@pytest.mark.parametrize("solver", HEURISTICS)
def test_forbidden_pairs_are_avoided(solver):
    costs = np.full((6, 6), np.inf)
    np.fill_diagonal(costs, 5.0)
    costs[np.arange(6), (np.arange(6) + 1) % 6] = 1.0
    result = allocbench.solve(costs, solver=solver, seed=0, budget=5000)
    assert np.isfinite(result.cost) and result.status != "infeasible"


def test_memetic_local_search_reaches_a_two_exchange_local_optimum():
    # Hand-made: 4 UAVs whose identity assignment is poor; 2-exchange must end where no swap helps.
    costs = np.array([[9, 1, 8, 7], [1, 9, 7, 8], [8, 7, 9, 1], [7, 8, 1, 9]], float)
    perm, cost, local = two_exchange(costs, np.arange(4))
    assert local and cost == 4.0 and perm.tolist() == [1, 0, 3, 2]
    # a 3-cycle trap: no single swap improves, so the identity is already 2-exchange optimal
    trap = np.array([[1, 2, 0], [0, 1, 2], [2, 0, 1]], float)
    perm, cost, local = two_exchange(trap, np.arange(3))
    assert local and cost == 3.0 and perm.tolist() == [0, 1, 2]
    assert allocbench.solve(trap, "lsa").cost == 0.0  # while the optimum (a 3-cycle) is 0


def test_two_exchange_optimum_has_no_improving_swap_on_random_matrices():
    rng = np.random.default_rng(8)
    for _ in range(20):
        costs = rng.uniform(0, 1, (15, 15))
        perm, cost, local = two_exchange(costs, rng.permutation(15))
        assert local and cost == pytest.approx(costs[np.arange(15), perm].sum())
        for i in range(15):
            for j in range(i + 1, 15):
                delta = costs[i, perm[j]] + costs[j, perm[i]] - costs[i, perm[i]] - costs[j, perm[j]]
                assert delta >= -1e-12


def test_two_exchange_charges_its_deltas():
    budget = EntryBudget(budget_evals=100, size=10)
    two_exchange(np.random.default_rng(9).uniform(0, 1, (10, 10)), np.arange(10), budget)
    assert budget.used >= 45 * 4 and budget.used <= budget.limit


def test_user_callable_solver_through_the_api():
    def first_free(problem, rng):
        taken, out = set(), []
        for row in problem.costs:
            j = next(j for j in np.argsort(row) if j not in taken)
            taken.add(j)
            out.append(int(j))
        return out
    result = allocbench.solve([[1.0, 2.0], [1.0, 5.0]], solver=first_free)
    assert result.assignment == (0, 1) and result.cost == 6.0 and not result.proven
    assert result.nfe == 1 and result.read_costs  # the harness counted its one result and saw it read costs


def test_compiled_two_exchange_makes_the_numpy_loops_swaps():
    """The numba 2-exchange against the numpy loop it replaced: the same permutation, cost, local-
    optimum flag and entries charged, on random matrices with ties and with budgets that run out."""
    from allocbench.solvers.heuristics.memetic_de import two_exchange_numpy
    rng = np.random.default_rng(11)
    for trial in range(150):
        n = int(rng.integers(2, 20))
        costs = rng.uniform(0, 100, (n, n))
        if trial % 3 == 0:
            costs = np.round(costs / 10)  # many equal deltas: the first minimum must be the same one
        start = rng.permutation(n)
        evals = int(rng.integers(1, 100))
        compiled, numpy_loop = EntryBudget(evals, n), EntryBudget(evals, n)
        a = two_exchange(costs, start, compiled)
        b = two_exchange_numpy(costs, start, numpy_loop)
        assert np.array_equal(a[0], b[0]) and a[1] == b[1] and a[2] == b[2] and compiled.used == numpy_loop.used


def test_batched_two_exchange_makes_the_per_trial_swaps_under_one_budget():
    """memetic-de's generation polish (one compiled call for every trial) against the per-trial
    2-exchange it replaced, sharing one entry budget: the same permutations, costs and entries,
    also when the budget runs out in the middle of a trial or before one starts."""
    from allocbench.solvers.heuristics.two_exchange_kernel import two_exchange_batch
    rng = np.random.default_rng(12)
    for trial in range(60):
        n = int(rng.integers(2, 16))
        costs = rng.uniform(0, 100, (n, n))
        if trial % 3 == 0:
            costs = np.round(costs / 10)
        perms = np.array([rng.permutation(n) for _ in range(int(rng.integers(1, 8)))], dtype=np.int64)
        evals = int(rng.integers(1, 200))
        per_trial = EntryBudget(evals, n)
        expected = [two_exchange(costs, p, per_trial)[:2] for p in perms.copy()]
        first, step = n * (n - 1) // 2 * 4, (2 * (n - 2) + 1) * 4
        start = costs[np.arange(n)[None, :], perms].sum(axis=1)
        polished, spent = two_exchange_batch(costs, perms, start, 1e-12, 0, evals * n, first, step)
        for (perm, cost), got, got_cost in zip(expected, perms, polished):
            assert np.array_equal(perm, got) and cost == pytest.approx(got_cost, rel=1e-12)
        assert int(spent.sum()) == per_trial.used


def test_memetic_de_counts_every_trial_and_repeats_with_the_seed():
    costs = np.random.default_rng(13).uniform(0, 10, (12, 12))
    a = allocbench.solve(costs, "memetic-de", seed=5, budget=3000)
    b = allocbench.solve(costs, "memetic-de", seed=5, budget=3000)
    assert a.assignment == b.assignment and a.cost == b.cost and a.nfe == b.nfe <= 3000
    assert a.cost >= allocbench.solve(costs, "lsa").cost - 1e-9
