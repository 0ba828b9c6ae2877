"""The harness's compiled counted evaluation against Problem.evaluate_many, and paper-de's compiled
generations against its numpy loop: the same counts, records, refusals and runs."""

from __future__ import annotations

import zlib

import numpy as np
import pytest

from allocbench.core.counted_kernel import count_batch
from allocbench.core.problem import BudgetExhausted, Problem, TimeLimitReached
from allocbench.solvers.heuristics.paper_de import DEConfig, run_paper_de


def _batches(rng, n_uavs, n_tasks, count):
    """Random valid lap assignments of a shape: a permutation's head, idle UAVs as -1."""
    size = max(n_uavs, n_tasks)
    for _ in range(count):
        perms = np.argsort(rng.random((int(rng.integers(1, 30)), size)), axis=1)[:, :n_uavs]
        yield np.where(perms < n_tasks, perms, -1)


def _log_of(problem):
    log = problem.log
    return (log.used, log.best_value, log.best_cost, log.best_total, log.nfe_to_best,
            None if log.best_tasks is None else tuple(log.best_tasks), [tuple(h[:2]) for h in log.history])


def _same_log(a, b):
    """Equal logs, costs bit for bit (the compiled counter sums a row as numpy does)."""
    assert a == b


@pytest.mark.parametrize("family", ["lap", "bottleneck"])
@pytest.mark.parametrize("shape", [(7, 7), (5, 9), (9, 5)])
@pytest.mark.parametrize("ties", [False, True])
def test_the_compiled_counter_counts_and_records_what_evaluate_many_does(family, shape, ties):
    rng = np.random.default_rng(zlib.crc32(repr((family, shape, ties)).encode()))
    costs = rng.uniform(0, 50, shape)
    if ties:
        costs = np.round(costs / 10)  # equal values: the tie rules (bottleneck: the total) decide
    costs[1, 2] = np.inf  # a forbidden pair costs the penalty, in both paths
    budget = 700
    python, compiled = Problem(costs, budget=budget, family=family), Problem(costs, budget=budget, family=family)
    stopped = []
    for problem in (python, compiled):
        stream = np.random.default_rng(5)
        try:
            for batch in _batches(stream, *shape, 80):
                if problem is python:
                    values = problem.evaluate_many(batch)
                else:
                    values = np.empty(len(batch))
                    with problem.compiled_counter(len(batch)) as counter:
                        count_batch(counter, batch, values)
                expected = Problem(costs, family=family).evaluate_many(batch)
                np.testing.assert_array_equal(values, expected)
        except BudgetExhausted:
            stopped.append(problem.evaluations)
    assert stopped == [budget, budget]  # both stopped at the budget, after the rows it allowed
    _same_log(_log_of(python), _log_of(compiled))
    assert len(python.log.history) > 1


@pytest.mark.parametrize("batch, message", [
    ([[0, 1, 7]], "task 7, outside 0..2"),
    ([[0, 1, 2], [-2, 1, 2]], "task -2, outside"),
    ([[0, 1, 2], [0, 0, 2]], "gives one task to two UAVs"),
    ([[0, -1, 2]], "serves 2 pairs, expected 3"),
])
def test_the_compiled_counter_refuses_what_evaluate_many_refuses(batch, message):
    batch = np.array(batch, dtype=np.int64)
    python, compiled = Problem(np.ones((3, 3))), Problem(np.ones((3, 3)))
    with pytest.raises(ValueError, match=message):
        python.evaluate_many(batch)
    with pytest.raises(ValueError, match=message):
        with compiled.compiled_counter(len(batch)) as counter:
            count_batch(counter, batch, np.empty(len(batch)))
    assert python.evaluations == compiled.evaluations == 0  # a refused batch costs nothing


def test_the_compiled_counter_keeps_the_clock_and_its_declared_size():
    late = Problem(np.ones((3, 3)), time_limit_s=0.0)
    with pytest.raises(TimeLimitReached):
        with late.compiled_counter(1) as counter:
            assert count_batch(counter, np.array([[0, 1, 2]]), np.empty(1)) == 0
    assert late.evaluations == 0
    with pytest.raises(RuntimeError, match="more than the 1 rows"):
        with Problem(np.ones((3, 3))).compiled_counter(1) as counter:
            count_batch(counter, np.array([[0, 1, 2], [1, 2, 0]]), np.empty(2))
    with pytest.raises(ValueError, match="lap and bottleneck"):
        gap = Problem(np.ones((2, 3)), family="gap", weights=np.ones((2, 3)), capacities=[3, 3])
        with gap.compiled_counter(1):
            pass


@pytest.mark.parametrize("shape, family, config", [
    ((10, 10), "lap", DEConfig()),
    ((6, 11), "lap", DEConfig()),
    ((11, 6), "bottleneck", DEConfig()),
    ((20, 20), "lap", DEConfig()),                          # insertion sort (above the counted ranks)
    ((31, 31), "lap", DEConfig()),                          # merge sort
    ((12, 12), "lap", DEConfig(tie_break="random")),
    ((30, 30), "bottleneck", DEConfig(tie_break="random")),
    ((9, 9), "lap", DEConfig(donors="include-target", population=7, scale_factor=0.7, crossover=0.5)),
])
def test_compiled_paper_de_makes_the_numpy_loops_run(shape, family, config):
    """Same seed, same draws, same trials: the same best, count, history and nfe-to-best. Integer
    costs make many equal totals, so the selection's ties are exercised too."""
    for seed, integer in ((3, False), (4, True)):
        costs = np.random.default_rng(seed).uniform(0, 100, shape)
        if integer:
            costs = np.round(costs / 20)
        costs[0, 1] = np.inf
        runs = []
        for compiled in (False, True):
            problem = Problem(costs, budget=3000, family=family)
            best = run_paper_de(problem, np.random.default_rng(seed), config, compiled=compiled)
            runs.append((best, _log_of(problem)))
        assert runs[0][0] == runs[1][0]
        _same_log(runs[0][1], runs[1][1])


