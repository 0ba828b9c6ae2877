"""Routing's bounds: the arc LP (subtour cuts, bases merged) never above the exhaustive optimum
(limits, open tours, asymmetric and unflyable legs), equal to closed forms on points on a line, valid
whenever the time runs out, and carried by CP-SAT where it is the larger bound; the farthest-tasks
makespan bound never above the exhaustive optimum, lowered by the legs' triangle excess where they
break the inequality."""

from __future__ import annotations

import json
import math
from types import SimpleNamespace

import numpy as np
import pytest

import allocbench
from allocbench.families.routing import routing_data
from allocbench.families.routing_tours import enumerate_best
from allocbench.instances.instance_file import parse_instance
from allocbench.solvers.exact.routing_lp import MAX_POINTS, _arc_costs, _violated_sets, tour_lp_bound
from allocbench.solvers.exact.routing_subset import subset_bound, triangle_excess
from helpers import ROOT


def _case(seed: int, objective: str, n: int, m: int):
    """Random routing data: open on odd seeds, ranges on some, asymmetric legs on every third, one
    unflyable task-to-task leg on every fourth."""
    rng = np.random.default_rng(seed)
    points = rng.uniform(0, 100, (n + m, 2))
    legs = np.hypot(*(points[:, None, :] - points[None, :, :]).transpose(2, 0, 1))
    if seed % 3 == 0:
        legs = legs * rng.uniform(1.0, 1.4, legs.shape)
        np.fill_diagonal(legs, 0.0)
    if seed % 4 == 0:
        legs[n, n + 1] = np.inf
    fields = dict(open=bool(seed % 2), speeds=rng.choice([1.0, 2.0], n), services=rng.uniform(0, 5, m))
    if seed % 5 in (1, 2):
        fields["ranges"] = [float(rng.uniform(200, 400))] * n
    return routing_data(legs, n, objective, **fields)


@pytest.mark.parametrize("objective", ["total", "makespan"])
def test_the_bound_never_exceeds_the_exhaustive_optimum(objective):
    tight = 0
    for seed in range(16):
        data = _case(seed, objective, 1 + seed % 3, 6)
        best = enumerate_best(data.extra)
        bound = tour_lp_bound(data.extra)
        assert bound is not None and bound.closed
        if best is None:  # the limits leave no solution: the bound, which drops them, says nothing
            continue
        assert bound.value <= best[0].cost * (1 + 1e-9) + 1e-9, seed
        tight += bound.value >= best[0].cost * (1 - 1e-7)
    assert tight < 16  # a relaxation: not every case is closed by it


def _line(n_uavs: int, m: int, objective: str, **fields):
    """Bases at 0 and tasks at 1..m on a line: any tour to the farthest task flies out m (and back)."""
    xs = np.concatenate([np.zeros(n_uavs), np.arange(1, m + 1, dtype=float)])
    return routing_data(np.abs(xs[:, None] - xs[None, :]), n_uavs, objective, **fields)


@pytest.mark.parametrize("m", [1, 4, 9])
def test_points_on_a_line_give_their_closed_forms(m):
    # every cut {tasks beyond t} is entered once (and left once when closed): 2m, or m when open
    assert tour_lp_bound(_line(1, m, "total").extra).value == pytest.approx(2 * m)
    assert tour_lp_bound(_line(2, m, "total", open=True).extra).value == pytest.approx(m)
    # makespan: some UAV flies out to m and back; with speed 2 in half the time, services added
    assert tour_lp_bound(_line(3, m, "makespan").extra).value == pytest.approx(2 * m)
    fast = _line(2, m, "makespan", speeds=[2.0, 2.0], services=[1.0] * m)
    assert tour_lp_bound(fast.extra).value == pytest.approx(m + 1)


def test_one_uav_sums_its_services_into_the_makespan():
    data = _line(1, 5, "makespan", services=[3.0] * 5)
    assert tour_lp_bound(data.extra).value == pytest.approx(10 + 15)


def _eil51():
    path = ROOT / "instances" / "routing" / "eil51-m2.json"
    return allocbench.problem_data(parse_instance(json.loads(path.read_text()), str(path)), "euclidean")


def test_a_bound_stopped_by_its_time_is_still_a_bound():
    data = _eil51()
    full = tour_lp_bound(data.extra)
    early = tour_lp_bound(data.extra, time_limit_s=1e-9)
    assert full.closed and not early.closed and early.rounds == 1
    assert 0 < early.value <= full.value <= 222.73 * (1 + 1e-4)  # mTSPLib's published optimum


def test_no_bound_is_attempted_past_its_size_guard():
    assert tour_lp_bound(_line(1, MAX_POINTS, "total").extra) is None  # MAX_POINTS + 1 points


def test_the_cut_search_finds_each_subtour_and_stops_at_its_deadline():
    # one UAV, tasks at 1, 2 and 10, 11: the base flies the first pair, the second is a 2-cycle apart
    xs = np.array([0.0, 1.0, 2.0, 10.0, 11.0])
    data = routing_data(np.abs(xs[:, None] - xs[None, :]), 1, "total").extra
    tails, heads, _ = _arc_costs(data)
    flown = {(0, 1), (1, 2), (2, 0), (3, 4), (4, 3)}
    x = np.array([1.0 if (int(a), int(b)) in flown else 0.0 for a, b in zip(tails, heads)])
    assert _violated_sets(data, tails, heads, x) == [frozenset({3, 4})]
    flown -= {(0, 1), (2, 0)}  # nothing leaves the base: the one cut is every task
    x = np.array([1.0 if (int(a), int(b)) in flown else 0.0 for a, b in zip(tails, heads)])
    assert _violated_sets(data, tails, heads, x) == [frozenset({1, 2, 3, 4})]
    assert _violated_sets(data, tails, heads, x, deadline=-math.inf) == []


