"""The report's statistical rules, each against scipy/statsmodels or a hand computation: Holm, the
least p-value and power of a test, unproven cells, one ERT, distinct Friedman blocks, typed
columns, pooled comparisons, named leaders and the generated column documentation."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from helpers import cli_here
from scipy.stats import fisher_exact, mannwhitneyu, permutation_test

from allocbench.analysis.columns import RESULT_FIELDS, SUMMARY_FIELDS, TEST_FIELDS, readme_with_columns
from allocbench.analysis.metrics import results_frame, summary_frame
from allocbench.analysis.profiles import distinct_blocks
from allocbench.analysis.significance import compare_samples, holm, least_p, null_wording, power_large

ROOT = Path(__file__).resolve().parent.parent


# -- multiple testing, least p-values and power -----------------------------------------------------

def test_holm_matches_the_hand_computation_and_keeps_nan():
    # sorted 0.01, 0.03, 0.04 -> 3 x 0.01, max(0.03, 2 x 0.03), max(0.06, 1 x 0.04)
    adjusted = holm(np.array([0.01, 0.04, np.nan, 0.03]))
    assert adjusted[[0, 1, 3]] == pytest.approx([0.03, 0.06, 0.06])
    assert math.isnan(adjusted[2])


@pytest.mark.parametrize("n, m", [(3, 3), (4, 6), (1, 30), (5, 2)])
def test_least_p_is_what_the_most_extreme_data_give(n, m):
    x, y = np.arange(n, dtype=float), np.arange(n, n + m, dtype=float)  # every x below every y
    row = compare_samples(x, np.ones(n, bool), y, np.zeros(m, bool))
    gap, success = row[0], row[1]
    assert gap["p"] == pytest.approx(gap["min_p"], rel=1e-6)
    assert success["min_p"] == pytest.approx(fisher_exact([[n, 0], [0, m]])[1])
    assert success["p"] == pytest.approx(success["min_p"])
    if n > 1 and m > 1 and math.comb(n + m, n) <= 9_999:  # exact: scipy's own exact permutation p
        def u(a, b, axis):
            return mannwhitneyu(a, b, axis=axis, method="asymptotic").statistic
        exact = permutation_test((x, y), u, permutation_type="independent", n_resamples=np.inf, vectorized=True)
        assert gap["min_p"] == pytest.approx(exact.pvalue)


def test_three_runs_a_side_can_never_be_significant_and_say_so():
    assert least_p("mann-whitney-u", "exact", 3, 3) == pytest.approx(0.1)
    assert least_p("sign", "exact", 1, 3) == pytest.approx(0.25)
    assert power_large("sign", 1, 3) == 0.0  # no outcome of 3 runs rejects at 0.05
    words = null_wording(1.0, 3, 3, power_large("mann-whitney-u", 3, 3))
    assert words.startswith("not detected with 3 against 3 runs") and "no better" not in words


def test_power_grows_with_runs_and_matches_statsmodels():
    from statsmodels.stats.power import TTestIndPower
    powers = [power_large("mann-whitney-u", n, n) for n in (5, 10, 30, 100)]
    assert powers == sorted(powers) and powers[-1] > 0.99
    expected = TTestIndPower().power(effect_size=0.8, nobs1=30 * 3 / math.pi, alpha=0.05, ratio=1.0)
    assert power_large("mann-whitney-u", 30, 30) == pytest.approx(expected)
    # the sign test's power by hand: 10 untied runs reject at k <= 1 or k >= 9; P(k >= 9 | p = 0.714) + P(k <= 1)
    from scipy.stats import binom
    by_hand = binom.sf(8, 10, 0.714) + binom.cdf(1, 10, 0.714)
    assert power_large("sign", 1, 10) == pytest.approx(by_hand)


# -- unproven cells, feasibility, skipped rows, one ERT --------------------------------------------

def _record(solver, cost, *, kind="heuristic", status="feasible", proven=False, rep=0, history=(), nfe=100,
            nfe_to_best=50, problem="gap", lower=None, instance="g"):
    return dict(instance=instance, model="matrix", solver=solver, kind=kind, status=status, cost=cost,
                proven=proven, repetition=rep, seed=rep, nfe=nfe, nfe_to_best=nfe_to_best, seconds=0.1,
                history=[list(p) for p in history], problem=problem, assignment=[0, 1], lower_bound=lower)


def test_an_unproven_cell_has_no_success_rate_or_gap_but_feasibility_and_at_most():
    records = [_record("milp", 12.0, kind="exact", status="time_limit", lower=10.0),
               _record("tabu", 11.0, rep=0), _record("tabu", 12.0, rep=1),
               _record("de", math.inf, status="no_feasible", rep=0), _record("de", 13.0, rep=1)]
    results = results_frame(records)
    heur = results[results["kind"] == "heuristic"]
    assert heur["success"].isna().all() and heur["gap"].isna().all()
    assert list(heur.sort_values(["solver", "repetition"])["feasible"]) == [False, True, True, True]
    assert heur.loc[heur["solver"] == "tabu", "gap_at_most"].tolist() == pytest.approx([0.1, 0.2])
    summary = summary_frame(results, {}).set_index("solver")
    assert summary["success_rate"].isna().all() and summary["ert_nfe"].isna().all()
    assert summary.loc["de", "feasible"] == 1 and summary.loc["tabu", "feasible"] == 2
    assert summary.loc["tabu", "gap_at_most_mean"] == pytest.approx(0.15)
    from allocbench.analysis.significance import cell_tests
    tests = cell_tests(results, reference="de")
    assert set(tests["measure"]) == {"cost", "feasible"}  # what is known is tested, not NaN against NaN


def test_skipped_rows_have_no_success_and_infeasible_runs_no_gap():
    records = [_record("lsa", 5.0, kind="exact", status="optimal", proven=True, problem="lap"),
               _record("de", 5.0, problem="lap", history=[(1, 9.0), (40, 5.0)], nfe_to_best=40),
               _record("de", 6.0, problem="lap", rep=1, history=[(1, 9.0), (70, 6.0)])]
    skipped = [dict(instance="g", model="matrix", solver="tabu", kind="heuristic", status="skipped", repetition=0,
                    problem="lap", seed=3, nfe=0, nfe_to_best=0, budget=100)]
    results = results_frame(records, skipped)
    row = results[results["status"] == "skipped"].iloc[0]
    assert pd.isna(row["success"]) and pd.isna(row["feasible"]) and pd.isna(row["gap"])
    assert results.groupby("solver")["success"].mean()["lsa"] == 1.0
    assert results.loc[results["solver"] == "de", "gap"].tolist() == pytest.approx([0.0, 0.2])
    assert not (results["gap"].astype(float) < 0).any() and "-0.0" not in results["gap"].astype(str).tolist()


def test_ert_is_the_first_hit_of_the_primary_objective():
    """A bottleneck run first reaches the optimal longest flight at 100 evaluations and improves the
    tie-breaking total until 900 (nfe_to_best): ERT counts 100, as the report's ERT table does."""
    from allocbench.analysis.profiles import ert_by_size, hitting_times
    records = [_record("thr", 7.0, kind="exact", status="optimal", proven=True, problem="bottleneck"),
               _record("de", 7.0, problem="bottleneck", history=[(1, 9.0), (100, 7.0), (900, 7.0)],
                       nfe=1000, nfe_to_best=900),
               _record("de", 8.0, problem="bottleneck", rep=1, history=[(1, 9.0), (50, 8.0)], nfe=1000)]
    results = results_frame(records)
    de = results[results["solver"] == "de"].sort_values("repetition")
    assert de["nfe_to_optimum"].iloc[0] == 100 and math.isnan(de["nfe_to_optimum"].iloc[1])
    summary = summary_frame(results, {}).set_index("solver")
    assert summary.loc["de", "ert_nfe"] == pytest.approx((100 + 1000) / 1)
    histories = {("g", "matrix", "de", r["repetition"]): r["history"] for r in records if r["solver"] == "de"}
    ert = ert_by_size(hitting_times(results, histories, {}))
    assert ert.loc[ert["target"] == "optimal", "ert"].iloc[0] == pytest.approx(summary.loc["de", "ert_nfe"])


