"""The routing local search (relocate, exchange, 2-opt; for prize insert and swap in): every result
checked by the independent checker, local optimality against a brute force over every move, the
compiled kernel against its loops, and memetic-de against the exhaustive optimum."""

from __future__ import annotations

import json

import numpy as np
import pytest

import allocbench
from allocbench.core.problem import Problem
from allocbench.families.routing import routing_data
from allocbench.families.routing_tours import check_tours, decode, encode, enumerate_best
from allocbench.solvers.heuristics.routing_descent import TourSearch
from allocbench.solvers.heuristics.routing_descent_loop import accept, descend
from allocbench.solvers.heuristics.routing_heuristics import GiantTours
from helpers import ROOT

OBJECTIVES = ("total", "makespan", "prize")


def _case(seed: int, objective: str, n: int, m: int, asymmetric: bool = False):
    """Random routing data: open on odd seeds, a range on most, a time limit on some, asymmetric legs
    where asked (as the fast model may give)."""
    rng = np.random.default_rng(seed)
    points = rng.uniform(0, 100, (n + m, 2))
    legs = np.hypot(*(points[:, None, :] - points[None, :, :]).transpose(2, 0, 1))
    if asymmetric:
        legs = legs * rng.uniform(1.0, 1.3, legs.shape)
        np.fill_diagonal(legs, 0.0)
    fields = dict(open=bool(seed % 2), speeds=rng.choice([1.0, 2.0], n), services=rng.uniform(0, 5, m))
    if seed % 3 or (objective == "prize" and seed % 4):
        fields["ranges"] = [float(rng.uniform(150, 400))] * n
    if seed % 4 == 0:
        fields["time_limits"] = [float(rng.uniform(120, 300))] * n
    if objective == "prize":
        fields["prizes"] = rng.integers(1, 10, m).astype(float)
    return routing_data(legs, n, objective, **fields)


def _start(data, seed: int):
    """A searcher on ``data`` (with every point a neighbour) and the tours of a random giant tour's split."""
    problem = Problem.from_data(data, budget=10**9)
    tours = GiantTours(problem)
    search = TourSearch(problem, tours.split)
    search._near = np.ascontiguousarray(np.argsort(_masked(data.extra), axis=1, kind="stable")[:, :-1])
    order = np.random.default_rng(seed).permutation(data.extra.n_tasks)
    return problem, search, search.tours(tours.split(order)[0])


def _masked(extra):
    rows = np.asarray(extra.legs, dtype=float)[extra.n_uavs:].copy()
    rows[np.arange(extra.n_tasks), extra.n_uavs + np.arange(extra.n_tasks)] = np.inf
    return rows


def _descended(search, problem, route, size, seed):
    before = check_tours(problem.extra, list(search.encoded(route, size)))
    search.descend(problem, route, size, np.random.default_rng(seed))
    return before, check_tours(problem.extra, list(search.encoded(route, size)))


@pytest.mark.parametrize("objective", OBJECTIVES)
def test_a_descent_keeps_every_limit_and_never_worsens(objective):
    ran = 0
    for seed in range(24):
        data = _case(seed, objective, 1 + seed % 3, 4 + seed % 7, asymmetric=seed % 5 == 0)
        problem, search, (route, size) = _start(data, seed)
        before, after = _descended(search, problem, route, size, seed)
        if not before.feasible:
            continue
        ran += 1
        assert after.feasible, (seed, after)
        if objective == "prize":
            # the prize (checked.cost, maximised) never falls, nor the total rises at the same prize
            assert after.cost >= before.cost and (after.cost > before.cost or after.total <= before.total + 1e-9)
        else:
            assert after.cost <= before.cost + 1e-9, seed
            if objective == "total":
                assert after.total == pytest.approx(after.cost)
    assert ran >= 12  # most starts are feasible, so the property is tested on them


def _moves(tours, skipped):
    """Every relocation, exchange, reversal within a tour, insertion of a skipped task and swap of a
    skipped task for a visited one, as new tours (brute force, sharing nothing with the search)."""
    flat = [(u, p) for u, tour in enumerate(tours) for p in range(len(tour))]
    for (u, p) in flat:
        task = tours[u][p]
        for v in range(len(tours)):
            for q in range(len(tours[v]) + (0 if u == v else 1)):
                moved = [list(t) for t in tours]
                del moved[u][p]
                moved[v].insert(q, task)
                yield moved, skipped
        for (v, q) in flat:
            if (v, q) > (u, p):
                swapped = [list(t) for t in tours]
                swapped[u][p], swapped[v][q] = tours[v][q], task
                yield swapped, skipped
        for q in range(p + 2, len(tours[u]) + 1):
            reversed_ = [list(t) for t in tours]
            reversed_[u][p:q] = reversed_[u][p:q][::-1]
            yield reversed_, skipped
        for s in skipped:
            swapped_in = [list(t) for t in tours]
            swapped_in[u][p] = s
            yield swapped_in, [x for x in skipped if x != s] + [task]
    for s in skipped:
        for v in range(len(tours)):
            for q in range(len(tours[v]) + 1):
                inserted = [list(t) for t in tours]
                inserted[v].insert(q, s)
                yield inserted, [x for x in skipped if x != s]


