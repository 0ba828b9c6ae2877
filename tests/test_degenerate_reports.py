"""A figure can never sink a report: sweeps whose data leave nothing to scale, rank or draw."""

from __future__ import annotations

import json
import re

import pandas as pd
import pytest

from allocbench.harness.sweep import SweepConfig, run_sweep
from allocbench.report.drawing import Figure, draw_all


def _instances(tmp_path, gap=False):
    folder = tmp_path / "inst"
    folder.mkdir()
    (folder / "a.json").write_text(json.dumps({"name": "a", "costs": [[4, 1, 9], [2, 3, 9], [9, 9, 1]]}))
    if gap:
        (folder / "g.json").write_text(json.dumps({"name": "g", "problem": "gap", "costs": [[1, 2, 3], [3, 2, 1]],
                                                   "weights": [[2, 2, 2], [2, 2, 2]], "capacities": [4, 4]}))
    return folder


@pytest.mark.parametrize("solvers, runs", [
    (["lsa", "fault_solvers:always_raises"], 3),         # every heuristic run failed
    (["lsa", "fault_solvers:optimal_first"], 3),         # optimal at the first evaluation: gaps of exactly 0
    (["lsa", "paper-de"], 1),                            # one run
    (["lsa"], 2),                                        # one solver, no heuristic at all
    (["milp-cvxpy", "fault_solvers:overloads", "gap-tabu"], 2),  # a solver with no feasible run
], ids=["all-failed", "optimal-at-first", "one-run", "one-solver", "no-feasible-run"])
def test_degenerate_sweeps_write_their_whole_report(tmp_path, solvers, runs):
    folder = _instances(tmp_path, gap="gap-tabu" in solvers)
    out = tmp_path / "out"
    outcome = run_sweep(SweepConfig(instances=str(folder), out=str(out), solvers=tuple(solvers), runs=runs,
                                    budget=300, workers=1, plots=True))
    report = (out / "report.md").read_text()
    assert outcome.report == out / "report.md" and (out / "results.csv").exists() and (out / "summary.csv").exists()
    for image in re.findall(r"!\[[^\]]*\]\(([^)]+)\)", report):
        assert (out / image).is_file(), image  # every figure the report shows was drawn
    drawn = {p.name for p in (out / "plots").glob("*.png")} if (out / "plots").exists() else set()
    shown = {image.split("/")[-1] for image in re.findall(r"!\[[^\]]*\]\(([^)]+)\)", report)}
    assert drawn <= shown | {p for p in drawn if p.startswith(("map-", "convergence-"))}


def test_a_figure_that_raises_is_a_line_of_the_report_and_the_others_are_drawn(tmp_path):
    def broken(path):
        raise ValueError("Data cannot be log-scaled because all values are <= 0.")

    def fine(path):
        path.write_bytes(b"png")
    figures = [Figure("x", tmp_path / "bad.png", broken, (tmp_path / "bad.png",)),
               Figure("x", tmp_path / "good.png", fine, (tmp_path / "good.png",))]
    drawn = draw_all(figures, processes=1)
    assert drawn.files == {"x": [f"{tmp_path.name}/good.png"]}
    assert drawn.failed == [(f"{tmp_path.name}/bad.png", "ValueError: Data cannot be log-scaled because all values "
                                                          "are <= 0.")]


def test_a_failed_figure_is_named_in_the_report(tmp_path, monkeypatch):
    from fault_solvers import broken_figure

    import allocbench.report.profile_plots as profile_plots
    monkeypatch.setattr(profile_plots, "gap_convergence", broken_figure)
    folder = _instances(tmp_path)
    out = tmp_path / "out"
    run_sweep(SweepConfig(instances=str(folder), out=str(out), solvers=("lsa", "paper-de"), runs=2, budget=300,
                          workers=1))
    report = (out / "report.md").read_text()
    assert "## Figures that could not be drawn" in report and "Data cannot be log-scaled" in report
    assert "## Failures" in report and not list((out / "plots").glob("convergence-*.png"))


def test_stale_figures_of_an_older_sweep_are_removed(tmp_path):
    folder = _instances(tmp_path)
    out = tmp_path / "out"
    (out / "plots").mkdir(parents=True)
    (out / "plots" / "ert-vs-n-6.png").write_bytes(b"old")
    run_sweep(SweepConfig(instances=str(folder), out=str(out), solvers=("lsa",), runs=1, workers=1))
    assert not (out / "plots" / "ert-vs-n-6.png").exists()
    results = pd.read_csv(out / "results.csv")
    assert results.cost.iloc[0] == 4