# -- Friedman blocks -------------------------------------------------------------------------------

def test_identical_matrices_merge_and_each_instance_is_one_block():
    index = pd.MultiIndex.from_tuples([("a", "exact"), ("a", "euclidean"), ("b", "exact"), ("c", "exact")],
                                      names=["instance", "model"])
    table = pd.DataFrame({"x": [0.1, 0.3, 0.2, 0.0], "y": [0.2, 0.2, 0.1, 0.0]}, index=index)
    keys = {("a", "exact"): "k1", ("a", "euclidean"): "k2", ("b", "exact"): "k1", ("c", "exact"): "k3"}
    blocks, words = distinct_blocks(table, keys)
    # b repeats a/exact's data and merges into a's block; a is one block (mean over its 2 distinct models)
    assert list(blocks.index) == ["a", "c"]
    assert blocks.loc["a", "x"] == pytest.approx(((0.1 + 0.2) / 2 + 0.3) / 2)
    assert "one block per instance (2)" in words and "1 repeat the data" in words


# -- the files as a user reads them ----------------------------------------------------------------

@pytest.fixture(scope="module")
def small_sweep(tmp_path_factory):
    root = tmp_path_factory.mktemp("stats")
    inst = root / "inst"
    inst.mkdir()
    rng = np.random.default_rng(5)
    for k in range(3):
        (inst / f"m{k}.json").write_text(json.dumps({"name": f"m{k}", "costs": rng.uniform(1, 50, (6, 6)).tolist()}))
    (inst / "g.json").write_text(json.dumps({"name": "g", "problem": "gap", "costs": rng.uniform(1, 9, (2, 5)).tolist(),
                                             "weights": rng.uniform(1, 4, (2, 5)).tolist(), "capacities": [7, 7]}))
    proc = cli_here("run", "--instances", inst, "--out", root / "o", "--solvers", "lsa", "paper-de", "greedy",
                   "random-search", "gap-tabu", "milp-cvxpy", "--runs", "3", "--budget", "300", "--quiet")
    assert proc.returncode in (0, 1), proc.stderr
    return root / "o"


