"""The optimizers of pymoo, nevergrad and DEAP as counted solvers, and allocbench problems as IOH problems."""

from __future__ import annotations

import itertools
import json
import math

import numpy as np
import pytest
from helpers import run_cli
from scipy.optimize import linear_sum_assignment

import allocbench
from allocbench.harness.sweep import SweepConfig, default_solvers, run_sweep
from allocbench.solvers import SOLVERS, resolve_solver
from allocbench.solvers.base import SolverSpec
from allocbench.solvers.libraries.common import LibraryError

pytest.importorskip("pymoo", reason="the libraries extra: pip install -e '.[test,libraries]'")
pytest.importorskip("nevergrad", reason="the libraries extra: pip install -e '.[test,libraries]'")
pytest.importorskip("deap", reason="the libraries extra: pip install -e '.[test,libraries]'")

ADAPTERS = ["pymoo", "pymoo[algorithm=DE,pop_size=40]", "pymoo[crossover=edge,pop_size=30]",
            "nevergrad[optimizer=DiscreteLenglerOnePlusOne]", "nevergrad[optimizer=TwoPointsDE,workers=8]",
            "deap-ga", "deap-ga[crossover=pmx,pop_size=30]"]


def _problems():
    rng = np.random.default_rng(20261217)
    lap = rng.uniform(1.0, 50.0, (7, 9))  # rectangular: two dummy UAVs in the permutation
    bottleneck = rng.uniform(1.0, 50.0, (8, 6))
    weights = rng.uniform(1.0, 4.0, (3, 9))
    gap = dict(costs=rng.uniform(1.0, 20.0, (3, 9)), problem="gap", weights=weights,
               capacities=weights.sum(axis=1) / 3 * 1.6)  # loose: the adapters find feasible vectors
    return {"lap": dict(costs=lap), "bottleneck": dict(costs=bottleneck, problem="bottleneck"), "gap": gap}


PROBLEMS = _problems()
BUDGET = 337  # no population size divides it: the last batch is cut by the counted problem
# edge recombination is a permutation operator: on gap the GA is the integer one, tested by "pymoo"
CASES = [(label, family) for label in ADAPTERS for family in ("lap", "bottleneck", "gap")
         if not ("edge" in label and family == "gap")]


@pytest.mark.parametrize(("label", "family"), CASES)
def test_an_adapter_spends_exactly_its_budget_and_repeats_from_its_seed(label, family):
    first = allocbench.solve(**PROBLEMS[family], solver=label, seed=11, budget=BUDGET)
    again = allocbench.solve(**PROBLEMS[family], solver=label, seed=11, budget=BUDGET)
    assert first.nfe == BUDGET  # counted by the harness; the library would go on
    assert first.status == "feasible" and math.isfinite(first.cost)
    assert (again.assignment, again.cost, again.nfe_to_best) == (first.assignment, first.cost, first.nfe_to_best)
    assert [h[:2] for h in again.history] == [h[:2] for h in first.history]
    # the reported cost is the harness's own score of the reported assignment
    checked = allocbench.solve(**PROBLEMS[family], solver=_fixed(first.assignment), seed=0, budget=1)
    assert checked.cost == pytest.approx(first.cost, rel=1e-12)


def _fixed(assignment):
    def fixed(problem, rng):
        return list(assignment)
    fixed.families = ("lap", "gap", "bottleneck")
    return fixed


def test_different_seeds_give_different_runs():
    runs = {allocbench.solve(**PROBLEMS["lap"], solver="deap-ga", seed=s, budget=300).history for s in range(4)}
    assert len(runs) > 1


def test_the_time_limit_stops_a_library_cleanly():
    result = allocbench.solve(np.random.default_rng(3).uniform(1, 9, (40, 40)), solver="nevergrad", seed=1,
                              budget=10**7, time_limit_s=0.5)
    assert result.status == "time_limit" and 0 < result.nfe < 10**7 and math.isfinite(result.cost)


