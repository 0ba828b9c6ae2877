"""The evidence behind the report's sentences: attainability, rounding bounds, solver parameters, families."""

from __future__ import annotations

import itertools

import numpy as np
import pandas as pd
import pytest
from helpers import ROOT, cli_here, simple_doc

import allocbench
from allocbench.studies.attainability import AssignmentCosts, attainability_many, printed_half_width
from allocbench.studies.rounding import check_summary


def cli(*args):
    return cli_here(*args)


def all_costs(costs):
    n_uavs, n_tasks = costs.shape
    if n_uavs <= n_tasks:
        return np.array([costs[np.arange(n_uavs), p].sum() for p in itertools.permutations(range(n_tasks), n_uavs)])
    return np.array([costs[np.array(p), np.arange(n_tasks)].sum() for p in itertools.permutations(range(n_uavs), n_tasks)])


# -- 1. attainability ------------------------------------------------------------------------------

@pytest.mark.parametrize("shape", [(1, 1), (3, 3), (5, 5), (4, 7), (7, 4), (8, 8)])
def test_meet_in_the_middle_counts_match_brute_force(shape):
    rng = np.random.default_rng(sum(shape))
    costs = rng.integers(0, 30, shape).astype(float)
    everything = all_costs(costs)
    enumerated = AssignmentCosts(costs)
    for low, high in [(0, 1e9), (20, 25), (float(everything[0]), float(everything[0])), (-5, -1)]:
        assert enumerated.count(low, high) == int(((everything >= low) & (everything <= high)).sum())
    for value in (float(everything.mean()) + 0.3, -10.0, 1e6):
        assert enumerated.nearest(value) == everything[np.argmin(np.abs(everything - value))]


def test_values_that_are_costs_of_known_assignments_all_match():
    costs = np.random.default_rng(3).uniform(0, 100, (7, 7))
    values = [round(float(costs[np.arange(7), p].sum()), 4) for p in
              (np.random.default_rng(s).permutation(7) for s in range(10))]
    found = attainability_many(costs, values, printed_half_width(values))
    assert all(f.attainable for f in found) and all(f.matches >= 1 for f in found)
    assert all(abs(f.nearest_cost - f.value) <= 5e-5 for f in found)


def test_values_shifted_off_the_lattice_never_match():
    costs = np.random.default_rng(4).integers(0, 100, (6, 6)).astype(float)  # every cost is a whole number
    values = [float(v) + 0.5 for v in all_costs(costs)[:20]]
    found = attainability_many(costs, values, 0.05)
    assert not any(f.attainable for f in found)
    assert all(abs(f.nearest_cost - f.value) == 0.5 for f in found)
    assert all(f.expected_by_chance < 1 for f in found)


def test_the_papers_complex_figures_are_at_chance_level_and_the_report_says_so(tmp_path):
    inst = allocbench.load_instance(ROOT / "instances" / "paper" / "complex-no-zone.json")
    ref = inst.reference[0]
    found = attainability_many(allocbench.cost_matrix(inst, "euclidean"), list(ref.values), 0.5e-4)
    assert sum(f.attainable for f in found) == 1 and 1.0 < sum(f.expected_by_chance for f in found) < 3.0
    (tmp_path / "inst").mkdir()
    (tmp_path / "inst" / "c.json").write_text((ROOT / "instances" / "paper" / "complex-no-zone.json").read_text())
    proc = cli("run", "--instances", tmp_path / "inst", "--out", tmp_path / "o", "--solvers", "lsa", "--no-plots",
               "--quiet")
    assert proc.returncode == 0, proc.stderr
    figures = pd.read_csv(tmp_path / "o" / "references.csv")
    assert list(figures.columns) == ["instance", "model", "source", "figure", "value", "attainable", "nearest_cost",
                                     "expected_by_chance", "matches"]
    assert len(figures) == 32 and set(figures["figure"]) >= {"best", "worst", "values[0]", "values[29]"}
    text = (tmp_path / "o" / "report.md").read_text()
    assert "1 of 30 published figures are the cost of some assignment" in text
    assert "that is chance level, so the published figures cannot be reproduced" in text
    assert "unambiguous" not in text


def test_more_than_eleven_is_not_checked():
    costs = np.zeros((12, 12))
    (result,) = attainability_many(costs, [0.0], 0.5)
    assert result.attainable is None


# -- 2. rounding bounds ----------------------------------------------------------------------------