def test_integer_columns_read_back_as_integers_and_seed_pastes(small_sweep):
    results = pd.read_csv(small_sweep / "results.csv")
    for column in ("seed", "nfe", "nfe_to_best", "budget", "repetition"):
        assert pd.api.types.is_integer_dtype(results[column]), column
    assert "." not in (small_sweep / "results.csv").read_text().split("\n")[1].split(",")[3]
    run = results[(results["solver"] == "paper-de") & (results["instance"] == "m1")].iloc[1]
    proc = cli_here("solve", small_sweep.parent / "inst" / "m1.json", "--solver", "paper-de", "--budget", "300",
                   "--seed", str(run["seed"]), "--model", run["model"])
    assert proc.returncode == 0, proc.stderr
    assert f"{run['cost']:.6f}" in proc.stdout  # the pasted seed reproduces the run
    skipped = results[results["status"] == "skipped"]
    assert len(skipped) and skipped["success"].isna().all()
    assert results.groupby("solver")["success"].mean()["lsa"] == 1.0


def test_report_opens_with_the_summary_and_keeps_the_paper_apart(small_sweep):
    text = (small_sweep / "report.md").read_text()
    headings = [line for line in text.split("\n") if line.startswith("#")]
    assert headings[1] == "## Summary"
    assert headings.index("# Appendix") > headings.index("## Statistical comparisons against paper-de")
    assert "no better" not in text
    assert "cannot be significant (sizes)" in text  # 3 runs a side: the table says no cell could be


