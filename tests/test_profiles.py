"""The analysis layer: target hitting, ECDF, ERT with bootstrap intervals, gap bands, performance
profiles, Friedman and Nemenyi, checked on hand-computed cases, against scipy, and end to end."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest
from helpers import simple_doc
from scipy.stats import friedmanchisquare, studentized_range
from test_comparisons import cli

from allocbench.analysis.bootstrap import cell_rng, ert_interval, mean_interval, median_interval
from allocbench.analysis.metrics import SUCCESS_RTOL, expected_running_time
from allocbench.analysis.profiles import (
    GAP_FLOOR,
    GAP_TARGETS,
    ecdf_panels,
    ert_by_size,
    friedman,
    gap_bands,
    hitting_times,
    performance_ratios,
    profile_curves,
    rank_test_rows,
)


def _results(rows):
    base = dict(kind="heuristic", status="ok", failed=False, optimum=100.0, nfe=1000, seconds=1.0)
    return pd.DataFrame([{**base, **r} for r in rows])


def test_hitting_times_by_hand():
    # optimum 100; history: eval 1 cost 150 (gap .5), eval 10 cost 105 (.05), eval 90 cost 100.5 (5e-3),
    # eval 200 the optimum
    results = _results([dict(instance="a", model="m", solver="s", repetition=0, cost=100.0)])
    histories = {("a", "m", "s", 0): [[1, 150.0, 0.01], [10, 105.0, 0.02], [90, 100.5, 0.1], [200, 100.0, 0.3]]}
    hits = hitting_times(results, histories, {})
    by_target = dict(zip(hits["target"], hits["evals"]))
    assert by_target[1e-1] == 10 and by_target[1e-2] == 90 and by_target[1e-3] == 200
    assert by_target[1e-8] == 200 and by_target[SUCCESS_RTOL] == 200
    assert hits.loc[hits["target"] == 1e-1, "seconds"].item() == 0.02
    assert len(hits) == len(GAP_TARGETS) and hits["reached"].all()


def test_a_target_never_reached_and_a_failed_run_keep_their_spend():
    results = _results([dict(instance="a", model="m", solver="s", repetition=0, cost=120.0, nfe=500),
                        dict(instance="a", model="m", solver="s", repetition=1, cost=math.inf, failed=True, nfe=7)])
    histories = {("a", "m", "s", 0): [[1, 120.0, 0.1]], ("a", "m", "s", 1): [[1, 100.0, 0.1]]}
    hits = hitting_times(results, histories, {})
    run0, run1 = hits[hits["repetition"] == 0], hits[hits["repetition"] == 1]
    assert not run0["reached"].any() and (run0["nfe"] == 500).all()    # gap 0.2 > every target
    assert not run1["reached"].any() and (run1["nfe"] == 7).all()      # a failed run reaches nothing


def test_ert_at_optimal_equals_coco_ert_and_its_interval_holds_it():
    rng = np.random.default_rng(3)
    rows, histories = [], {}
    for k in range(40):
        hit = rng.random() < 0.6
        first = int(rng.integers(5, 900))
        rows.append(dict(instance="a", model="m", solver="s", repetition=k, cost=100.0 if hit else 101.0))
        histories[("a", "m", "s", k)] = [[1, 130.0, 0.0], [first, 100.0 if hit else 101.0, 0.1], [1000, 100.0 if hit
                                                                                             else 101.0, 0.2]]
    results = _results(rows)
    hits = hitting_times(results, histories, {})
    ert = ert_by_size(hits)
    optimal = ert[ert["target"] == "optimal"].iloc[0]
    success = np.array([r["cost"] == 100.0 for r in rows])
    first = np.array([histories[("a", "m", "s", k)][1][0] for k in range(40)], dtype=float)
    assert optimal["ert"] == pytest.approx(expected_running_time(success, np.full(40, 1000.0), first))
    assert optimal["ci_low"] <= optimal["ert"] <= optimal["ci_high"] < math.inf


def test_bootstrap_intervals_are_seeded_by_cell_and_exact_at_the_ends():
    x = np.array([0.0, 0.0, 0.1, 0.3, 0.2, 0.0, 0.5])
    assert mean_interval(x, cell_rng("i", "m", "s")) == mean_interval(x, cell_rng("i", "m", "s"))
    low, high = mean_interval(x, cell_rng("i", "m", "s"))
    assert low <= x.mean() <= high and low >= 0 and high <= 0.5
    assert median_interval(np.full(9, 0.25), cell_rng(1)) == (0.25, 0.25)
    # no success anywhere: ERT infinite at both ends; all success with equal spend: degenerate interval
    assert ert_interval(np.zeros(5, bool), np.full(5, 10.0), cell_rng(2)) == (math.inf, math.inf)
    assert ert_interval(np.ones(5, bool), np.full(5, 10.0), cell_rng(2)) == (10.0, 10.0)
    # one success in 30: most resamples hold it, some do not, so the upper end is infinite
    reached = np.zeros(30, bool)
    reached[0] = True
    assert ert_interval(reached, np.full(30, 10.0), cell_rng(3))[1] == math.inf


def test_ecdf_fractions_by_hand():
    results = _results([dict(instance="a", model="m", solver="s", repetition=0, cost=100.0),
                        dict(instance="a", model="m", solver="s", repetition=1, cost=150.0)])
    histories = {("a", "m", "s", 0): [[1, 109.0, 0.0], [50, 100.0, 0.1]], ("a", "m", "s", 1): [[1, 150.0, 0.0]]}
    overall, panels = ecdf_panels(hitting_times(results, histories, {}))
    x, y = overall.curves["s"]
    # run 0 reaches 1e-1 at eval 1 and the 8 finer targets at eval 50; run 1 reaches none: 18 pairs
    assert list(x) == [1.0] + [50.0] * 8 and y[-1] == pytest.approx(9 / 18) and y[0] == pytest.approx(1 / 18)
    assert len(panels) == 1 and panels[0].cells == 1


def test_gap_bands_count_runs_before_their_first_evaluation_as_infinitely_far():
    results = _results([dict(instance="a", model="m", solver="s", repetition=k, cost=100.0, nfe=100)
                        for k in range(3)])
    histories = {("a", "m", "s", 0): [[1, 200.0, 0], [100, 100.0, 0]],
                 ("a", "m", "s", 1): [[1, 110.0, 0]], ("a", "m", "s", 2): [[50, 150.0, 0]]}
    band = gap_bands(results, histories)["s"]
    at1 = np.flatnonzero(band.evals == 1)[0]
    assert band.median[at1] == 1.0 and band.q75[at1] == math.inf   # gaps 1, 0.1, inf at eval 1
    assert band.median[-1] == pytest.approx(0.1) and band.q25[-1] == GAP_FLOOR


def test_performance_ratios_by_hand():
    rows = []
    for name, costs in (("a", {"x": 100.0, "y": 110.0, "z": math.inf}), ("b", {"x": 120.0, "y": 100.0, "z": 100.0})):
        for solver, cost in costs.items():
            rows.append(dict(instance=name, model="m", solver=solver, repetition=0, cost=cost,
                             failed=not math.isfinite(cost)))
    results = _results(rows)
    histories = {(r["instance"], "m", r["solver"], 0): [[1, r["cost"], 0.5]] for r in rows if math.isfinite(r["cost"])}
    ratios = performance_ratios(results, hitting_times(results, histories, {}))
    final = ratios[ratios["measure"] == "final cost"].set_index(["instance", "solver"])["ratio"]
    assert final[("a", "y")] == pytest.approx(1.1) and final[("a", "z")] == math.inf and final[("b", "x")] == 1.2
    x, y = profile_curves(ratios, "final cost")["z"]
    assert list(x) == [1.0] and list(y) == [0.5]                    # best on b, infinite on a


def test_friedman_and_nemenyi_agree_with_scipy_and_the_formula():
    rng = np.random.default_rng(7)
    rows = []
    for block in range(12):
        for k, solver in enumerate(["p", "q", "r", "s"]):
            gap = max(0.0, rng.normal(0.01 * k, 0.01))
            rows.append(dict(instance=f"i{block}", model="m", solver=solver, repetition=0, cost=100 * (1 + gap),
                             gap=gap))
    results = _results(rows)
    histories = {(r["instance"], "m", r["solver"], 0): [[1, r["cost"], 0.0]] for r in rows}
    test = friedman(results, hitting_times(results, histories, {}))
    table = pd.DataFrame(rows).pivot(index="instance", columns="solver", values="gap")
    expected = friedmanchisquare(*[table[c].to_numpy() for c in ["p", "q", "r", "s"]])
    assert test.statistic == pytest.approx(expected.statistic) and test.p == pytest.approx(expected.pvalue)
    assert test.kendall_w == pytest.approx(expected.statistic / (12 * 3))
    ranks = table.rank(axis=1).mean()
    rows_out = {(r["solver"], r["reference"]): r for r in rank_test_rows(test) if r["test"] == "nemenyi"}
    q = abs(ranks["p"] - ranks["s"]) / math.sqrt(4 * 5 / (6 * 12))
    assert rows_out[("p", "s")]["statistic"] == pytest.approx(q)
    assert rows_out[("p", "s")]["p"] == pytest.approx(studentized_range.sf(q * math.sqrt(2), 4, np.inf))
    assert test.critical_difference == pytest.approx(2.569 * math.sqrt(4 * 5 / 72), rel=1e-3)  # Demsar Table 5a


def test_a_sweep_writes_the_figures_at_150_dpi_and_the_tables(tmp_path):
    from PIL import Image
    inst = tmp_path / "inst"
    inst.mkdir()
    for k, n in enumerate((3, 4)):
        doc = simple_doc(name=f"i{k}", uavs=[[0, 10 * i] for i in range(n)], tasks=[[100, 10 * i + k] for i in range(n)])
        doc["generator"] = {"layout": "uniform", "seed": k}
        (inst / f"i{k}.json").write_text(json.dumps(doc))
    proc = cli("run", "--instances", inst, "--out", tmp_path / "o", "--solvers", "lsa", "paper-de", "random-search",
               "greedy", "--runs", "4", "--budget", "300", "--models", "euclidean", "fast", "--quiet")
    assert proc.returncode == 0, proc.stderr
    out = tmp_path / "o"
    report = (out / "report.md").read_text()
    for name in ("ecdf-all.png", "ecdf-by-family-and-size.png", "ert-vs-n-0.png", "performance-profiles.png",
                 "critical-difference.png"):
        assert f"plots/{name}" in report, name
        assert Image.open(out / "plots" / name).info["dpi"][0] >= 149.9
    for section in ("## Anytime performance: ECDF over gap targets", "## Expected running time against n",
                    "## Performance profiles", "## Across instances: Friedman test"):
        assert section in report
    assert report.index("## Anytime performance") < report.index("## Every instance x model x solver")
    tests = pd.read_csv(out / "tests.csv")
    assert (tests["test"] == "friedman").sum() == 1 and (tests["test"] == "nemenyi").sum() == 3
    summary = pd.read_csv(out / "summary.csv")
    heur = summary[(summary["kind"] == "heuristic") & (summary["runs"] > 1)]
    assert (heur["gap_mean_ci_low"] <= heur["gap_mean"] + 1e-15).all()
    assert (heur["gap_mean"] <= heur["gap_mean_ci_high"] + 1e-15).all()
    # the Friedman row can be recomputed from results.csv
    results = pd.read_csv(out / "results.csv")
    heur_runs = results[results["kind"] == "heuristic"].copy()
    heur_runs["gap"] = heur_runs["gap"].where(heur_runs["gap"] > SUCCESS_RTOL, 0.0)  # optimal ties
    table = heur_runs.pivot_table(index=["instance", "model"], columns="solver", values="gap", aggfunc="mean")
    row = tests[tests["test"] == "friedman"].iloc[0]
    solvers = row["solver"].split()
    ranks = table[solvers].rank(axis=1).to_numpy()
    if not (ranks == ranks[:, :1]).all():
        assert row["statistic"] == pytest.approx(friedmanchisquare(*table[solvers].to_numpy().T).statistic)