def test_a_variance_rounding_explains_and_one_it_does_not():
    rng = np.random.default_rng(5)
    true = rng.normal(1000, 40, 30)
    printed = [round(float(v), 4) for v in true]
    stated = round(float(np.var(true, ddof=1)), 4)  # the variance of the unrounded values
    (check,) = [c for c in check_summary(printed, {"variance": stated}, 0.5e-4) if c.statistic == "variance"]
    assert check.consistent and check.convention == "sample (n - 1)" and check.bound > abs(check.difference)
    (wrong,) = check_summary(printed, {"variance": stated + 0.05}, 0.5e-4)
    assert not wrong.consistent and wrong.difference == pytest.approx(0.05, abs=1e-3)
    (population,) = check_summary(printed, {"variance": round(float(np.var(true)), 4)}, 0.5e-4)
    assert population.consistent and population.convention == "population (n)"


@pytest.mark.parametrize("stated, convention", [(2.5, "average of the two middle values"),
                                               (2.0, "lower middle value"), (3.0, "upper middle value")])
def test_the_three_median_conventions_are_named(stated, convention):
    (check,) = check_summary([1.0, 2.0, 3.0, 4.0], {"median": stated}, 0.5e-4)
    assert check.consistent and check.convention == convention


def test_a_mean_off_by_more_than_rounding_is_flagged_with_its_bound():
    values = [1.0, 2.0, 3.0]
    (ok,) = check_summary(values, {"mean": 2.00005}, 0.5e-4, 0.5e-5)
    (bad,) = check_summary(values, {"mean": 2.0002}, 0.5e-4, 0.5e-5)
    assert ok.consistent and not bad.consistent and bad.bound == pytest.approx(0.5e-4 + 0.5e-5)


def test_the_papers_summary_rows_in_the_committed_report():
    text = (ROOT / "reports" / "main" / "report.md").read_text()
    assert ("the stated mean 51188.2277 is not the arithmetic mean of its 30 printed values (51185.7277): the "
            "difference +2.5000 exceeds the 0.0001 rounding can explain") in text
    row = next(line for line in text.splitlines() if line.startswith("| paper-complex-one-zone | variance |"))
    assert "| sample (n - 1) | -0.0007 | 0.0032 | yes |" in row
    assert "different conventions" in text


# -- 3. solver parameters --------------------------------------------------------------------------

def test_a_parameter_changes_a_run_and_the_default_is_faithful():
    costs = allocbench.cost_matrix(allocbench.load_instance(ROOT / "instances" / "paper" / "simple-r5.json"), "fast")
    default = allocbench.solve(costs, "paper-de", seed=3, budget=2000)
    stated = allocbench.solve(costs, "paper-de", seed=3, budget=2000, params={"tie_break": "stable"})
    changed = allocbench.solve(costs, "paper-de", seed=3, budget=2000, params={"tie_break": "random"})
    labelled = allocbench.solve(costs, "paper-de[tie_break=random]", seed=3, budget=2000)
    assert [h[:2] for h in default.history] == [h[:2] for h in stated.history]
    assert [h[:2] for h in changed.history] != [h[:2] for h in default.history]
    assert [h[:2] for h in changed.history] == [h[:2] for h in labelled.history]
    assert changed.solver == "paper-de[tie_break=random]" and default.solver == "paper-de"
    assert allocbench.solve(costs, "paper-de[budget=2100]", seed=3, budget=2000).nfe == 2100
    assert allocbench.solve(costs, "paper-de[generations=3]", seed=3).nfe == 400


@pytest.mark.parametrize("params, message", [
    ({"tie_breaks": "random"}, "unknown parameter 'tie_breaks'; did you mean 'tie_break'?"),
    ({"F": "big"}, "parameter F must be a finite number, got 'big'"),
    ({"tie_break": "sometimes"}, "parameter tie_break must be one of 'stable', 'random'"),
    ({"population": 2.5}, "parameter population must be a whole number"),
    ({"budget": -1}, "parameter budget must be a whole number >= 1"),
])
def test_bad_parameters_are_rejected_by_name(params, message):
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)").replace("?", r"\?")):
        allocbench.solve([[1.0, 2.0], [2.0, 1.0]], "paper-de", params=params)


@pytest.mark.parametrize("label, message", [
    ("paper-de[tie_breaks=random]", "unknown parameter 'tie_breaks'"),
    ("paper-de[F=big]", "parameter F must be a finite number"),
    ("paper-de[F]", "is not key=value"),
])
def test_bad_parameters_on_the_command_line_are_one_line_exit_2(tmp_path, write_instance, label, message):
    path = write_instance(simple_doc())
    for args in (["solve", path, "--solver", label], ["run", "--instances", path.parent, "--out", tmp_path / "o",
                                                      "--solvers", "lsa", label]):
        proc = cli(*args)
        assert proc.returncode == 2 and message in proc.stderr and proc.stderr.count("\n") == 1, proc.stderr


