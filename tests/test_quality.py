"""CI's quality guard: the committed baseline still holds, and a regression is caught."""

from __future__ import annotations

import json

import pandas as pd
from helpers import ROOT

from allocbench import cli
from allocbench.harness.quality import compare

BASELINE = ROOT / "reports" / "quality-baseline.json"


def test_committed_baseline_holds(monkeypatch, capsys):
    monkeypatch.chdir(ROOT)
    assert cli.main(["check", "--baseline", str(BASELINE)]) == 0
    assert "quality check passed" in capsys.readouterr().err


def test_compare_flags_regressions():
    cells = json.loads(BASELINE.read_text())["cells"]
    current = pd.DataFrame(cells)
    assert compare(cells, current) == []
    heuristic = current.index[(current["solver"] == "memetic-de")][0]
    worse = current.copy()
    worse.loc[heuristic, "success_rate"] -= 0.5
    worse.loc[heuristic, "gap_mean"] = worse.loc[heuristic, "gap_mean"] * 3 + 0.01
    exact = current.index[(current["solver"] == "lsa")][0]
    worse.loc[exact, "optimum"] *= 1 + 1e-6
    problems = compare(cells, worse)
    assert any("success rate" in p for p in problems) and any("mean gap" in p for p in problems)
    assert any("optimum" in p and "differs" in p for p in problems)
    assert compare(cells, current.drop(index=exact))[0].endswith("missing from the re-run")
