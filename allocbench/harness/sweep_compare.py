"""Compare two sweeps (before/after a change, or two machines): cell by cell with the report's tests,
and per solver with a pooled test over the cells (Wilcoxon's signed-rank test on the per-cell mean
gaps), effect sizes with bootstrap intervals, and what the design can detect at all."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from allocbench.analysis.bootstrap import cell_rng
from allocbench.analysis.significance import GAP_TESTS, compare_samples, holm


class CompareError(ValueError):
    """The two folders cannot be compared (missing, not a sweep, or nothing in common)."""


@dataclass
class Comparison:
    """Per common cell the change and its tests; per solver a verdict; the cells only one sweep has."""

    cells: pd.DataFrame
    verdicts: dict[str, str]
    only_a: list[str] = field(default_factory=list)
    only_b: list[str] = field(default_factory=list)
    alpha: float = 0.05
    pooled: pd.DataFrame = field(default_factory=pd.DataFrame)  # per solver: the signed-rank test over cells
    warnings: list[str] = field(default_factory=list)  # how the two sweeps differ in design
    reach: str = ""  # whether the per-cell tests can be significant at all under Holm


def _config(folder: str | Path) -> dict:
    import json
    try:
        return dict(json.loads((Path(folder) / "provenance.json").read_text()).get("config", {}))
    except (OSError, ValueError, AttributeError):
        return {}


def design_warnings(folder_a: str | Path, folder_b: str | Path, a: pd.DataFrame, b: pd.DataFrame) -> list[str]:
    """How the two sweeps differ in what decides their results (budget, time limit, instances, runs):
    a difference found between them may come from there, not from the code."""
    out = []
    ca, cb = _config(folder_a), _config(folder_b)
    for key, what in (("budget", "evaluation budget"), ("time_limit_s", "time limit (s)"), ("runs", "runs per cell")):
        if key in ca and key in cb and ca[key] != cb[key]:
            out.append(f"the sweeps differ in {what}: A {ca[key]}, B {cb[key]}")
    if "budget" in a and "budget" in b:
        ba = set(pd.to_numeric(a["budget"], errors="coerce").dropna().astype(int))
        bb = set(pd.to_numeric(b["budget"], errors="coerce").dropna().astype(int))
        if ba and bb and ba != bb and not any("budget" in w for w in out):
            out.append(f"the runs differ in budget: A {sorted(ba)}, B {sorted(bb)}")
    if "instance_hash" in a and "instance_hash" in b:
        ha = a.drop_duplicates("instance").set_index("instance")["instance_hash"].astype(str)
        hb = b.drop_duplicates("instance").set_index("instance")["instance_hash"].astype(str)
        changed = sorted(name for name in set(ha.index) & set(hb.index) if ha[name] != hb[name])
        if changed:
            out.append(f"{len(changed)} instances of the same name have different files in A and B (e.g. "
                       f"{changed[0]}): their cells compare different problems")
    names_a, names_b = set(a["instance"]), set(b["instance"])
    if names_a != names_b:
        out.append(f"the sweeps ran different instances ({len(names_a - names_b)} only in A, "
                   f"{len(names_b - names_a)} only in B)")
    return out


def _a12_interval(x: np.ndarray, y: np.ndarray, rng: np.random.Generator, resamples: int = 1000) -> tuple[float, float]:
    """Bootstrap 95% interval of A12(x over y), resampling each side's runs."""
    if len(x) < 2 or len(y) < 2:
        return math.nan, math.nan
    xi = x[rng.integers(0, len(x), (resamples, len(x)))][:, :, None]
    yi = y[rng.integers(0, len(y), (resamples, len(y)))][:, None, :]
    values = ((xi < yi).sum(axis=(1, 2)) + 0.5 * (xi == yi).sum(axis=(1, 2))) / (len(x) * len(y))
    return float(np.quantile(values, 0.025)), float(np.quantile(values, 0.975))