def test_parameters_in_a_run_list_are_their_own_solvers(tmp_path, write_instance):
    path = write_instance(simple_doc())
    proc = cli("run", "--instances", path.parent, "--out", tmp_path / "o", "--solvers", "lsa", "paper-de",
               "paper-de[CR=0.5]", "--runs", "2", "--budget", "400", "--no-plots", "--quiet")
    assert proc.returncode == 0, proc.stderr
    summary = pd.read_csv(tmp_path / "o" / "summary.csv")
    assert {"paper-de", "paper-de[CR=0.5]"} <= set(summary["solver"])


def test_user_callables_receive_their_parameters():
    def reads_params(problem, rng):
        assert problem.params == {"alpha": 3, "mode": "fast"}
        return list(range(problem.n_uavs))
    result = allocbench.solve([[1.0, 2.0], [2.0, 1.0]], reads_params, params={"alpha": 3, "mode": "fast"})
    assert result.status == "feasible" and result.solver == "reads_params[alpha=3,mode=fast]"


# -- 3b. the sensitivity section, 4. families, 5. stated meanings ----------------------------------

def test_the_sensitivity_section_tests_each_reading_with_fisher():
    from scipy.stats import fisher_exact
    text = (ROOT / "reports" / "main" / "report.md").read_text()
    section = text.split("## Which reading of the paper's DE changes the result", 1)[1].split("\n## ", 1)[0]
    for variant in ("paper-de[tie_break=random]", "paper-de[donors=include-target]", "paper-de[budget=20100]"):
        assert f"| {variant} |" in section
    results = pd.read_csv(ROOT / "reports" / "main" / "results.csv")
    cell = results[(results["instance"] == "paper-complex-two-zones") & (results["model"] == "fast")]
    base, other = cell[cell["solver"] == "paper-de"], cell[cell["solver"] == "paper-de[tie_break=random]"]
    table = [[int(other["success"].sum()), len(other) - int(other["success"].sum())],
             [int(base["success"].sum()), len(base) - int(base["success"].sum())]]
    p = fisher_exact(table)[1]
    row = next(line for line in section.splitlines()
               if line.startswith("| paper-complex-two-zones | fast | paper-de[tie_break=random] |"))
    assert row.rstrip(" |").endswith(f"{p:.3g}")
    assert "| mean evals | mean s | p vs default |" in section  # wall time beside evaluations


def test_the_suite_is_never_pooled_across_families():
    text = (ROOT / "reports" / "main" / "report.md").read_text()
    section = text.split("## Random suite: heuristics by source and size", 1)[1].split("\n## ", 1)[0]
    problems = ("", "gap ", "bottleneck ", "routing total ", "routing makespan ", "routing prize ")
    layouts = [f"| {problem}{layout} |" for problem in problems  # routing: one source per objective
               for layout in ("corridor", "uniform", "or-library", "mtsplib", "domain")]  # or-library: convert-gap
    rows = [line for line in section.splitlines() if line.startswith(tuple(layouts))]  # one problem x layout each
    header = next(line for line in section.splitlines() if line.startswith("| source |"))
    assert rows and len(rows) == len([line for line in section.splitlines() if line.startswith("| ")]) - 1
    assert "instance mean gaps: min" in header and "success (gap <= 1e-9)" in header


def test_success_rates_state_their_tolerance_and_lsa_its_proof_time():
    text = (ROOT / "reports" / "main" / "report.md").read_text()
    for line in text.splitlines():
        if line.startswith("| ") and "success" in line and "---" not in line and "|---" not in line:
            if any(word in line for word in ("success |", "success [", "success (")):
                assert "1e-9" in line, line
    scaling = (ROOT / "reports" / "scaling" / "scaling.md").read_text()
    assert "LSA proof s (solve + certificate)" in scaling and "(solve " in scaling and "+ certificate " in scaling
    assert "## Random suite at equal wall time" in text


def test_the_readme_summary_matches_the_committed_reports():
    import re
    readme = (ROOT / "README.md").read_text()
    section = readme.split("## What the committed reports show", 1)[1].split("\n## ", 1)[0]
    reports = "".join((ROOT / "reports" / name).read_text() for name in (
        "main/report.md", "scaling/scaling.md", "libraries/report.md", "engines/report.md", "wall-time/report.md"))
    numbers = set(re.findall(r"(?<![\w.])\d+\.\d+%?", section))
    assert len(numbers) >= 8
    missing = [n for n in sorted(numbers) if n not in reports]
    assert not missing, f"README figures not in the committed reports: {missing}"
