"""The routing family through the harness: the counted evaluator against the independent check, the
engines against the exhaustive optimum, the heuristics counted and reproducible, and bad inputs."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import allocbench
from allocbench.families.routing import TourEvaluator, routing_data
from allocbench.families.routing_tours import check_tours, enumerate_best
from allocbench.instances.instance_file import InstanceError, parse_instance

from helpers import ROOT, cli_here


def _legs(rng: np.random.Generator, points: int) -> np.ndarray:
    xy = rng.uniform(0, 100, (points, 2))
    return np.hypot(xy[:, None, 0] - xy[None, :, 0], xy[:, None, 1] - xy[None, :, 1])


def _random_rows(rng: np.random.Generator, n: int, m: int, count: int) -> np.ndarray:
    return np.array([rng.permutation(np.concatenate([np.full(n, -1), np.arange(m)])) for _ in range(count)])


@pytest.mark.parametrize("seed", range(6))
def test_the_counted_evaluator_scores_as_the_independent_check(seed):
    rng = np.random.default_rng(seed)
    n, m = int(rng.integers(1, 4)), int(rng.integers(1, 8))
    legs = _legs(rng, n + m)
    legs[0, n] = legs[n, 0] = np.inf  # one leg that cannot be flown
    objective = ["total", "makespan", "prize"][seed % 3]
    data = routing_data(legs, n, objective, open=bool(seed % 3 == 0),
                        speeds=rng.uniform(0.5, 2, n), services=rng.uniform(0, 5, m),
                        ranges=rng.uniform(150, 400, n), time_limits=rng.uniform(150, 400, n),
                        prizes=rng.uniform(0, 10, m) if objective == "prize" else None)
    evaluator = TourEvaluator(data)
    rows = _random_rows(rng, n, m, 200)
    values, totals = evaluator.score(rows)
    feasible_limit = (evaluator.penalty - 1) / 2
    for row, value, total in zip(rows, values, totals):
        checked = check_tours(data.extra, list(row))
        assert checked.feasible == (value <= feasible_limit)
        if checked.feasible:  # a prize is evaluated negated: the counted problem minimises
            assert value == pytest.approx(-checked.cost if objective == "prize" else checked.cost, rel=1e-12)
            assert total == pytest.approx(checked.total, rel=1e-12)


def test_the_engines_refuse_a_model_past_their_arc_limit_before_building_it():
    from allocbench.solvers.exact.routing_exact import MAX_ARCS, arc_count
    points = np.random.default_rng(4).uniform(0, 100, (3 + 300, 2))
    legs = np.hypot(*(points[:, None, :] - points[None, :, :]).transpose(2, 0, 1))
    data = routing_data(legs, 3, "total")
    assert arc_count(data.extra) == 3 * 301 ** 2 > MAX_ARCS
    for solver, engine in (("cpsat", "CP-SAT"), ("milp-cvxpy", "cvxpy/HiGHS"), ("milp-ortools", "OR-Tools/SCIP")):
        result = allocbench.solve(data, solver=solver, time_limit_s=5)
        assert result.status == "error" and not result.proven
        assert result.message.startswith(f"{engine}: 3 UAVs x 300 tasks is 271,803 arc variables, past")
    small = routing_data(legs[:8, :8], 3, "total")  # the same engines under the limit still solve
    assert allocbench.solve(small, solver="cpsat", time_limit_s=30).status == "optimal"


def test_the_prize_start_keeps_every_limit_and_collects_at_most_the_optimum():
    from allocbench.families.routing_tours import check_tours
    from allocbench.solvers.heuristics.routing_split import nearest_order, prize_split
    rng = np.random.default_rng(21)
    for seed in range(6):
        n, m = 2, 7
        data = routing_data(_legs(rng, n + m), n, "prize", open=seed % 2 == 1, ranges=rng.uniform(150, 250, n),
                            prizes=rng.integers(1, 10, m).astype(float)).extra
        start = prize_split(data, nearest_order(data))
        checked = check_tours(data, list(start))
        assert checked.feasible, seed
        best, _ = enumerate_best(data)
        assert checked.cost <= best.cost + 1e-9  # a maximised prize: the start collects at most the optimum


@pytest.mark.parametrize("objective", ["total", "makespan", "prize"])
@pytest.mark.parametrize("seed", range(3))
def test_both_engines_reach_the_exhaustive_optimum(objective, seed):
    rng = np.random.default_rng(100 + seed)
    n, m = 2 + seed % 2, 6
    open_tours = seed == 2
    prize = objective == "prize"
    data = routing_data(_legs(rng, n + m), n, objective, open=open_tours, ranges=[150.0] * n if prize else None,
                        prizes=rng.integers(1, 10, m).astype(float) if prize else None)
    best, _ = enumerate_best(data.extra)
    for solver in ("cpsat", "milp-cvxpy", "milp-ortools"):
        result = allocbench.solve(data, solver=solver, time_limit_s=60)
        assert result.status == "optimal" and result.proven
        assert result.cost == pytest.approx(best.cost, rel=1e-6)
        assert result.total == pytest.approx(best.total, rel=1e-6)  # the tie-break by the total
        # the engines' bound: below a minimised optimum, above a maximised prize
        assert (result.lower_bound >= best.cost - 1e-6) if prize else (result.lower_bound <= best.cost + 1e-6)
        if prize:  # and never above every prize together
            assert result.lower_bound <= float(np.sum(data.extra.prizes)) + 1e-9


def test_a_uav_with_no_tour_and_a_task_only_one_uav_reaches():
    # UAV 1 sits far away and its range reaches only task 2; UAV 0 has no range
    xy = np.array([[0, 0], [500, 0], [10, 0], [20, 0], [480, 0]], dtype=float)
    legs = np.hypot(xy[:, None, 0] - xy[None, :, 0], xy[:, None, 1] - xy[None, :, 1])
    data = routing_data(legs, 2, "total", ranges=[10_000, 50])
    best, entries = enumerate_best(data.extra)
    for solver in ("cpsat", "milp-cvxpy", "milp-ortools", "memetic-de", "pyvrp", "ortools-routing[seconds=0.5]"):
        result = allocbench.solve(data, solver=solver, seed=1, budget=2_000)
        assert result.cost == pytest.approx(best.cost, rel=1e-9)
    # flying task 2 from UAV 0 and back costs 960; UAV 1 flies it as 40 within its range 50
    assert best.cost == pytest.approx(2 * 20 + 40)


def test_heuristics_are_counted_and_reproducible():
    rng = np.random.default_rng(7)
    data = routing_data(_legs(rng, 2 + 10), 2, "makespan")
    for solver in ("paper-de", "memetic-de", "random-search"):
        first = allocbench.solve(data, solver=solver, seed=3, budget=1_500)
        again = allocbench.solve(data, solver=solver, seed=3, budget=1_500)
        assert first.nfe == 1_500 and first.assignment == again.assignment and first.cost == again.cost
        assert check_tours(data.extra, first.assignment).cost == pytest.approx(first.cost)
    greedy = allocbench.solve(data, solver="greedy")
    assert greedy.nfe == 1 and greedy.status == "feasible"


def test_the_checker_refuses_a_tour_over_its_range_and_a_missed_task():
    xy = np.array([[0, 0], [30, 0], [0, 40]], dtype=float)
    legs = np.hypot(xy[:, None, 0] - xy[None, :, 0], xy[:, None, 1] - xy[None, :, 1])
    data = routing_data(legs, 1, "total", ranges=[100])
    assert not check_tours(data.extra, [0, 1, -1]).feasible  # 30 + 50 + 40 = 120 > 100
    assert "not visited" in check_tours(data.extra, [0, -1, 1]).why
    assert check_tours(data.extra, [0, None, 1]).why == check_tours(data.extra, [0, -1, 1]).why


def test_solve_refuses_a_bare_matrix_for_routing():
    with pytest.raises(ValueError, match="needs every leg"):
        allocbench.solve([[1.0, 2.0]], problem="routing")


def _instance(**fields):
    doc = {"name": "r", "problem": "routing", "uavs": [[0, 0], [10, 0]], "tasks": [[5, 5], [6, 1], [3, 2]]}
    doc.update(fields)
    return doc


@pytest.mark.parametrize("fields, where", [
    ({"speeds": [1, 0]}, "speeds"),
    ({"speeds": [1]}, "speeds"),
    ({"objective": "longest"}, "objective"),
    ({"ranges": [1, 1]}, "tasks[0]"),
    ({"prizes": [1, 2, 3]}, "prizes"),
    ({"objective": "prize", "prizes": [1, -2, 3], "ranges": [50, 50]}, "prizes"),
    ({"open": "yes"}, "open"),
])
def test_bad_routing_fields_are_one_line_errors_naming_the_field(fields, where):
    with pytest.raises(InstanceError) as caught:
        parse_instance(_instance(**fields), "bad.json")
    line = str(caught.value)
    assert line.startswith(f"bad.json: {where}") and "\n" not in line


def test_the_command_line_solves_routing_files_of_every_objective(tmp_path):
    good = tmp_path / "r.json"
    good.write_text(json.dumps(_instance(objective="makespan")))
    done = cli_here("solve", good, "--model", "euclidean", "--json")
    assert done.returncode == 0, done.stderr
    out = json.loads(done.stdout)
    assert out["status"] == "optimal" and out["proven"]
    shown = cli_here("solve", good, "--model", "euclidean")
    assert "tours (1-based tasks in flying order): UAV 1: [" in shown.stdout
    # UAV 1 (range 8) reaches nothing; UAV 0 (range 14.5) flies (5, 5) and (3, 2) in 14.29 for 8, skipping (6, 1)
    prize = tmp_path / "p.json"
    doc = _instance(objective="prize", prizes=[5, 2, 3], ranges=[14.5, 8])
    prize.write_text(json.dumps(doc))
    solved = cli_here("solve", prize, "--model", "euclidean", "--json")
    assert solved.returncode == 0, solved.stderr
    answer = json.loads(solved.stdout)
    data = allocbench.problem_data(parse_instance(doc, str(prize)), "euclidean")
    best, _ = enumerate_best(data.extra)
    assert answer["proven"] and answer["cost"] == pytest.approx(best.cost) == 8 and data.family == "routing-prize"
    assert answer["assignment"][-1] == 1  # the skipped task after the last separator
    assert "; skipped: [2]" in cli_here("solve", prize, "--model", "euclidean").stdout  # 1-based, as the tours


def test_mtsplib_conversion_records_its_published_optimum(tmp_path):
    done = cli_here("convert-tsplib", ROOT / "data/tsplib/eil51.tsp", "--salesmen", "2", "--to", tmp_path)
    assert done.returncode == 0, done.stderr
    doc = json.loads((tmp_path / "eil51-m2.json").read_text())
    assert doc["generator"]["published_optimum"] == 222.73 and len(doc["tasks"]) == 50
    instance = parse_instance(doc, "eil51-m2.json")
    data = allocbench.problem_data(instance, "euclidean")
    result = allocbench.solve(data, solver="memetic-de", seed=1, budget=5_000)
    assert result.status == "feasible" and result.cost >= 222.73 - 0.01  # never below the published optimum


def test_generated_routing_instances_carry_their_objective(tmp_path):
    done = cli_here("generate", "--layout", "uniform", "--problem", "routing", "--objective", "makespan",
                    "--n-uavs", "2", "--n-tasks", "5", "--zones", "1", "--seed", "4", "--out", tmp_path)
    assert done.returncode == 0, done.stderr
    (path,) = tmp_path.glob("*.json")
    doc = json.loads(path.read_text())
    assert doc["objective"] == "makespan" and doc["generator"]["objective"] == "makespan"
    data = allocbench.problem_data(parse_instance(doc, str(path)), "exact")
    exact = allocbench.solve(data, solver="cpsat")
    best, _ = enumerate_best(data.extra)
    assert exact.cost == pytest.approx(best.cost, rel=1e-6)
    # the exact model's legs go around the zone: never shorter than the straight line
    straight = allocbench.problem_data(parse_instance(doc, str(path)), "euclidean")
    assert (data.extra.legs >= straight.extra.legs - 1e-9).all()


def test_a_sweep_over_routing_files_proves_reports_and_marks_the_uncounted(tmp_path):
    folder = tmp_path / "instances"
    folder.mkdir()
    (folder / "r.json").write_text(json.dumps(_instance(objective="makespan", models=["euclidean"])))
    done = cli_here("run", "--instances", folder, "--solvers", "cpsat", "milp-cvxpy", "milp-ortools", "paper-de",
                    "ortools-routing[seconds=0.2]", "--runs", "2", "--budget", "300", "--no-plots", "--quiet",
                    "--out", tmp_path / "out")
    assert done.returncode == 0, done.stderr
    import pandas as pd
    results = pd.read_csv(tmp_path / "out" / "results.csv")
    exact = results[results["kind"] == "exact"]
    assert set(exact["status"]) == {"optimal"} and exact["proven"].all() and exact["cost"].nunique() == 1
    assert (results.loc[results["solver"] == "paper-de", "nfe"] == 300).all()
    report = (tmp_path / "out" / "report.md").read_text()
    assert "## Problem family: routing" in report and "ortools-routing[seconds=0.2] (uncounted)" in report
    assert "paper-de (counted)" in report
    # the by-size table: the one 2 x 3 makespan cell is closed by each of the three engines (one run each)
    assert ("| 2 x 3 | makespan | 1 | 1 | cpsat 1/1, " in report and "milp-cvxpy 1/1, " in report
            and "milp-ortools 1/1, " in report)


def _prize_data(seed: int, n: int = 2, m: int = 9, open_tours: bool = False):
    rng = np.random.default_rng(seed)
    return routing_data(_legs(rng, n + m), n, "prize", open=open_tours, ranges=[170.0] * n,
                        prizes=rng.integers(1, 10, m).astype(float))


@pytest.mark.parametrize("open_tours", [False, True])
def test_prize_heuristics_are_counted_never_overrun_and_their_prize_never_falls(open_tours):
    data = _prize_data(11, open_tours=open_tours)
    for solver in ("paper-de", "memetic-de", "random-search", "greedy"):
        first = allocbench.solve(data, solver=solver, seed=3, budget=1_200)
        again = allocbench.solve(data, solver=solver, seed=3, budget=1_200)
        assert first.assignment == again.assignment and first.cost == again.cost
        checked = check_tours(data.extra, first.assignment)
        assert checked.feasible and checked.cost == pytest.approx(first.cost)  # the recorded cost is the prize
        prizes = [point[1] for point in first.history]
        assert prizes == sorted(prizes) and prizes[-1] == pytest.approx(first.cost)  # a best-so-far prize rises
        assert first.nfe == (1 if solver == "greedy" else 1_200)


def test_the_prize_decoder_keeps_every_limit_on_any_order():
    from allocbench.solvers.heuristics.routing_split_loop import fits, prize_split_batch
    rng = np.random.default_rng(4)
    for case in range(20):
        n, m = 1 + case % 3, 3 + case % 6
        data = routing_data(_legs(rng, n + m), n, "prize", open=bool(case % 2), speeds=rng.uniform(0.5, 2, n),
                            services=rng.uniform(0, 10, m), time_limits=rng.uniform(60, 250, n),
                            ranges=rng.uniform(80, 300, n), prizes=rng.uniform(0, 5, m))
        tours = data.extra
        orders = np.argsort(rng.random((30, m)), axis=1)
        out = np.empty((30, n + m), dtype=np.int64)
        prize_split_batch(tours.legs, n, orders, tours.open, tours.speeds, tours.services, tours.ranges,
                          tours.time_limits, out, fits)
        for row in out:
            assert check_tours(tours, list(row)).feasible, row


def test_a_prize_sweep_reports_a_maximisation_as_one(tmp_path):
    folder = tmp_path / "instances"
    folder.mkdir()
    xy = np.random.default_rng(9).uniform(0, 60, (10, 2)).round(2)
    doc = {"name": "p", "problem": "routing", "objective": "prize", "uavs": xy[:2].tolist(), "tasks": xy[2:].tolist(),
           "ranges": [90, 90], "prizes": [3, 1, 4, 1, 5, 9, 2, 6], "models": ["euclidean"]}
    (folder / "p.json").write_text(json.dumps(doc))
    done = cli_here("run", "--instances", folder, "--solvers", "cpsat", "milp-cvxpy", "random-search", "paper-de[population=10]",
                    "--runs", "4", "--budget", "40", "--no-plots", "--quiet", "--out", tmp_path / "out")
    assert done.returncode == 0, done.stderr
    import pandas as pd
    results = pd.read_csv(tmp_path / "out" / "results.csv")
    best, _ = enumerate_best(allocbench.problem_data(parse_instance(doc, "p.json"), "euclidean").extra)
    assert (results["optimum"] == best.cost).all() and set(results["problem"]) == {"routing-prize"}
    heuristic = results[results["kind"] == "heuristic"]
    assert (heuristic["cost"] <= best.cost + 1e-9).all()  # nothing collects more than the optimum
    gaps = (best.cost - heuristic["cost"]) / best.cost
    assert np.allclose(heuristic["gap"], gaps) and (heuristic["gap"] >= 0).all()
    assert (heuristic["success"] == (heuristic["cost"] >= best.cost * (1 - 1e-9))).all()
    assert not heuristic["success"].all(), "40 evaluations should leave some run short of the optimum"
    report = (tmp_path / "out" / "report.md").read_text()
    assert "## Problem family: routing-prize" in report and "**maximised**" in report
    assert "| 2 x 8 | prize | 1 | 1 |" in report


def test_the_analysis_reads_a_maximised_cost_the_right_way_up():
    import pandas as pd

    from allocbench.analysis.audit import count_inconsistency
    from allocbench.analysis.metrics import below_optimum, first_hit, optima, relative_gap
    history = [[1, 10.0], [5, 12.0], [9, 15.0]]
    assert first_hit(history, 12.0, sense=-1.0) == 5 and math.isnan(first_hit(history, 16.0, sense=-1.0))
    assert first_hit(history, 12.0) == 1  # read as a minimisation, 10 would already beat 12
    assert relative_gap(12.0, 15.0, -1.0) == pytest.approx(0.2) and relative_gap(12.0, 15.0) == pytest.approx(-0.2)
    prize = dict(problem="routing-prize", nfe=9, nfe_to_best=9, budget=10)
    assert count_inconsistency({**prize, "history": history}) == ""
    falling = [[1, 15.0], [5, 12.0]]
    assert "falls from 15.0 to 12.0" in count_inconsistency({**prize, "history": falling})
    assert "rises" in count_inconsistency({**prize, "problem": "routing", "history": history})
    records = [dict(instance="p", model="m", kind="exact", status="optimal", proven=True, cost=c, problem="routing-prize")
               for c in (15.0, 15.0)]
    assert optima(records) == {("p", "m"): 15.0}
    frame = pd.DataFrame(dict(instance=["p", "p"], model=["m", "m"], solver=["a", "b"], seed=[1, 2],
                              cost=[14.0, 16.0], optimum=[15.0, 15.0], problem=["routing-prize"] * 2))
    flagged = below_optimum(frame)
    assert len(flagged) == 1 and "cost 16, above the proven optimum 15" in flagged[0]


def _generated(tmp_path, *args):
    done = cli_here("generate", "--problem", "routing", "--seed", "7", "--out", tmp_path, *args)
    assert done.returncode == 0, done.stderr
    (path,) = tmp_path.glob("*.json")
    return path, json.loads(path.read_text())


def test_the_domain_layout_writes_the_domain_benchmarks_distribution(tmp_path):
    args = ("--layout", "domain", "--objective", "prize", "--n-uavs", "5", "--n-tasks", "30", "--field", "5000")
    path, doc = _generated(tmp_path / "a", *args)
    assert doc["uavs"] == [[2500.0, 2500.0]] * 5 and doc["open"] is True and doc["models"] == ["euclidean"]
    assert set(doc["speeds"]) <= {10.0, 15.0, 30.0}
    assert all(5 <= s <= 30 and s == int(s) for s in doc["services"]) and len(doc["services"]) == 30
    assert all(1 <= p <= 10 and p == int(p) for p in doc["prizes"]) and len(doc["prizes"]) == 30
    assert doc["time_limits"] == [pytest.approx(5000 / 15)] * 5
    assert doc["generator"]["layout"] == "domain" and doc["generator"]["objective"] == "prize"
    tasks = np.array(doc["tasks"])
    assert ((tasks >= 0) & (tasks <= 5000)).all()
    instance = parse_instance(doc, str(path))
    assert allocbench.problem_data(instance, "euclidean").family == "routing-prize"
    _, again = _generated(tmp_path / "b", *args)
    assert again == doc  # the same command writes the same file
    _, total = _generated(tmp_path / "c", "--layout", "domain", "--objective", "total", "--n-uavs", "2",
                          "--n-tasks", "6", "--field", "2000")
    assert "time_limits" not in total and "prizes" not in total and total["open"] is True


def test_a_generated_prize_instance_on_a_layout_has_ranges_every_task_fits(tmp_path):
    path, doc = _generated(tmp_path, "--layout", "uniform", "--objective", "prize", "--n-uavs", "2",
                           "--n-tasks", "7", "--zones", "1")
    assert len(doc["prizes"]) == 7 and len(doc["ranges"]) == 2 and doc["generator"]["tightness"] == 0.8
    data = allocbench.problem_data(parse_instance(doc, str(path)), "exact")  # every task reachable there and back
    best, _ = enumerate_best(data.extra)
    assert allocbench.solve(data, solver="cpsat").cost == pytest.approx(best.cost)


def test_a_prize_family_is_not_a_problem_an_instance_names(tmp_path):
    with pytest.raises(InstanceError, match="write problem 'routing' with its objective"):
        parse_instance(_instance(problem="routing-prize"), "bad.json")
    refused = cli_here("generate", "--layout", "uniform", "--problem", "routing-prize", "--n-uavs", "1",
                       "--n-tasks", "2", "--out", tmp_path)
    assert refused.returncode == 2 and "--problem" in refused.stderr


@pytest.mark.parametrize("case", range(3))
def test_the_uncounted_references_collect_prizes(case):
    rng = np.random.default_rng(30 + case)
    data = routing_data(_legs(rng, 2 + 7), 2, "prize", open=case == 1, ranges=[160.0, 160.0],
                        time_limits=[150.0, 90.0] if case == 2 else None, speeds=[1.0, 2.0],
                        prizes=rng.integers(1, 10, 7).astype(float))
    best, _ = enumerate_best(data.extra)
    for solver in ("pyvrp", "ortools-routing[seconds=0.5]"):
        result = allocbench.solve(data, solver=solver, seed=2)
        assert result.status == "feasible" and result.cost <= best.cost + 1e-9
        assert check_tours(data.extra, result.assignment).cost == pytest.approx(result.cost)
    assert allocbench.solve(data, solver="pyvrp", seed=2).cost == pytest.approx(best.cost)


def test_tours_that_collect_every_prize_prove_the_optimum_whoever_found_them():
    data = _prize_data(5)
    loose = routing_data(data.extra.legs, 2, "prize", ranges=[10_000.0, 10_000.0], prizes=data.extra.prizes)
    result = allocbench.solve(loose, solver="random-search", seed=1, budget=200)
    assert result.cost == pytest.approx(float(np.sum(loose.extra.prizes))) and result.proven
    assert "collects every prize" in result.message
    tight = allocbench.solve(data, solver="random-search", seed=1, budget=200)
    assert tight.cost < float(np.sum(data.extra.prizes)) and not tight.proven


def test_an_ioh_export_of_a_prize_sweep_reads_its_gaps_the_right_way_up(tmp_path):
    folder = tmp_path / "instances"
    folder.mkdir()
    doc = json.loads((ROOT / "instances" / "routing" / "routing-prize-uniform-u3-t12-z2-s25-000.json").read_text())
    (folder / "p.json").write_text(json.dumps({**doc, "models": ["euclidean"]}))
    out = tmp_path / "out"
    assert cli_here("run", "--instances", folder, "--solvers", "cpsat", "random-search", "--runs", "2",
                    "--budget", "30", "--no-plots", "--quiet", "--out", out).returncode == 0
    assert cli_here("export", out, "--format", "ioh", "--to", tmp_path / "ioh").returncode == 0
    (meta_path,) = (tmp_path / "ioh").glob("random-search*/IOHprofiler_*.json")
    meta = json.loads(meta_path.read_text())
    assert meta["maximization"] is False  # raw_y is a gap to the proven optimum, minimised
    optimum = float(next(a["optimum"] for a in meta["experiment_attributes"] if "optimum" in a))
    (data_file,) = (tmp_path / "ioh").glob("random-search*/data_*/*.dat")
    rows = [line.split() for line in data_file.read_text().splitlines() if not line.startswith("evaluations")]
    gaps = [float(raw) for _, raw, _ in rows]
    prizes = [float(cost) for _, _, cost in rows if float(cost) > -math.inf]
    assert all(g >= 0 for g in gaps) and max(gaps) > 0, gaps  # 30 random orders start short of the optimum
    assert gaps[-1] == pytest.approx((optimum - prizes[-1]) / optimum, abs=1e-12)
    assert cli_here("export", out, "--format", "csv", "--to", tmp_path / "csv").returncode == 0
    import pandas as pd
    traces = pd.read_csv(tmp_path / "csv" / "traces.csv")
    assert (traces["best_gap"] >= 0).all() and (traces["best_gap"] > 0).any()


def test_pyvrps_wall_time_ladder_is_reported_from_the_harnesss_own_runs(tmp_path):
    import pandas as pd
    folder = tmp_path / "instances"
    folder.mkdir()
    (folder / "r.json").write_text(json.dumps(_instance(objective="total", models=["euclidean"])))
    done = cli_here("run", "--instances", folder, "--solvers", "cpsat", "pyvrp[seconds=0.05]", "pyvrp[seconds=0.2]",
                    "paper-de", "--runs", "2", "--budget", "300", "--no-plots", "--quiet", "--out", tmp_path / "out")
    assert done.returncode == 0, done.stderr
    results = pd.read_csv(tmp_path / "out" / "results.csv")
    table = pd.read_csv(tmp_path / "out" / "wall_time.csv")
    optimum = float(results.loc[results["kind"] == "exact", "cost"].iloc[0])
    for label, limit in (("pyvrp[seconds=0.05]", 0.05), ("pyvrp[seconds=0.2]", 0.2)):
        row = table[table["solver"] == label].iloc[0]
        runs = results[results["solver"] == label]
        assert row["kind"] == "uncounted" and row["seconds_limit"] == limit and row["runs"] == len(runs) == 2
        assert row["reached"] == int((runs["cost"] <= optimum * (1 + 1e-9)).sum())  # recounted from results.csv
        assert row["median_s"] >= limit * 0.9  # it ran for its wall time
    assert table.loc[table["solver"] == "paper-de", "kind"].item() == "counted"
    report = (tmp_path / "out" / "report.md").read_text()
    assert "## PyVRP against wall time (routing)" in report
    every = int((table.loc[table["solver"] == "pyvrp[seconds=0.05]", "reached"] == 2).sum())
    assert f"- At 0.05 s PyVRP reached the target in every run on {every} of 1 instance x models" in report


def test_the_comparison_at_no_more_wall_time_takes_the_longest_rung_not_slower_than_the_heuristic():
    import pandas as pd
    from allocbench.studies.wall_time import COLUMNS, wall_time_lines

    def row(instance, solver, kind, limit, reached, median_s):
        return dict(instance=instance, model="euclidean", objective="total", target=1.0, target_is="proven optimum",
                    solver=solver, kind=kind, seconds_limit=limit, runs=10, reached=reached, median_gap=0.0,
                    median_s=median_s)
    rungs = [("pyvrp[seconds=0.03]", 0.03, 0.04), ("pyvrp[seconds=0.1]", 0.1, 0.11), ("pyvrp", 1.0, 1.0)]
    table = pd.DataFrame([row("a", label, "uncounted", limit, reached, took)
                          for (label, limit, took), reached in zip(rungs, (2, 6, 10))]
                         + [row("b", label, "uncounted", limit, 9, took) for label, limit, took in rungs]
                         + [row("a", "de", "counted", math.nan, 4, 0.2),    # beside 0.1 s (6 of 10): behind
                            row("b", "de", "counted", math.nan, 9, 0.05),   # beside 0.03 s (9 of 10): the same
                            row("a", "fast", "counted", math.nan, 10, 0.01)],  # no rung that short
                         columns=COLUMNS)
    lines = wall_time_lines(table)
    assert "  - de: a larger share on 0, PyVRP's on 1, the same on 1 (rungs 0.03 s, 0.1 s); no rung that short on 0." \
        in lines
    assert "  - fast: a larger share on 0, PyVRP's on 0, the same on 0; no rung that short on 1." in lines


def test_the_wall_time_suite_adds_pyvrps_ladder_on_routing_instances_only():
    from allocbench.instances.instance_file import parse_instance as parse
    from allocbench.studies.wall_time import LADDER, STUDY

    routing = parse(_instance(), "r.json")
    lap = parse(json.loads((ROOT / "instances/paper/complex-no-zone.json").read_text()), "complex-no-zone.json")
    assert STUDY.covers(routing) and not STUDY.covers(lap)
    def config(solvers, suite):
        return type("Config", (), {"solvers": solvers, "suite": suite})()
    wall, main, named = config(None, "wall-time"), config(None, "main"), config(("pyvrp",), "wall-time")
    assert STUDY.adds_extra(wall, ["cpsat", "pyvrp"]) and not STUDY.adds_extra(wall, ["cpsat"])
    assert not STUDY.adds_extra(main, ["cpsat", "pyvrp"])  # the main job leaves the ladder to its study
    assert not STUDY.adds_extra(named, ["pyvrp"])  # with --solvers, only what is named runs
    assert all(label.startswith("pyvrp[seconds=") for label in LADDER)