def pooled_tests(cells: pd.DataFrame, alpha: float) -> pd.DataFrame:
    """Per solver, over its common cells: Wilcoxon's signed-rank test (scipy; exact for fewer than 50
    cells without ties) of the per-cell mean gaps of B against A, the median per-cell change with a
    bootstrap 95% interval, and the least p-value the number of cells allows. Holm over solvers."""
    from scipy.stats import wilcoxon
    rows = []
    for solver, group in cells.groupby("solver", sort=True):
        diff = (group["gap_b"] - group["gap_a"]).to_numpy(float)
        diff = diff[np.isfinite(diff)]
        nonzero = diff[np.abs(diff) > 1e-12]
        k = len(nonzero)
        if k == 0:
            statistic, p, method = math.nan, math.nan, "none: no cell changed its mean gap"
        else:
            result = wilcoxon(nonzero, alternative="two-sided")
            statistic, p = float(result.statistic), float(result.pvalue)
            method = "exact" if k < 50 else "asymptotic"
        rng = cell_rng("compare", solver)
        draws = diff[rng.integers(0, len(diff), (2000, len(diff)))] if len(diff) > 1 else np.empty((0, 0))
        low, high = ((float(np.quantile(np.median(draws, axis=1), 0.025)),
                      float(np.quantile(np.median(draws, axis=1), 0.975))) if draws.size else (math.nan, math.nan))
        rows.append(dict(solver=solver, cells=len(diff), changed=k, median_change=float(np.median(diff))
                         if len(diff) else math.nan, change_ci_low=low, change_ci_high=high,
                         b_smaller=int((nonzero < 0).sum()), b_larger=int((nonzero > 0).sum()), statistic=statistic,
                         p=p, method=method, min_p=min(1.0, 2.0 * 0.5 ** k) if k else math.nan))
    frame = pd.DataFrame(rows)
    if len(frame):
        frame["p_holm"] = holm(frame["p"].to_numpy(float))
        frame["pooled"] = np.where(~(frame["min_p"] <= alpha), "cannot be significant with so few changed cells",
                                   np.where(frame["p_holm"] <= alpha,
                                            np.where(frame["median_change"] > 0, "worse", "better"),
                                            "not detected"))
    return frame


def _results(folder: str | Path, role: str) -> pd.DataFrame:
    path = Path(folder) / "results.csv"
    if not Path(folder).is_dir():
        raise CompareError(f"{role}: {folder}: no such folder")
    if not path.is_file():
        raise CompareError(f"{role}: {folder}: holds no results.csv (not the output folder of allocbench run)")
    from allocbench.report.results_file import ResultsFileError, read_results_csv
    try:
        frame = read_results_csv(path, {"instance", "model", "solver", "kind", "gap", "success", "seconds", "status"})
    except ResultsFileError as exc:
        raise CompareError(f"{role}: {exc}") from None
    return frame[frame["status"] != "skipped"]


