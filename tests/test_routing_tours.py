"""Routing tours (issue 25, in progress): the encoding, the independent check, and the exhaustive optimum
against optima worked out by hand and against a second, naive enumeration."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from allocbench.families.routing_tours import (
    RoutingData,
    better,
    check_tours,
    decode,
    encode,
    enumerate_best,
)



def _limited_case(rng, case, objective, uavs, tasks, range_value, range_off_every, time_value, time_every):
    """A random instance of ``case``: a range unless ``case % range_off_every == 0``, a time limit when
    ``case % time_every == 0``, open on odd cases; speeds 1 or 2, services up to 2."""
    n_uavs, n_tasks = int(rng.integers(1, uavs)), int(rng.integers(*tasks))
    points = rng.uniform(0, 10, (n_uavs + n_tasks, 2))
    legs = np.hypot(*(points[:, None, :] - points[None, :, :]).transpose(2, 0, 1))
    return RoutingData(legs=legs, n_uavs=n_uavs, objective=objective, open=bool(case % 2),
                       ranges=np.full(n_uavs, range_value) if case % range_off_every else None,
                       time_limits=np.full(n_uavs, time_value) if case % time_every == 0 else None,
                       speeds=rng.choice([1.0, 2.0], n_uavs), services=rng.uniform(0, 2, n_tasks))

def on_a_line(bases, tasks, **fields):
    """Routing data on the x axis with straight legs, so that optima can be worked out by hand."""
    xs = np.array([*bases, *tasks], dtype=float)
    legs = np.abs(xs[:, None] - xs[None, :])
    arrays = {k: (np.array(v, dtype=float) if isinstance(v, list) else v) for k, v in fields.items()}
    return RoutingData(legs=legs, n_uavs=len(bases), **arrays)


def best(data):
    found = enumerate_best(data)
    assert found is not None
    checked, entries = found
    assert check_tours(data, entries) == checked
    return checked, decode(entries, data.n_uavs, data.n_tasks)


def test_the_encoding_round_trips_tours_and_skipped_tasks():
    tours = [[2, 0], [], [1]]
    entries = encode(tours, 4)
    assert entries == (2, 0, -1, -1, 1, -1, 3)
    assert decode(entries, 3, 4) == (tours, [3])


def test_one_uav_flies_a_closed_tour_or_an_open_one():
    closed, (tours, _) = best(on_a_line([0], [1, 3, 2]))
    assert closed.cost == 6 and sorted(tours[0]) == [0, 1, 2]  # out to 3 and back: several orders tie
    opened, (tours, _) = best(on_a_line([0], [1, 3, 2], open=True))
    assert opened.cost == 3 and tours == [[0, 2, 1]]  # open: out to the far end, no way back


def test_a_uav_may_have_no_tour_and_each_task_goes_to_the_nearer_base():
    checked, (tours, _) = best(on_a_line([0, 10], [1, 2, 9]))
    assert checked.cost == 6 and sorted(tours[0]) == [0, 1] and tours[1] == [2]  # 0-1-2-0 (4), 10-9-10 (2)
    idle, (tours, _) = best(on_a_line([0, 100], [1, 2]))
    assert idle.cost == 4 and tours[1] == []


def test_makespan_splits_the_work_and_breaks_ties_by_the_total():
    # two UAVs at one base, tasks at +1, +2, -1: {+1, +2} | {-1} has tours 4 and 2 (total 6);
    # {+2} | {+1, -1} has tours 4 and 4 (total 8): the same makespan, so the total decides
    checked, (tours, _) = best(on_a_line([0, 0], [1, 2, -1], objective="makespan"))
    assert checked.cost == 4 and checked.total == 6
    assert sorted(map(sorted, tours)) == [[0, 1], [2]]


def test_makespan_is_time_at_each_uavs_speed_plus_services():
    # UAV 0 at speed 1, UAV 1 at speed 4, both at 0; tasks at 4 and 8 with services 1 and 1.
    # both on UAV 1: 16/4 + 2 = 6; split, the slow UAV takes 4: 8/1 + 1 = 9 and 16/4 + 1 = 5
    data = on_a_line([0, 0], [4, 8], objective="makespan", speeds=[1, 4], services=[1, 1])
    checked, (tours, _) = best(data)
    assert checked.cost == 6 and tours[0] == [] and sorted(tours[1]) == [0, 1]


def test_a_task_only_one_uav_can_reach_within_its_range_goes_to_it():
    # UAV 1 (base 10) could fly task 0 (at 3) in 14 > its range 13; UAV 0 cannot fly task 1 (at 9)
    data = on_a_line([0, 10], [3, 9, 4], ranges=[8, 13])
    checked, (tours, _) = best(data)
    assert sorted(tours[0]) == [0, 2] and tours[1] == [1] and checked.cost == 8 + 2


def test_prize_collects_what_fits_and_ties_by_the_shorter_total():
    # range 5: {1, 2} flies 0-1-2-0 = 4 for prize 1 + 3; {2, -2} would be 8
    checked, (tours, skipped) = best(on_a_line([0], [2, -2, 1], objective="prize", ranges=[5], prizes=[3, 3, 1]))
    assert checked.cost == 4 and checked.total == 4 and sorted(tours[0]) == [0, 2] and skipped == [1]
    # range 4.5: {2} (length 4) and {-1} (length 2) both collect 3; the shorter wins
    tie, (tours, _) = best(on_a_line([0], [2, -1], objective="prize", ranges=[4.5], prizes=[3, 3]))
    assert tie.cost == 3 and tie.total == 2 and tours == [[1]]


def test_the_check_rejects_what_is_not_a_solution_or_breaks_a_limit():
    data = on_a_line([0, 10], [1, 2, 9], ranges=[5, 5])
    assert check_tours(data, encode([[0, 1], [2]], 3)).feasible
    cases = {
        (0, 1, -1, 2): "expected n_tasks + n_uavs",
        (0, 0, -1, 2, -1): "task 0 appears twice",
        (0, 1, 2, 5, -1): "task 5 does not exist",
        (0, 1, 2, -1, 9): "task 9 does not exist",
        (0, 1.0, -1, 2, -1): "not a task index",
        (0, 1, 2, -1, -1): "over its range",          # 0-1-2-9-0 is 18 long
        (0, 1, -1, -1, 2): "task 2 is not visited",   # skipping is only for the prize objective
    }
    for entries, why in cases.items():
        checked = check_tours(data, entries)
        assert not checked.feasible and math.isinf(checked.cost) and why in checked.why, (entries, checked)
    blocked = on_a_line([0], [1])
    legs = blocked.legs.copy()
    legs[0, 1] = legs[1, 0] = math.inf
    assert "cannot be flown" in check_tours(RoutingData(legs=legs, n_uavs=1), (0, -1)).why


def test_the_check_recomputes_a_claimed_score_from_the_legs():
    data = on_a_line([0], [1, 3], objective="makespan", speeds=[2], services=[0.5, 0.25])
    checked = check_tours(data, (0, 1, -1))
    assert checked.cost == pytest.approx(6 / 2 + 0.75) and checked.total == 6


@pytest.mark.parametrize("objective", ["total", "makespan", "prize"])
def test_the_exhaustive_optimum_equals_a_naive_search_over_every_encoding(objective):
    rng = np.random.default_rng(11)
    for _ in range(6):
        n_uavs, n_tasks = int(rng.integers(1, 3)), int(rng.integers(1, 5))
        points = rng.uniform(0, 10, (n_uavs + n_tasks, 2))
        legs = np.hypot(*(points[:, None, :] - points[None, :, :]).transpose(2, 0, 1))
        data = RoutingData(legs=legs, n_uavs=n_uavs, objective=objective, open=bool(rng.integers(2)),
                           ranges=np.full(n_uavs, 25.0), prizes=rng.integers(1, 10, n_tasks).astype(float),
                           speeds=rng.choice([1.0, 2.0], n_uavs), services=rng.uniform(0, 2, n_tasks))
        naive = None
        for entries in set(itertools.permutations([*range(n_tasks), *[-1] * n_uavs])):
            checked = check_tours(data, entries)
            if checked.feasible and (naive is None or better(data, checked, naive)):
                naive = checked
        found = enumerate_best(data)
        if naive is None:
            assert found is None
            continue
        assert found is not None
        assert found[0].cost == pytest.approx(naive.cost, rel=1e-12)
        assert found[0].total == pytest.approx(naive.total, rel=1e-12)


def parse(**doc):
    from allocbench.families.routing_instance import parse_instance
    from allocbench.instances.instance_file import _Checker
    uavs = np.array([[0.0, 0.0], [10.0, 0.0]])
    tasks = np.array([[3.0, 0.0], [6.0, 4.0], [9.0, 1.0]])
    return parse_instance(_Checker("r.json"), doc, None, uavs, tasks)


def test_routing_fields_default_to_closed_total_tours_at_unit_speed():
    fields = parse()
    assert fields["objective"] == "total" and fields["open"] is False and fields["prizes"] is None
    assert list(fields["speeds"]) == [1, 1] and list(fields["services"]) == [0, 0, 0]


@pytest.mark.parametrize("doc, message", [
    ({"objective": "longest"}, r"r.json: objective: expected one of total, makespan, prize, got 'longest'"),
    ({"open": "yes"}, r"r.json: open: expected true or false"),
    ({"speeds": [1, 0]}, r"r.json: speeds\[1\]: must be > 0, got 0"),
    ({"speeds": [1]}, r"r.json: speeds: has 1 entries, expected one per UAV \(2\)"),
    ({"services": [1, -1, 0]}, r"r.json: services\[1\]: must be >= 0"),
    ({"ranges": [20, 20, 20]}, r"r.json: ranges: has 3 entries, expected one per UAV"),
    ({"objective": "prize", "ranges": [30, 30], "prizes": [1, -2, 3]}, r"r.json: prizes\[1\]: must be >= 0"),
    ({"objective": "prize", "ranges": [30, 30]}, r"r.json: prizes: missing required key"),
    ({"objective": "prize", "prizes": [1, 2, 3]}, r"r.json: objective: 'prize' needs ranges or time_limits"),
    ({"prizes": [1, 2, 3]}, r"r.json: prizes: only objective 'prize' collects prizes"),
    # task 1 is 5.66 from base 1 (11.3 there and back); task 2 is 1.41 from base 1, with 10 of service
    ({"ranges": [7, 7]}, r"r.json: tasks\[1\]: no UAV can reach this task there and back within its limits"),
    ({"time_limits": [12, 12], "services": [0, 0, 10]}, r"r.json: tasks\[2\]: no UAV can reach this task"),
])
def test_bad_routing_fields_are_one_line_naming_the_field(doc, message):
    from allocbench.instances.instance_file import InstanceError
    with pytest.raises(InstanceError, match=message):
        parse(**doc)


def test_open_tours_need_only_the_way_out():
    assert parse(ranges=[7.3, 7.3], open=True)["open"] is True  # task 1 is 7.21 from base 0, 5.66 from base 1
    from allocbench.instances.instance_file import InstanceError
    with pytest.raises(InstanceError, match=r"tasks\[1\]"):
        parse(ranges=[7.3, 7.3])  # there and back: 11.3 at the least


@pytest.mark.parametrize("objective", ["total", "makespan", "prize"])
def test_the_milp_agrees_with_the_exhaustive_optimum(objective):
    from allocbench.solvers.exact.routing_milp import solve_routing_milp
    rng = np.random.default_rng(5)
    for case in range(8):
        n_uavs, n_tasks = int(rng.integers(1, 4)), int(rng.integers(2, 7))
        points = rng.uniform(0, 10, (n_uavs + n_tasks, 2))
        legs = np.hypot(*(points[:, None, :] - points[None, :, :]).transpose(2, 0, 1))
        # ranges tight enough that tasks are skipped or instances infeasible; a time limit on some
        data = RoutingData(legs=legs, n_uavs=n_uavs, objective=objective, open=bool(case % 2),
                           ranges=np.full(n_uavs, 14.0) if case % 4 else None,
                           time_limits=np.full(n_uavs, 12.0) if case % 3 == 0 else None,
                           prizes=rng.integers(1, 10, n_tasks).astype(float),
                           speeds=rng.choice([1.0, 2.0], n_uavs), services=rng.uniform(0, 2, n_tasks))
        exhaustive = enumerate_best(data)
        milp = solve_routing_milp(data)
        if exhaustive is None:
            assert milp.status == "infeasible", milp
            continue
        assert milp.status == "optimal", milp
        checked = check_tours(data, milp.entries)  # the engine's solution, scored by the independent check
        assert checked.feasible, (milp, checked)
        assert checked.cost == pytest.approx(exhaustive[0].cost, rel=1e-7, abs=1e-9), (case, milp, exhaustive)
        assert checked.total == pytest.approx(exhaustive[0].total, rel=1e-7, abs=1e-9), (case, milp, exhaustive)


@pytest.mark.parametrize("objective", ["total", "makespan"])
def test_the_split_is_the_best_of_every_cut_of_the_giant_tour(objective):
    from allocbench.solvers.heuristics.routing_split import split
    rng = np.random.default_rng(21)
    for case in range(30):
        data = _limited_case(rng, case, objective, 4, (1, 8), 20.0, 3, 15.0, 4)
        n_uavs, n_tasks = data.n_uavs, data.n_tasks
        order = [int(j) for j in rng.permutation(n_tasks)]
        naive = None
        for cuts in itertools.combinations_with_replacement(range(n_tasks + 1), n_uavs - 1):
            bounds = [0, *cuts, n_tasks]
            entries = encode([order[a:b] for a, b in zip(bounds[:-1], bounds[1:])], n_tasks)
            checked = check_tours(data, entries)
            if checked.feasible and (naive is None or better(data, checked, naive)):
                naive = checked
        found = split(data, order)
        if naive is None:
            assert found is None, case
            continue
        checked = check_tours(data, found)
        assert checked.feasible, (case, found, checked)
        assert checked.cost == pytest.approx(naive.cost, rel=1e-12), case
        assert checked.total == pytest.approx(naive.total, rel=1e-12), case
        # the tours keep the giant tour's order
        flown = [j for j in found if j != -1]
        assert flown == order


def test_the_nearest_order_walks_to_the_nearest_task_left_ties_to_the_lower():
    from allocbench.families.routing import routing_data
    from allocbench.solvers.heuristics.routing_split import nearest_order
    # UAV 0's base at 0, UAV 1's at 100; tasks at 3, 1, 2, 5, 7 and 3 again (a tie with task 0)
    xs = np.array([0.0, 100.0, 3.0, 1.0, 2.0, 5.0, 7.0, 3.0])
    data = routing_data(np.abs(xs[:, None] - xs[None, :]), 2, "total").extra
    assert nearest_order(data) == [1, 2, 0, 5, 3, 4]


@pytest.mark.parametrize("objective", ["total", "makespan"])
def test_cpsat_agrees_with_the_exhaustive_optimum_to_its_rounding(objective):
    from allocbench.solvers.exact.routing_cpsat import solve_routing_cpsat
    rng = np.random.default_rng(9)
    for case in range(8):
        data = _limited_case(rng, case, objective, 4, (2, 7), 14.0, 4, 12.0, 3)
        exhaustive = enumerate_best(data)
        found = solve_routing_cpsat(data)
        if exhaustive is None:
            assert found.status == "infeasible", found
            continue
        assert found.status == "optimal", found
        checked = check_tours(data, found.entries)
        assert checked.feasible and found.value == checked.cost
        assert checked.cost == pytest.approx(exhaustive[0].cost, rel=max(found.exact_to, 1e-12)), (case, found)
        assert found.bound <= exhaustive[0].cost  # the reported bound holds for the true legs


@pytest.mark.parametrize("objective", ["total", "makespan"])
def test_cpsat_orders_interchangeable_uavs_without_losing_the_optimum(objective):
    """Three UAVs at one base (mTSPLib's common depot): the symmetry break keeps the optimum."""
    from allocbench.solvers.exact.routing_cpsat import solve_routing_cpsat
    rng = np.random.default_rng(17)
    for _ in range(4):
        tasks = rng.uniform(0, 10, (6, 2))
        points = np.vstack([np.full((3, 2), 5.0), tasks])
        legs = np.hypot(*(points[:, None, :] - points[None, :, :]).transpose(2, 0, 1))
        data = RoutingData(legs=legs, n_uavs=3, objective=objective)
        exhaustive = enumerate_best(data)
        found = solve_routing_cpsat(data)
        assert found.status == "optimal"
        assert found.value == pytest.approx(exhaustive[0].cost, rel=max(found.exact_to, 1e-12))


@pytest.mark.parametrize("engine, cases", [("cpsat", 12), ("scip", 8)])
def test_the_engines_collect_the_exhaustive_prize_and_tie_by_the_total(engine, cases):
    from allocbench.solvers.exact.routing_cpsat import solve_routing_cpsat
    from allocbench.solvers.exact.routing_milp import solve_routing_scip
    solve = solve_routing_cpsat if engine == "cpsat" else solve_routing_scip
    rng = np.random.default_rng(5)
    for case in range(cases):
        n_uavs, n_tasks = int(rng.integers(1, 4)), int(rng.integers(2, 7))
        points = rng.uniform(0, 10, (n_uavs + n_tasks, 2))
        legs = np.hypot(*(points[:, None, :] - points[None, :, :]).transpose(2, 0, 1))
        # CP-SAT is exact on whole-number prizes and scales others; SCIP takes them as they are
        whole = engine == "cpsat" and case % 3
        prizes = rng.integers(1, 10, n_tasks).astype(float) if whole else rng.uniform(1, 10, n_tasks)
        data = RoutingData(legs=legs, n_uavs=n_uavs, objective="prize", open=bool(case % 2),
                           ranges=np.full(n_uavs, 14.0) if case % 4 else None,
                           time_limits=np.full(n_uavs, 12.0) if case % 4 == 0 else None, prizes=prizes,
                           speeds=rng.choice([1.0, 2.0], n_uavs), services=rng.uniform(0, 2, n_tasks))
        exhaustive = enumerate_best(data)
        found = solve(data)
        assert found.status == "optimal", found
        checked = check_tours(data, found.entries)
        assert checked.cost == pytest.approx(exhaustive[0].cost, rel=1e-7), case
        assert checked.total == pytest.approx(exhaustive[0].total, rel=1e-6), case
        assert found.bound >= checked.cost - 1e-6  # an upper bound on the prize