def test_a_library_that_raises_is_a_failed_run_naming_it(monkeypatch):
    from deap import tools

    def broken(ind1, ind2):
        raise ArithmeticError("operator broke")
    monkeypatch.setattr(tools, "cxOrdered", broken)
    with pytest.raises(LibraryError, match="deap raised ArithmeticError: operator broke"):
        allocbench.solve(**PROBLEMS["lap"], solver="deap-ga[cxpb=1.0]", seed=0, budget=500)
    from allocbench.harness.execution import execute
    from allocbench.harness.planning import RunSpec
    spec = RunSpec(run_key="k", instance="x", instance_hash="h", matrix_hash="m", path="p", model="matrix",
                   solver="deap-ga[cxpb=1.0]", kind="heuristic", repetition=0, seed=0, budget=500,
                   time_limit_s=None, code_id="c", params={}, problem="lap")
    record = execute(spec, PROBLEMS["lap"]["costs"])
    assert record["status"] == "error" and "deap raised ArithmeticError" in record["message"]


def test_pymoo_raising_inside_minimize_is_named(monkeypatch):
    import pymoo.core.algorithm as algorithm

    def broken(self):
        raise MemoryError("no room")
    monkeypatch.setattr(algorithm.Algorithm, "next", broken)
    with pytest.raises(LibraryError, match="pymoo GA raised MemoryError: no room"):
        allocbench.solve(**PROBLEMS["gap"], solver="pymoo", seed=0, budget=300)


def test_bad_configurations_are_refused_before_running():
    with pytest.raises(ValueError, match="did you mean 'NGOpt'"):
        resolve_solver("nevergrad[optimizer=NGopt]")
    with pytest.raises(ValueError, match="workers must be at least 1"):
        resolve_solver("nevergrad[workers=0]")
    with pytest.raises(ValueError, match="algorithm"):
        resolve_solver("pymoo[algorithm=Simplex]")
    with pytest.raises(ValueError, match="encoding 'integer' cannot express a lap problem"):
        allocbench.solve(**PROBLEMS["lap"], solver="pymoo[encoding=integer]", seed=0, budget=100)
    with pytest.raises(ValueError, match="encoding 'random-keys' cannot express a gap problem"):
        allocbench.solve(**PROBLEMS["gap"], solver="nevergrad[encoding=random-keys]", seed=0, budget=100)
    with pytest.raises(ValueError, match="cxpb must be a probability"):
        allocbench.solve(**PROBLEMS["lap"], solver="deap-ga[cxpb=1.5]", seed=0, budget=100)


def test_the_solver_list_names_each_adapter_with_its_library_and_families():
    listing = run_cli("solvers").stdout
    from importlib.metadata import version
    for name, library in (("pymoo", "pymoo"), ("nevergrad", "nevergrad"), ("deap-ga", "deap")):
        lines = listing.split(f"\n{name} ", 1)[1].splitlines()
        block = "\n".join([lines[0]] + list(itertools.takewhile(lambda line: line.startswith(" "), lines[1:])))
        assert "families: lap, gap, bottleneck" in block
        assert f"{library} {version(library)}; counted by the harness" in block
    assert "algorithm=GA (GA|DE|" in listing and "optimizer=NGOpt" in listing


def test_the_default_sweep_leaves_the_adapters_out_and_a_named_one_runs(tmp_path):
    assert not {"pymoo", "nevergrad", "deap-ga"} & set(default_solvers())
    folder = tmp_path / "inst"
    folder.mkdir()
    (folder / "g.json").write_text(json.dumps({"name": "g", "problem": "gap", **{
        k: np.asarray(PROBLEMS["gap"][k]).tolist() for k in ("costs", "weights", "capacities")}}))
    (folder / "l.json").write_text(json.dumps({"name": "l", "costs": PROBLEMS["lap"]["costs"].tolist()}))
    config = SweepConfig(instances=str(folder), out=str(tmp_path / "out"), runs=2, budget=400, plots=False,
                         workers=2, solvers=("lsa", "milp-cvxpy", "pymoo", "deap-ga", "nevergrad[optimizer=PSO]"))
    outcome = run_sweep(config)
    import pandas as pd
    rows = pd.read_csv(tmp_path / "out" / "results.csv")
    heuristics = rows[rows.kind == "heuristic"]
    assert len(heuristics) == 2 * 2 * 3 and (heuristics.nfe == 400).all() and not outcome.errors
    assert (heuristics.status == "feasible").all()
    report = (tmp_path / "out" / "report.md").read_text()
    assert "pymoo 0." in report and "nevergrad 1." in report  # the accounting table names the libraries


