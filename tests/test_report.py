"""The report as a reader sees it, on the paper's own instances."""

from __future__ import annotations

import shutil

import pandas as pd
import pytest
from helpers import PAPER

from allocbench.harness.sweep import SweepConfig, run_sweep
from allocbench.report.document import markdown_table


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    folder = tmp_path_factory.mktemp("instances")
    for name in ("simple-r5.json", "complex-one-zone.json"):
        shutil.copy(PAPER / name, folder / name)
    out = tmp_path_factory.mktemp("out")
    run_sweep(SweepConfig(instances=str(folder), out=str(out), solvers=("lsa", "ortools-lsa", "paper-de"), runs=3,
                          workers=1))
    return out


def test_summary_then_failures_then_cross_checks(report):
    text = (report / "report.md").read_text()
    sections = [line for line in text.splitlines() if line.startswith("## ")]
    assert sections[:3] == ["## Summary", "## Failures", "## Cross-checks"]  # the answer, then its footing
    assert "No run failed." in text
    assert "All 6 instance x model optima are proven" in text  # 2 instances x 3 models


def test_paper_figures_beside_proven_optima(report):
    text = (report / "report.md").read_text()
    # the simple case's straight-line optimum is 10 * hypot(200, 5) = 2000.6249; its fast optimum lies above
    assert "| paper-simple-r5 | euclidean | 2000.624902 | lsa, ortools-lsa |" in text
    assert "the paper's best 2005.1105 is *below* the proven optimum 2006.8321 of our fast model" in text
    # the paper's reported solution is exactly its straight-line length, although one flight enters a zone
    assert ("So the figure cannot come from Eq. (9) with the crossing test d < R on these coordinates: it equals the "
            "straight-line length plus m x (pi - 2) R with m = 0, where that test finds 1 zone entry "
            "(UAV 7 to task 6 (1))") in text
    assert "| paper-complex-one-zone | fast | paper Table 7, second group | 51061.4671 | 51144.7466 | 0.163% |" in text


def test_model_error_and_plots(report):
    text = (report / "report.md").read_text()
    assert "## What the paper's fast model costs" in text
    row = next(line for line in text.splitlines() if line.startswith("| paper-complex-one-zone | 1 |"))
    assert "50166.7989" in row and "51061.4671" in row
    for stem in ("map-paper-simple-r5-", "convergence-paper-complex-one-zone-"):
        (found,) = (report / "plots").glob(f"{stem}*.png")  # a safe slug plus a hash of the name
        assert found.stat().st_size > 1000
        assert f"plots/{found.name}" in text


def test_csv_outputs_agree_with_each_other(report):
    results = pd.read_csv(report / "results.csv")
    summary = pd.read_csv(report / "summary.csv")
    de = results[results["solver"] == "paper-de"]
    for (inst, model), cell in de.groupby(["instance", "model"]):
        row = summary[(summary["instance"] == inst) & (summary["model"] == model) & (summary["solver"] == "paper-de")]
        assert row["runs"].item() == len(cell) == 3
        assert row["success_rate"].item() == pytest.approx(cell["success"].mean())
        assert row["gap_mean"].item() == pytest.approx(cell["gap"].mean())
        assert row["success_ci_low"].item() <= row["success_rate"].item() <= row["success_ci_high"].item()
    assert (results["gap"] >= -1e-12).all()


def test_markdown_table_formats():
    frame = pd.DataFrame([{"a": "x", "b": 0.1234, "c": float("nan"), "d": True}])
    text = markdown_table(frame, {"a": ("A", ""), "b": ("B", "%"), "c": ("C", ".2f"), "d": ("D", "")})
    assert text.splitlines() == ["| A | B | C | D |", "|---|---|---|---|", "| x | 12.340% | - | yes |"]