def compare_sweeps(folder_a: str | Path, folder_b: str | Path, alpha: float = 0.05) -> Comparison:
    """Sweep B against sweep A: per heuristic cell (instance x model x solver), the change in success,
    gap and time, Mann-Whitney U and Fisher tests (Holm over all), and a verdict per solver."""
    a, b = _results(folder_a, "OUT_A"), _results(folder_b, "OUT_B")
    key = ["instance", "model", "solver"]
    cells_a = {tuple(k): g for k, g in a.groupby(key)}
    cells_b = {tuple(k): g for k, g in b.groupby(key)}
    common = sorted(set(cells_a) & set(cells_b))
    if not common:
        raise CompareError(f"{folder_a} and {folder_b} have no instance x model x solver cell in common")
    rows = []
    for cell in common:
        runs_a, runs_b = cells_a[cell], cells_b[cell]
        gaps_a, gaps_b = runs_a["gap"].to_numpy(float), runs_b["gap"].to_numpy(float)
        wins_a, wins_b = runs_a["success"].to_numpy(bool), runs_b["success"].to_numpy(bool)
        row = dict(zip(key, cell), kind=runs_b["kind"].iloc[0], runs_a=len(runs_a), runs_b=len(runs_b),
                   success_a=float(wins_a.mean()), success_b=float(wins_b.mean()),
                   gap_a=float(np.nanmean(gaps_a)) if np.isfinite(gaps_a).any() else math.nan,
                   gap_b=float(np.nanmean(gaps_b)) if np.isfinite(gaps_b).any() else math.nan,
                   seconds_a=float(runs_a["seconds"].mean()), seconds_b=float(runs_b["seconds"].mean()))
        tests = {t["test"]: t for t in compare_samples(gaps_b, wins_b, gaps_a, wins_a)}
        gap = next((t for name, t in tests.items() if name in GAP_TESTS), {})
        filled_a, filled_b = np.where(np.isnan(gaps_a), np.inf, gaps_a), np.where(np.isnan(gaps_b), np.inf, gaps_b)
        low, high = _a12_interval(filled_b, filled_a, cell_rng("compare", *cell))
        row.update(p_gap=gap.get("p", math.nan), a12=gap.get("effect", math.nan), a12_ci_low=low, a12_ci_high=high,
                   min_p_gap=gap.get("min_p", math.nan), p_success=tests["fisher-exact"]["p"],
                   min_p_success=tests["fisher-exact"]["min_p"])
        rows.append(row)
    frame = pd.DataFrame(rows)
    adjusted = holm(np.concatenate([frame["p_gap"].to_numpy(float), frame["p_success"].to_numpy(float)]))
    frame["p_gap_holm"], frame["p_success_holm"] = adjusted[: len(frame)], adjusted[len(frame):]
    tested = int(np.isfinite(np.concatenate([frame["p_gap"], frame["p_success"]]).astype(float)).sum())
    least = float(np.nanmin(np.concatenate([frame["min_p_gap"], frame["min_p_success"]]).astype(float)))
    threshold = alpha / max(tested, 1)  # Holm's first (strictest) step
    reach = (f"Holm over {tested} tests first requires p <= {threshold:.2g}; the least p-value any cell's test can "
             f"give with its runs is {least:.2g}, so "
             + ("no per-cell difference can be significant in this design, whatever the data: read the pooled "
                "test, or run more runs per cell." if least > threshold else
                "a per-cell difference can be significant where its effect is large enough."))
    gap_worse = (frame["p_gap_holm"] < alpha) & (frame["a12"] < 0.5)
    gap_better = (frame["p_gap_holm"] < alpha) & (frame["a12"] > 0.5)
    success_worse = (frame["p_success_holm"] < alpha) & (frame["success_b"] < frame["success_a"])
    success_better = (frame["p_success_holm"] < alpha) & (frame["success_b"] > frame["success_a"])
    frame["change"] = np.where(gap_worse | success_worse, "worse",
                               np.where(gap_better | success_better, "better", "not detected"))
    verdicts = {}
    for solver, cells in frame.groupby("solver", sort=True):
        changes = set(cells["change"])
        verdicts[str(solver)] = ("worse" if "worse" in changes else "better" if "better" in changes
                                 else "not detected")
    pooled = pooled_tests(frame, alpha)
    for r in pooled.itertuples(index=False):
        if verdicts.get(str(r.solver)) == "not detected" and r.pooled in ("worse", "better"):
            verdicts[str(r.solver)] = f"{r.pooled} (pooled over cells)"
        elif verdicts.get(str(r.solver)) == "not detected":
            change = (f"; median change in mean gap {100 * r.median_change:+.3f}%"
                      if math.isfinite(r.median_change) else "")
            verdicts[str(r.solver)] = (
                f"no change: the same mean gap in all {r.cells} common cells" if r.changed == 0 else
                f"not detected per cell; the pooled test cannot be significant with {r.changed} changed of "
                f"{r.cells} cell{'s' * (r.cells != 1)}{change}" if str(r.pooled).startswith("cannot")
                else f"not detected, per cell or pooled over {r.cells} cells{change}")
    label = lambda k: " / ".join(map(str, k))  # noqa: E731
    return Comparison(frame, verdicts, [label(k) for k in sorted(set(cells_a) - set(cells_b))],
                      [label(k) for k in sorted(set(cells_b) - set(cells_a))], alpha, pooled=pooled,
                      warnings=design_warnings(folder_a, folder_b, a, b), reach=reach)


