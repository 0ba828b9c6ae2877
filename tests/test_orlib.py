"""OR-Library GAP files: the converter, and the engines against the published optima of gap1, gap2, gap12."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from test_cli import assert_one_line_error, cli

import allocbench
from allocbench.families import problem_data
from allocbench.instances.instance_file import load_instance
from allocbench.instances.orlib import OrlibError, convert_gap_file, read_gap_file

DATA = Path(__file__).parent / "data" / "orlib-gap"
# The optimal values of gap1-gap12 "when solved as maximisation problems" (Beasley, OR-Library, gapinfo).
PUBLISHED = {"gap1": [336, 327, 339, 341, 326], "gap2": [434, 436, 420, 419, 428],
             "gap12": [1451, 1449, 1433, 1447, 1446]}
SIZES = {"gap1": (5, 15), "gap2": (5, 20), "gap12": (10, 60)}


def profit_of(document: dict, cost: float) -> float:
    generator = document["generator"]
    return generator["jobs"] * generator["offset"] - cost


@pytest.mark.parametrize("stem", sorted(PUBLISHED))
def test_files_read_in_both_layouts(stem):
    problems = read_gap_file(DATA / f"{stem}.txt")
    assert len(problems) == 5
    assert all((p.n_agents, p.n_jobs) == SIZES[stem] for p in problems)
    stated = [p.stated_optimum for p in problems]
    # this copy of gap1 carries each optimum after the capacities; gap2 and gap12 are as OR-Library prints them
    assert stated == (PUBLISHED[stem] if stem == "gap1" else [None] * 5)


@pytest.mark.parametrize("stem", sorted(PUBLISHED))
def test_scip_proves_every_published_optimum(stem, tmp_path):
    optima = None if stem == "gap1" else PUBLISHED[stem]  # gap1 states its own
    paths = convert_gap_file(DATA / f"{stem}.txt", tmp_path, "max", optima)
    assert [p.name for p in paths] == [f"{stem}-{k}.json" for k in range(1, 6)]
    for path, published in zip(paths, PUBLISHED[stem]):
        document = json.loads(path.read_text())
        result = allocbench.solve(problem_data(load_instance(path), "matrix"), solver="milp-ortools")
        assert result.proven, result.message
        assert profit_of(document, result.cost) == published, path.name
        assert document["reference"][0]["best"] == result.cost


@pytest.mark.parametrize("solver", ["milp-cvxpy", "cpsat"])
def test_the_other_engines_agree_on_the_largest_problems(solver, tmp_path):
    paths = convert_gap_file(DATA / "gap12.txt", tmp_path, "max", PUBLISHED["gap12"])
    for path, published in list(zip(paths, PUBLISHED["gap12"]))[:2]:
        result = allocbench.solve(problem_data(load_instance(path), "matrix"), solver=solver)
        assert result.proven and profit_of(json.loads(path.read_text()), result.cost) == published


def test_the_transformation_is_stated_and_min_files_are_unchanged(tmp_path):
    problem = read_gap_file(DATA / "gap1.txt")[0]
    (path,) = convert_gap_file(DATA / "gap1.txt", tmp_path / "max", "max")[:1]
    document = json.loads(path.read_text())
    assert document["generator"]["offset"] == 25 and "25 - p_ij" in document["description"]
    assert document["costs"][0][:3] == [25 - 17, 25 - 21, 25 - 22]
    assert "375 - C" in document["description"]  # 15 jobs x offset 25
    kept = json.loads(convert_gap_file(DATA / "gap1.txt", tmp_path / "min", "min")[0].read_text())
    assert kept["costs"] == [list(row) for row in problem.costs] and "offset" not in kept["generator"]
    assert kept["reference"][0]["best"] == 336  # a minimisation reading keeps the figure as it is


def test_published_optima_are_judged_in_the_report(tmp_path):
    folder = tmp_path / "inst"
    (path,) = convert_gap_file(DATA / "gap1.txt", folder, "max")[:1]
    for extra in convert_gap_file(DATA / "gap1.txt", folder, "max")[1:]:
        extra.unlink()
    wrong = json.loads(path.read_text())
    wrong["name"], wrong["reference"][0]["best"] = "gap1-1-wrong", 38  # a profit of 337: beyond the optimum
    (folder / "gap1-1-wrong.json").write_text(json.dumps(wrong))
    proc = cli("run", "--instances", folder, "--solvers", "milp-ortools", "regret-greedy", "--runs", "2",
               "--out", tmp_path / "out", "--quiet")
    assert proc.returncode == 0, proc.stderr
    report = (tmp_path / "out" / "report.md").read_text()
    assert "1 of 2 equal the optimum proven here" in report
    assert "| gap1-1 | matrix |" in report and "equals the proven optimum" in report
    assert "below the proven optimum: no feasible assignment costs this little" in report
    assert "The paper's experiments" not in report  # a published gap optimum is not one of the paper's figures
    assert "| 0.1161 |" in report and "relative to that cost, not to the profit" in report  # 39 / (375 - 39)


@pytest.mark.parametrize("content, pattern", [
    # (8 numbers here would also be one problem of 2 agents x 1 job without the count: 9 are not)
    ("2\n1 2\n1 2\n1 1\n3\n4\n", r"bad\.txt: problem 2: agents and jobs: expected 2 numbers, the file ends after 1"),
    ("1\n1 2\n1 x\n", r"bad\.txt: number 5: expected a number, got 'x'"),
    ("1\n2 2\n1 2 3 4\n1 1 1 1\n3 3\n9 9 9\n", r"bad\.txt: 3 numbers left after the 1 problems"),
    ("1\n0 2\n", r"bad\.txt: problem 1: agents and jobs: expected two integers >= 1, got 0 2"),
    ("1\n1 2\n1 2\n5 5\n3\n", r"bad\.txt: problem 1: weights\[\*\]\[0\]: .*"),
])
def test_bad_files_are_one_line_errors(tmp_path, content, pattern):
    bad = tmp_path / "bad.txt"
    bad.write_text(content)
    assert_one_line_error(cli("convert-gap", bad, "--sense", "min", "--to", tmp_path / "out"), pattern)


def test_bad_arguments_are_one_line_errors(tmp_path):
    gap1 = DATA / "gap1.txt"
    assert_one_line_error(cli("convert-gap", gap1, "--sense", "max", "--to", tmp_path, "--optima", "1,2"),
                          r"--optima: .*gap1\.txt holds 5 problems, got 2 optima")
    assert_one_line_error(cli("convert-gap", tmp_path / "none.txt", "--sense", "max", "--to", tmp_path),
                          r"none\.txt: no such file")
    assert_one_line_error(cli("convert-gap", gap1, "--sense", "up", "--to", tmp_path), r"--sense")
    assert_one_line_error(cli("convert-gap", DATA, "--sense", "max", "--to", tmp_path, "--optima", "1,2,3,4,5"),
                          r"--optima: gives the optima of one file; for a folder use --values")
    folder = cli("convert-gap", DATA, "--sense", "max", "--to", tmp_path / "all")  # a folder: every file in it
    assert folder.returncode == 0, folder.stderr
    assert sorted(p.name for p in (tmp_path / "all").glob("*.json")) == sorted(
        f"{stem}-{k}.json" for stem in ("gap1", "gap2", "gap12") for k in range(1, 6))
    contradicted = cli("convert-gap", gap1, "--sense", "max", "--to", tmp_path, "--optima", "336,327,339,341,325")
    assert_one_line_error(contradicted, r"--optima: problem 5: 325 differs from the optimum gap1\.txt states \(326\)")
    assert_one_line_error(cli("convert-gap", gap1, "--sense", "max", "--to", tmp_path, "--optima", "1,a"),
                          r"--optima: expected numbers separated by commas")
    with pytest.raises(OrlibError, match="empty file"):
        empty = tmp_path / "empty.txt"
        empty.write_text("  \n")
        read_gap_file(empty)


def test_solve_prints_the_profit_of_a_maximisation_set(tmp_path):
    (path,) = convert_gap_file(DATA / "gap1.txt", tmp_path, "max")[:1]
    proc = cli("solve", path)
    assert proc.returncode == 0, proc.stderr
    assert "total cost 39.000000 (proven optimal)" in proc.stdout
    assert "profit 336.000000 (the file's transformation: profit = 15 * 25 - cost)" in proc.stdout