def test_a_solver_whose_library_is_missing_is_refused_and_the_rest_runs(tmp_path, monkeypatch):
    spec = SolverSpec("needs-lib", "heuristic", lambda problem, rng: None, "test", requires=("no_such_library_xyz",))
    monkeypatch.setitem(SOLVERS, "needs-lib", spec)
    folder = tmp_path / "inst"
    folder.mkdir()
    (folder / "l.json").write_text(json.dumps({"name": "l", "costs": PROBLEMS["lap"]["costs"].tolist()}))
    outcome = run_sweep(SweepConfig(instances=str(folder), out=str(tmp_path / "out"), runs=1, plots=False,
                                    workers=1, solvers=("lsa", "needs-lib")))
    assert any("needs-lib needs no_such_library_xyz, which is not installed" in e and "[libraries]" in e
               for e in outcome.errors)
    assert outcome.executed == 1
    with pytest.raises(ValueError, match=r"needs-lib needs no_such_library_xyz, which is not installed \(pip install"):
        allocbench.solve(PROBLEMS["lap"]["costs"], solver="needs-lib")


# -- IOHexperimenter ------------------------------------------------------------------------------

def test_an_ioh_problem_counts_with_the_harness_and_knows_the_proven_optimum(tmp_path):
    ioh = pytest.importorskip("ioh")
    from allocbench.ioh_problem import ioh_problem
    costs = PROBLEMS["lap"]["costs"]
    wrapped = ioh_problem(costs, name="test-lap")
    rows, cols = linear_sum_assignment(costs)
    assert wrapped.optimum == pytest.approx(costs[rows, cols].sum(), rel=1e-12)  # scipy, not our certificate
    assert wrapped.ioh.optimum.y == wrapped.optimum
    logger = ioh.logger.Analyzer(root=str(tmp_path), folder_name="run", algorithm_name="random")
    wrapped.ioh.attach_logger(logger)  # before the first evaluation: IOH logs a run from its start
    assert wrapped.ioh(wrapped.ioh.optimum.x) == pytest.approx(wrapped.optimum, rel=1e-12)
    rng = np.random.default_rng(5)
    for _ in range(40):
        wrapped.ioh(rng.permutation(9).tolist())
    repeated = wrapped.ioh([0, 0, 1, 2, 3, 4, 5, 6, 7])  # not an assignment: counted, scored above all
    assert repeated > wrapped.counted.penalty
    assert wrapped.ioh.state.evaluations == wrapped.counted.evaluations == 42
    wrapped.ioh.detach_logger()  # the end of the run: IOH writes its meta data
    logger.close()
    meta = json.loads(next((tmp_path / "run").glob("*.json")).read_text())
    assert meta["function_name"] == "test-lap" and meta["maximization"] is False
    assert meta["scenarios"][0]["runs"][0]["best"]["y"] == pytest.approx(wrapped.optimum, rel=1e-12)


def test_an_ioh_gap_problem_has_the_brute_force_optimum():
    pytest.importorskip("ioh")
    from allocbench.ioh_problem import ioh_problem
    gap = PROBLEMS["gap"]
    wrapped = ioh_problem(**gap, name="test-gap")
    costs, weights, capacities = gap["costs"], gap["weights"], gap["capacities"]
    best = math.inf
    for owners in itertools.product(range(3), repeat=9):  # 19,683 vectors: the optimum by enumeration
        loads = np.bincount(owners, weights=weights[owners, range(9)], minlength=3)
        if (loads <= capacities).all():
            best = min(best, float(costs[owners, range(9)].sum()))
    assert wrapped.optimum == pytest.approx(best, rel=1e-9)
    assert wrapped.ioh(list(wrapped.ioh.optimum.x)) == pytest.approx(best, rel=1e-9)
    assert wrapped.ioh.state.evaluations == wrapped.counted.evaluations == 1


def test_every_pymoo_algorithm_offered_runs_within_its_budget():
    from allocbench.solvers.libraries.pymoo_adapter import ALGORITHMS
    for name in ALGORITHMS:
        for family in ("lap", "gap"):
            result = allocbench.solve(**PROBLEMS[family], solver=f"pymoo[algorithm={name},pop_size=20]", seed=1,
                                      budget=200)
            assert result.status == "feasible" and 0 < result.nfe <= 200, (name, family, result)