def test_the_compiled_sum_is_numpys_bit_for_bit():
    """numpy sums a row pairwise (eight accumulators, halves above 128 entries); the compiled
    counter must give the very same totals, or equal-cost assignments compare differently."""
    from allocbench.core.counted_kernel import _pairwise_sum
    rng = np.random.default_rng(21)
    for n in [*range(1, 140), 255, 256, 257, 1000, 4099]:
        rows = rng.uniform(0, 1e4, (4, n)) * rng.random((4, n)) ** 3
        got = [0.0 + _pairwise_sum(row, 0, n) for row in rows]
        assert got == rows.sum(axis=1).tolist(), n


def test_compiled_paper_de_stops_where_the_numpy_loop_stops():
    """More generations than the budget allows: both stop at the budget in the same generation."""
    costs = np.random.default_rng(8).uniform(0, 10, (8, 8))
    logs = []
    for compiled in (False, True):
        problem = Problem(costs, budget=2050)
        with pytest.raises(BudgetExhausted):
            run_paper_de(problem, np.random.default_rng(1), DEConfig(generations=100), compiled=compiled)
        logs.append(_log_of(problem))
    assert logs[0][0] == 2050
    _same_log(*logs)


def test_the_compiled_charge_counts_and_logs_what_problem_charge_does():
    """Charges with and without an assignment, in one order, on both paths: the same count, best
    and history; the budget refuses the same charge; a bad assignment gets the same message."""
    from allocbench.core.counted_kernel import charge
    rng = np.random.default_rng(31)
    costs = rng.uniform(0, 10, (6, 8))
    python, compiled = Problem(costs, budget=20), Problem(costs, budget=20)
    steps = [(float(rng.integers(0, 5)) / 3, np.argsort(rng.random(8))[:6] if rng.random() < 0.6 else None)
             for _ in range(40)]
    refused = []
    for problem in (python, compiled):
        try:
            for amount, tasks in steps:
                if problem is python:
                    problem.charge(amount, tasks)
                else:
                    with problem.compiled_counter(0, 1) as counter:
                        charge(counter, amount, np.empty(0, dtype=np.int64) if tasks is None else tasks)
        except BudgetExhausted:
            refused.append(problem.evaluations)
    assert len(refused) == 2 and refused[0] == refused[1]
    _same_log(_log_of(python), _log_of(compiled))
    assert python.log.history
    with pytest.raises(ValueError, match="gives one task to two UAVs"):
        with Problem(costs).compiled_counter(0, 1) as counter:
            charge(counter, 1.0, np.array([0, 0, 1, 2, 3, 4]))


@pytest.mark.parametrize("shape, budget, population", [
    ((10, 10), 20_000, 20), ((8, 12), 5000, 20), ((12, 7), 3000, 6), ((30, 30), 20_000, 20),
    ((3, 3), 200, 4), ((40, 40), 800, 20),
])
def test_compiled_memetic_de_makes_the_numpy_loops_run(shape, budget, population):
    """Same seed, same draws: the same best, count, history and nfe-to-best, with budgets that end
    inside the first polish, inside a generation and after many blocks; integer costs tie."""
    from allocbench.solvers.heuristics.memetic_de import MemeticConfig, run_memetic_de
    for seed, integer in ((1, False), (2, True)):
        costs = np.random.default_rng(seed).uniform(0, 100, shape)
        if integer:
            costs = np.round(costs / 10)
        runs = []
        for compiled in (False, True):
            problem = Problem(costs, budget=budget)
            best = run_memetic_de(problem, np.random.default_rng(seed), MemeticConfig(population=population),
                                  compiled=compiled)
            runs.append((best, _log_of(problem)))
        assert runs[0][0] == runs[1][0]
        _same_log(runs[0][1], runs[1][1])


def test_truncated_cauchy_is_jades_redrawn_cauchy():
    """F by inverse transform has the distribution of JADE's Cauchy(mu_F, 0.1) redrawn while <= 0
    (capped at 1): the two samples agree by a KS test, and F is never <= 0."""
    from scipy import stats

    from allocbench.solvers.heuristics.memetic_de import truncated_cauchy
    rng = np.random.default_rng(41)
    for mu_f in (0.05, 0.5, 0.9):
        ours = np.array([truncated_cauchy(mu_f, u) for u in rng.random(4000)])
        redrawn = mu_f + 0.1 * np.tan(np.pi * (rng.random(20_000) - 0.5))
        redrawn = np.minimum(redrawn[redrawn > 0][:4000], 1.0)
        assert ours.min() > 0 and ours.max() <= 1
        assert stats.ks_2samp(ours, redrawn).pvalue > 0.01


def test_an_edit_to_the_compiled_counting_reruns_every_run(tmp_path, monkeypatch):
    """The compiled counter decides what a run counts and records, so it is part of the run-code
    identity: a stored run is not reused after it changes."""
    import shutil

    from allocbench.harness import identity
    copy = tmp_path / "allocbench"
    shutil.copytree(identity.PACKAGE, copy, ignore=shutil.ignore_patterns("__pycache__"))
    monkeypatch.setattr(identity, "PACKAGE", copy)
    identity.run_code_hash.cache_clear()
    before = identity.run_code_hash()
    (copy / "core" / "counted_kernel.py").write_text((copy / "core" / "counted_kernel.py").read_text() + "\n# edited\n")
    identity.run_code_hash.cache_clear()
    assert identity.run_code_hash() != before
    identity.run_code_hash.cache_clear()