@pytest.mark.parametrize("objective", ["total", "prize"])
def test_a_descent_ends_where_no_single_move_improves(objective):
    ran = 0
    for seed in range(16):
        data = _case(seed, objective, 1 + seed % 3, 3 + seed % 5)
        problem, search, (route, size) = _start(data, seed)
        before, after = _descended(search, problem, route, size, seed)
        if not before.feasible:
            continue
        ran += 1
        m = data.extra.n_tasks
        tours, skipped = decode(list(search.encoded(route, size)), data.extra.n_uavs, m)
        for moved, left in _moves(tours, skipped):
            checked = check_tours(data.extra, list(encode(moved, m)))
            if not checked.feasible:
                continue
            if objective == "total":
                assert checked.total >= after.total - 1e-9, (seed, moved)
            else:  # no move collects more, and none collects as much on a shorter total
                assert checked.cost <= after.cost, (seed, moved, left)
                assert checked.cost < after.cost or checked.total >= after.total - 1e-9, (seed, moved)
    assert ran >= 8


def test_the_compiled_descent_is_the_loops_bit_for_bit():
    kernel = pytest.importorskip("allocbench.solvers.heuristics.routing_descent_kernel")
    for seed in range(18):
        objective = OBJECTIVES[seed % 3]
        data = _case(seed, objective, 1 + seed % 3, 5 + seed % 9, asymmetric=seed % 4 == 1)
        problem, search, (route, size) = _start(data, seed)
        runs = []
        for step, pick in ((descend, accept), (kernel.descend, kernel.accept)):
            r, s = route.copy(), size.copy()
            active = np.ones(data.extra.n_tasks, dtype=np.bool_)
            order = np.random.default_rng(seed).permutation(data.extra.n_tasks).astype(np.int64)
            entries = step(search._legs, data.extra.n_uavs, r, s, search._near, order, active, search._speeds,
                           search._services, search._ranges, search._limits, search._prizes, search._objective,
                           search._symmetric, 10**9, pick)
            runs.append((r.tolist(), s.tolist(), int(entries)))
        assert runs[0] == runs[1], seed


def test_a_descent_stops_at_its_allowance_and_is_charged_what_it_read():
    data = _case(3, "total", 2, 30)  # no limits: every split is feasible
    problem = Problem.from_data(data, budget=100)
    tours = GiantTours(problem)
    search = TourSearch(problem, tours.split)
    built = problem.evaluations
    assert built == pytest.approx(32 * 32 / 32)  # the neighbour lists read every leg once
    route, size = search.tours(tours.split(np.arange(30))[0])
    search.descend(problem, route, size, np.random.default_rng(0))
    # it ran until what is left is less than one neighbour's moves (22 + 4 m reads), never past the budget
    assert 0 <= problem.remaining <= (22 + 4 * 30) / 32


@pytest.mark.parametrize("objective", OBJECTIVES)
def test_memetic_de_reaches_the_exhaustive_optimum_of_small_cases(objective):
    for seed in range(6):
        data = _case(seed, objective, 2, 6)
        found = enumerate_best(data.extra)
        result = allocbench.solve(data, solver="memetic-de", seed=seed, budget=3_000)
        assert found is not None  # every case has a feasible solution
        assert result.cost == pytest.approx(found[0].cost, rel=1e-9), (seed, result.assignment)


def test_memetic_de_nears_mtsplibs_published_eil51_optimum():
    from allocbench.instances.instance_file import parse_instance
    doc = json.loads((ROOT / "instances/routing/eil51-m2.json").read_text())
    data = allocbench.problem_data(parse_instance(doc, "eil51-m2.json"), "euclidean")
    costs = [allocbench.solve(data, solver="memetic-de", seed=seed, budget=20_000).cost for seed in range(3)]
    assert all(222.73 - 0.01 <= cost <= 222.73 * 1.03 for cost in costs), costs  # never below it, within 3%


def test_the_brute_force_holds_every_kind_of_move():
    moves = list(_moves([[0, 1], [2]], [3]))
    for move in (([[1, 0], [2]], [3]),      # a relocation (and the reversal) within a tour
                 ([[1], [0, 2]], [3]),      # a relocation to the other tour
                 ([[2, 1], [0]], [3]),      # an exchange between tours
                 ([[0, 1, 3], [2]], []),    # an insertion of the skipped task
                 ([[3, 1], [2]], [0])):     # a swap of the skipped task for a visited one
        assert move in moves, move