def test_prize_has_no_arc_bound():
    data = _case(1, "total", 2, 5).extra
    prize = routing_data(data.legs, 2, "prize", prizes=[1.0] * 5, ranges=[300.0, 300.0])
    assert tour_lp_bound(prize.extra) is None


def test_cpsat_reports_the_larger_of_its_bound_and_the_lp():
    data = _eil51()
    result = allocbench.solve(data, solver="cpsat", time_limit_s=4.0)
    first_lp = tour_lp_bound(data.extra, time_limit_s=1e-9)  # however little time the LP got, at least this
    assert result.status == "time_limit" and "arc LP bound" in result.message
    assert first_lp.value * (1 - 1e-9) <= result.lower_bound <= result.cost


def test_the_bound_runs_after_a_highs_milp_in_the_same_process():
    # HiGHS starts one scheduler per process: an LP asking for another thread count than the MILP's
    # would not run at all (it did, with threads=1, once cvxpy's HiGHS had run)
    data = _case(2, "total", 2, 5)
    assert allocbench.solve(data, solver="milp-cvxpy", time_limit_s=30).status == "optimal"
    bound = tour_lp_bound(data.extra)
    assert bound is not None and bound.closed


def _exact(sub, seconds, floor=None):
    """The subset problem's optimum as an engine's answer: the exhaustive search's cost is its bound
    (and at least the floor handed down, which must hold)."""
    best = enumerate_best(sub)
    return SimpleNamespace(status="optimal", bound=best[0].cost if best else math.inf)


def test_triangle_excess_is_zero_on_a_metric_and_the_shortfall_elsewhere():
    points = np.random.default_rng(5).uniform(0, 10, (6, 2))
    metric = np.hypot(*(points[:, None, :] - points[None, :, :]).transpose(2, 0, 1))
    assert triangle_excess(metric) <= 1e-12
    bent = metric.copy()
    bent[0, 1] = metric[0, 2] + metric[2, 1] + 7.5  # the detour through 2 is now 7.5 shorter
    assert triangle_excess(bent) >= 7.5 - 1e-9  # at least the bent leg's; another detour may be shorter still
    bent[0, 1] = np.inf  # a detour that can be flown and a direct leg that cannot: no shortcut
    assert triangle_excess(bent) == math.inf


@pytest.mark.parametrize("asymmetric", [False, True])
def test_the_subset_bound_never_exceeds_the_exhaustive_optimum(asymmetric):
    for seed in range(8):
        rng = np.random.default_rng(seed)
        points = rng.uniform(0, 100, (2 + 7, 2))
        legs = np.hypot(*(points[:, None, :] - points[None, :, :]).transpose(2, 0, 1))
        if asymmetric:  # the triangle inequality broken: the bound is lowered by the excess
            legs = legs * rng.uniform(1.0, 1.5, legs.shape)
            np.fill_diagonal(legs, 0.0)
        data = routing_data(legs, 2, "makespan", open=bool(seed % 2), services=rng.uniform(0, 5, 7)).extra
        best = enumerate_best(data)
        bound = subset_bound(data, None, _exact, sizes=(3, 5))
        assert bound is not None and bound.tasks in (3, 5) and bound.closed and bound.largest == 5
        assert bound.value <= best[0].cost * (1 + 1e-9), seed


def test_each_subset_starts_from_the_bound_proven_on_the_one_before():
    # metric legs: a subset's optimum bounds every larger one's from below, so it is handed down as is
    points = np.random.default_rng(11).uniform(0, 100, (2 + 7, 2))
    legs = np.hypot(*(points[:, None, :] - points[None, :, :]).transpose(2, 0, 1))
    data = routing_data(legs, 2, "makespan").extra
    floors, optima = [], []

    def recording(sub, seconds, floor=None):
        answer = _exact(sub, seconds)
        floors.append(floor)
        optima.append(answer.bound)
        assert floor is None or floor <= answer.bound * (1 + 1e-9)  # the floor holds on the larger subset
        return answer

    subset_bound(data, None, recording, sizes=(3, 5, 6))
    assert floors[0] is None and floors[1:] == pytest.approx(optima[:-1])
    # legs off the triangle inequality by v: each task added may take v off, so the floor is lowered
    bent = legs.copy()
    bent[2, 3] = legs[2, 4] + legs[4, 3] + 4.0
    floors.clear(), optima.clear()
    excess = triangle_excess(bent)
    subset_bound(routing_data(bent, 2, "makespan").extra, None, recording, sizes=(3, 5))
    assert floors[1] == pytest.approx(optima[0] - 2 * excess)


def test_a_detour_shorter_than_its_leg_lowers_the_subset_bound_to_hold():
    # base -> A -> B -> base flies 3; B alone costs 100 out (its direct leg) and 1 back: 101, and
    # the excess (100 - 2 = 98) brings the subset's bound down to 3
    legs = np.array([[0.0, 1.0, 100.0], [1.0, 0.0, 1.0], [1.0, 1.0, 0.0]])
    data = routing_data(legs, 1, "makespan").extra
    assert triangle_excess(legs) == pytest.approx(98.0)
    bound = subset_bound(data, None, _exact, sizes=(1,))
    assert bound.value == pytest.approx(3.0) and enumerate_best(data)[0].cost == pytest.approx(3.0)