def test_compare_says_what_the_design_can_detect_and_warns_of_differences(small_sweep, tmp_path):
    other = tmp_path / "b"
    proc = cli_here("run", "--instances", small_sweep.parent / "inst", "--out", other, "--solvers", "lsa", "paper-de",
                   "--runs", "3", "--budget", "60", "--no-plots", "--quiet")
    assert proc.returncode in (0, 1), proc.stderr
    proc = cli_here("compare", small_sweep, other, "--out", tmp_path / "c")
    assert proc.returncode == 0, proc.stderr
    text = (tmp_path / "c" / "compare.md").read_text()
    assert "the sweeps differ in evaluation budget: A 300, B 60" in text
    assert "no per-cell difference can be significant in this design" in text
    assert "## Pooled over cells" in text
    pooled = __import__("allocbench.harness.sweep_compare", fromlist=["x"]).pooled_tests
    cells = pd.DataFrame(dict(solver=["s"] * 8, gap_a=np.zeros(8), gap_b=np.linspace(0.1, 0.8, 8)))
    row = pooled(cells, 0.05).iloc[0]
    from scipy.stats import wilcoxon
    assert row["p"] == pytest.approx(wilcoxon(np.linspace(0.1, 0.8, 8)).pvalue) and row["pooled"] == "worse"
    assert row["min_p"] == pytest.approx(2 * 0.5 ** 8)


def test_readme_column_tables_are_the_generated_ones():
    readme = (ROOT / "docs" / "explanation" / "report.md").read_text()
    assert readme_with_columns(readme) == readme, ("run: python -m allocbench.analysis.columns "
                                                   "docs/explanation/report.md")
    for fields in (RESULT_FIELDS, SUMMARY_FIELDS, TEST_FIELDS):
        for name in fields:
            assert f"| `{name}` |" in readme


def test_frames_take_their_columns_from_the_one_record():
    from allocbench.analysis.metrics import RESULT_COLUMNS, SUMMARY_COLUMNS
    from allocbench.analysis.significance import TEST_COLUMNS
    assert RESULT_COLUMNS == list(RESULT_FIELDS) and SUMMARY_COLUMNS == list(SUMMARY_FIELDS)
    assert TEST_COLUMNS == list(TEST_FIELDS)
    assert list(RESULT_FIELDS)[:13] == ["instance", "model", "solver", "seed", "cost", "optimum", "gap", "success",
                                        "nfe", "nfe_to_best", "seconds", "status", "message"]  # design.md's order


# -- figures and wording ---------------------------------------------------------------------------

def test_a_solver_keeps_its_colour_whatever_else_ran():
    from allocbench.report.profile_plots import palette
    assert palette(["paper-de", "greedy"])["paper-de"] == palette(["paper-de", "zzz", "aaa"])["paper-de"]
    assert palette(["my:solver"])["my:solver"] == palette(["other", "my:solver"])["my:solver"]


def test_a_leader_inside_the_noise_is_not_named():
    from allocbench.analysis.profiles import EcdfPanel
    from allocbench.report.anytime import leader_sentence
    close = EcdfPanel("t", 1, {"a": (np.ones(5), np.ones(5)), "b": (np.ones(4), np.ones(4))}, {"a": 10, "b": 10},
                      per_run={"a": np.array([1, 1, 0.5, 0.7, 0.9]), "b": np.array([1, 0.5, 0.7, 0.9, 0.8])})
    sentence = leader_sentence(close)
    assert "no leader is named" in sentence
    apart = EcdfPanel("t", 1, {"a": (np.ones(5), np.ones(5)), "b": (np.ones(1), np.array([0.05]))}, {"a": 10, "b": 10},
                      per_run={"a": np.ones(30), "b": np.zeros(30)})
    from allocbench.analysis.profiles import ecdf_final
    assert ecdf_final(apart)["a"] > ecdf_final(apart)["b"]
    assert "most pairs reached by a" in leader_sentence(apart)


def test_wilson_interval_matches_statsmodels_and_negative_zero_is_zero():
    from statsmodels.stats.proportion import proportion_confint

    from allocbench.analysis.metrics import wilson_interval
    from allocbench.report.document import _fmt
    for wins, trials in ((0, 30), (7, 30), (30, 30), (1, 1), (46, 180)):
        assert wilson_interval(wins, trials) == pytest.approx(proportion_confint(wins, trials, method="wilson"))
    assert _fmt(-1e-12, "%") == "0.000%" and _fmt(-0.0, "%1") == "0.0%" and _fmt(-0.01, "%") == "-1.000%"