def render_comparison(comparison: Comparison, folder_a: str, folder_b: str, command: str) -> str:
    """compare.md: the verdicts, every common cell, and the cells only one sweep has."""
    from allocbench.report.markdown import markdown_table, md_text
    out = ["# allocbench comparison", "", f"Generated by `{command}`. B = `{md_text(folder_b)}` against "
           f"A = `{md_text(folder_a)}`.", "",
           f"Per cell: Mann-Whitney U on the final gaps (A12 = the chance that a run of B has the smaller gap) and "
           f"Fisher's exact test on the successes, all p-values Holm-corrected together, at alpha = "
           f"{comparison.alpha:g}. A solver is *worse* if any cell is significantly worse, *better* if some cell is "
           "significantly better and none worse. Success is a gap within 1e-9 of the proven optimum.", "",
           "A solver with no significant cell is judged by the pooled test: Wilcoxon's signed-rank test of the "
           "per-cell mean gaps of B against A over the cells both ran (Holm over solvers), with the median "
           "per-cell change and its bootstrap 95% interval. A null result is \"not detected\", never \"equal\".", ""]
    if comparison.warnings:
        out += ["## The sweeps differ in design", "", "A difference found below may come from these, not from the "
                "code:", ""] + [f"- {md_text(w)}" for w in comparison.warnings] + [""]
    out += ["## What this design can detect", "", comparison.reach, "", "## Verdicts", ""]
    out += [f"- **{md_text(s)}**: {v}" for s, v in comparison.verdicts.items()] + [""]
    if not comparison.pooled.empty:
        out += ["## Pooled over cells", ""]
        out.append(markdown_table(comparison.pooled, {
            "solver": ("solver", ""), "cells": ("cells", ""), "changed": ("cells changed", ""),
            "b_smaller": ("B smaller gap", ""), "b_larger": ("B larger gap", ""),
            "median_change": ("median change of mean gap", "%"), "change_ci_low": ("95% CI low", "%"),
            "change_ci_high": ("95% CI high", "%"), "p": ("signed-rank p", ".3g"), "p_holm": ("p (Holm)", ".3g"),
            "min_p": ("least possible p", ".3g"), "pooled": ("pooled verdict", "")}))
    out += ["## Every common cell", ""]
    out.append(markdown_table(comparison.cells, {
        "instance": ("instance", ""), "model": ("model", ""), "solver": ("solver", ""),
        "success_a": ("success A", "%1"), "success_b": ("success B", "%1"), "gap_a": ("mean gap A", "%"),
        "gap_b": ("mean gap B", "%"), "seconds_a": ("mean s A", ".4f"), "seconds_b": ("mean s B", ".4f"),
        "a12": ("A12", ".3f"), "a12_ci_low": ("A12 95% CI low", ".3f"), "a12_ci_high": ("high", ".3f"),
        "p_gap_holm": ("p gap (Holm)", ".3g"), "p_success_holm": ("p success (Holm)", ".3g"),
        "change": ("change", "")}))
    for title, cells in (("Cells only in A", comparison.only_a), ("Cells only in B", comparison.only_b)):
        out += [f"## {title}", ""] + ([f"- {md_text(c)}" for c in cells] or ["_(none)_"]) + [""]
    return "\n".join(out)
