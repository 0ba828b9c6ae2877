"""Render a sweep's tables as report.md (the text helpers are :mod:`allocbench.markdown`); the output
folder is written by :mod:`allocbench.outputs`."""

from __future__ import annotations

import math
from typing import Any

import pandas as pd

from . import anytime_report
from .comparisons import GAP_TESTS
from .family import DEFAULT_FAMILY, family_names, get_family
from .markdown import csv_safe, file_stem, markdown_table, md_text, safe_cell  # noqa: F401 - re-exported
from .markdown import fmt as _fmt
from .metrics import SUCCESS_RTOL, Tables


def _ci(row: pd.Series) -> str:
    if not isinstance(row["success_rate"], (int, float)) or not math.isfinite(row["success_rate"]):
        return "- (no proven optimum)"
    return f"{100 * row['success_rate']:.1f}% [{100 * row['success_ci_low']:.0f}, {100 * row['success_ci_high']:.0f}]"


def _interval(value: Any, low: Any, high: Any, spec: str) -> str:
    """A value with its bootstrap interval, or the value alone when there is none."""
    text = _fmt(value, spec)
    if low is None or (isinstance(low, float) and math.isnan(low)):
        return text
    return f"{text} [{_fmt(low, spec)}, {_fmt(high, spec)}]"


def _paper_sentences(reference: pd.DataFrame, verdicts: pd.DataFrame) -> list[str]:
    """One sentence per published figure set, each clause computed from its evidence."""
    from .evidence import verdict_sentence
    lines = []
    for _, r in reference.iterrows():
        if not math.isfinite(r["optimum"]):
            continue
        own = verdicts[(verdicts["instance"] == r["instance"]) & (verdicts["model"] == r["model"])
                       & (verdicts["source"] == r["source"])] if not verdicts.empty else verdicts
        evidence = f" Attainability under the {r['model']} model: {verdict_sentence(own.iloc[0])}." if len(own) else ""
        mismatch = len(own) and own.iloc[0]["verdict"] in ("chance level", "none attainable")
        if r["paper_best_below_optimum"]:
            lines.append(f"- **{md_text(r['instance'])}** ({r['model']}): the paper's best {r['paper_best']:.4f} is "
                         f"*below* the proven optimum {r['optimum']:.4f} of our {r['model']} model "
                         f"({100 * r['paper_best_gap']:+.4f}%), so it is not the cost of any assignment of the "
                         f"printed instance under this model.{evidence}")
        elif r["paper_best"] is not None and not math.isnan(r["paper_best"]):
            verdict = ("equals the proven optimum" if abs(r["paper_best_gap"]) <= 1e-8
                       else f"is {100 * r['paper_best_gap']:.4f}% above the proven optimum {r['optimum']:.4f}")
            line = (f"- **{md_text(r['instance'])}** ({r['model']}): the paper's best {r['paper_best']:.4f} {verdict}; "
                    f"our paper-de reaches the optimum (within 1e-9) in {100 * r['ours_success_rate']:.1f}% of "
                    f"{r['ours_runs']} runs (mean gap {100 * r['ours_gap_mean']:.4f}%).")
            paper_mean = r["paper_mean"]
            if paper_mean is not None and not math.isnan(paper_mean) and r["ours_runs"]:
                relation = "below" if r["ours_mean"] < paper_mean else "not below"
                line += (f" Our runs average {r['ours_mean']:.4f}, {relation} the paper's reported mean "
                         f"{paper_mean:.4f}.")
            line += evidence
            if mismatch:
                line += (" The gap between the paper's figures and our optimum therefore measures a mismatch of "
                         "instance or objective, not the quality of its DE.")
            lines.append(line)
    return lines


def _tests_lines(tests: pd.DataFrame, reference: str, results: pd.DataFrame, alpha: float = 0.05) -> list[str]:
    """Per solver: in how many cells it differs significantly from the reference, which way, and in
    how many no difference was detected, with what power; cells whose sizes cannot reach the level
    are counted apart, never as evidence of equality."""
    tests = tests[tests["test"].isin([*GAP_TESTS, "fisher-exact"])] if len(tests) else tests
    if tests.empty:
        ran = set(results.loc[(results["kind"] == "heuristic") & (results["status"] != "skipped"), "solver"])
        why = (f"the reference {md_text(reference)} ran on no instance of this sweep (choose another with "
               "`--reference`)" if reference not in ran else
               f"no other heuristic ran on an instance x model where {md_text(reference)} ran")
        return [f"## Statistical comparisons against {md_text(reference)}", "", f"No tests: {why}.", ""]
    out = [f"## Statistical comparisons against {md_text(reference)}", "",
           f"In every instance x model, each heuristic's runs against {md_text(reference)}'s: Mann-Whitney U on the "
           "final gaps (effect: Vargha-Delaney A12, the chance that a run of the solver has the smaller gap; 0.5 "
           "is no difference; exact or permutation p-values where a side has fewer than 20 runs, the normal "
           "approximation from there) or, against a deterministic solver's single run, the exact sign test of the "
           "other side's gaps against that value; and Fisher's exact test on the successes (effect: difference of "
           "success rates). Where a cell has no proven optimum there is no gap or success to test: the final costs "
           "(an infeasible run ranks last) and the feasible runs are tested instead (`measure` in `tests.csv`). "
           f"All {len(tests)} p-values are Holm-corrected together (statsmodels). `min_p` in `tests.csv` is the "
           "least p-value a test can give with its sample sizes, `power` its power for a large effect (A12 = 0.71, "
           f"Cohen's d = 0.8; success rates 0.25 against 0.75) at alpha = {alpha:g} before correction.", ""]
    rows = []
    for solver, cell in tests.groupby("solver", sort=True):
        gap = cell[cell["test"].isin(GAP_TESTS)]
        significant = gap[gap["p_holm"] <= alpha]
        unreachable = gap[~(gap["min_p"].astype(float) <= alpha)]
        null = gap[(gap["p_holm"] > alpha) & (gap["min_p"].astype(float) <= alpha)]
        rows.append(dict(solver=solver, cells=len(gap), better=int((significant["effect"] > 0.5).sum()),
                         worse=int((significant["effect"] < 0.5).sum()), a12=float(gap["effect"].median()),
                         null=len(null), power=float(null["power"].median()) if len(null) else math.nan,
                         unreachable=len(unreachable),
                         success=int((cell[(cell["test"] == "fisher-exact")]["p_holm"] <= alpha).sum())))
    frame = pd.DataFrame(rows)
    out.append(markdown_table(frame, {
        "solver": ("solver", ""), "cells": ("cells", ""), "better": ("better (significant)", ""),
        "worse": ("worse (significant)", ""), "null": ("not detected", ""),
        "power": ("median power there", "%1"), "unreachable": ("cannot be significant (sizes)", ""),
        "a12": ("median A12", ".3f"), "success": ("success/feasible rate significantly different", "")}))
    for r in frame.itertuples(index=False):
        if r.unreachable:
            out.append(f"- {md_text(r.solver)}: in {r.unreachable} of {r.cells} cells no outcome could be significant "
                       f"with the runs there (the least possible p-value is above {alpha:g}); they are not evidence "
                       "either way.")
    return out + [""]


def _model_error_lines(frame: pd.DataFrame) -> list[str]:
    """The fast model's costs as a distribution over instances, never a bare maximum."""
    lines = [""]
    for column, what in (("allocation_loss", "allocation loss"), ("fast_inflation", "fast inflation")):
        values = frame[column].astype(float)
        zero = int((values.abs() <= 1e-12).sum())
        lines.append(f"- {what.capitalize()} over the {len(values)} instances with zones: at most "
                     f"{100 * values.max():.3f}%, median {100 * values.median():.3f}%, zero on {zero} of them.")
    return lines + [""]


def _attainability_lines(tables: Tables) -> list[str]:
    """Whether the published figures are costs of the printed instance at all, under each model."""
    from .evidence import verdict_sentence
    if tables.verdicts.empty:
        return []
    out = ["### Are the published figures costs of the printed instance?", "",
           "A figure printed to d decimals stands for every cost within half a unit of its last decimal. "
           "All assignments are enumerated (meet in the middle, up to n = 11) to find whether any has such a "
           "cost, under each model, and the local density of assignment costs around each figure gives the "
           "number of matches chance alone would produce. Every figure is in `references.csv`.", ""]
    for _, v in tables.verdicts.iterrows():
        claimed = " (the model the paper claims)" if v["model"] == v["claimed_model"] else ""
        out.append(f"- **{md_text(v['instance'])}**, {md_text(v['source'])}, {v['model']} model{claimed}: "
                   f"{verdict_sentence(v)}.")
    return out + [""]


def _summary_check_lines(checks: pd.DataFrame) -> list[str]:
    """The paper's summary rows against what rounding its per-run values can explain."""
    if checks.empty:
        return []
    out = ["### The paper's summary rows against its own per-run values", "",
           "Each stated statistic is recomputed from the per-run values it summarises. Those values are printed "
           "to a few decimals, so a statistic may differ from them by as much as rounding can cause: `bound` is "
           "that largest difference (half a unit in the last decimal for best, worst, mean and median; for the "
           "variance, the exact bound from the values' spread). Means and variances are tried as written; the "
           "variance both as sample (n - 1) and population (n); the median under each common convention.", ""]
    out.append(markdown_table(checks, {
        "instance": ("instance", ""), "statistic": ("statistic", ""), "stated": ("stated", ".4f"),
        "computed": ("recomputed", ".4f"), "convention": ("convention that fits best", ""),
        "difference": ("difference", "+.4f"), "bound": ("rounding bound", ".4f"),
        "consistent": ("within the bound", "")}))
    for _, c in checks[~checks["consistent"].astype(bool)].iterrows():
        out.append(f"- **{md_text(c['instance'])}**: the stated {c['statistic']} {c['stated']:.4f} is not the "
                   f"{c['convention']} of its {c['runs']} printed values ({c['computed']:.4f}): the difference "
                   f"{c['difference']:+.4f} exceeds the {c['bound']:.4f} rounding can explain.")
    medians = checks[(checks["statistic"] == "median") & checks["consistent"].astype(bool)]
    conventions = sorted(set(medians["convention"]))
    if len(conventions) > 1:
        out.append(f"- The stated medians fit, table by table, different conventions ({'; '.join(conventions)}): "
                   "a difference of convention, not of arithmetic.")
    elif conventions:
        out.append(f"- Every stated median is the {conventions[0]} of its values.")
    return out + [""]


def _sensitivity_lines(frame: pd.DataFrame) -> list[str]:
    if frame.empty:
        return []
    out = ["## Which reading of the paper's DE changes the result", "",
           "The paper leaves some choices of its DE open. Each reading ran beside the faithful default on the "
           "paper's instances, with its own seeds. Success is reaching the proven optimum within 1e-9 (relative); "
           "`p` is Fisher's exact test of the difference from the default's success count.", ""]
    frame = frame.copy()
    frame["success"] = [_ci(r) for _, r in frame.iterrows()]
    out.append(markdown_table(frame, {
        "instance": ("instance", ""), "model": ("model", ""), "solver": ("solver", ""), "reading": ("reading", ""),
        "runs": ("runs", ""), "success": ("success (gap <= 1e-9) [95% CI]", ""), "gap_mean": ("mean gap", "%"),
        "nfe_mean": ("mean evals", ".0f"), "seconds_mean": ("mean s", ".4f"), "fisher_p": ("p vs default", ".3g")}))
    significant = frame[frame["fisher_p"] < 0.05]
    if significant.empty:
        from .comparisons import power_large
        runs = int(frame["runs"].max())
        out.append(f"- A difference from the faithful default is not detected at p < 0.05 in any cell with {runs} "
                   f"runs each (power for success rates 0.25 against 0.75: "
                   f"{power_large('fisher-exact', runs, runs):.0%}). This does not show that the open choices are "
                   "irrelevant: smaller effects need more runs (`--runs`).")
    for _, r in significant.iterrows():
        base = frame[(frame["instance"] == r["instance"]) & (frame["model"] == r["model"])
                     & (frame["solver"] == "paper-de")].iloc[0]
        out.append(f"- **{md_text(r['instance'])}** ({r['model']}): {r['reading']} moves success from "
                   f"{100 * base['success_rate']:.1f}% to {100 * r['success_rate']:.1f}% (p = {r['fisher_p']:.3g}).")
    return out + [""]


def paper_study_lines(tables: Tables) -> list[str]:
    """The forensics of the one paper this suite started from, after the general results: its figures
    against proven optima, their attainability and rounding, its re-scored solutions, its DE's open
    readings and its fast model's cost."""
    out: list[str] = []
    if not tables.reference.empty:
        out += ["## The paper's experiments against proven optima", "",
                "The paper's \"global optimal\" is the best of its 30 DE runs; ours is proven. "
                "`paper at opt` is the share of the paper's per-run figures that equal our optimum (to the 4 "
                "decimals printed), `paper below opt` the share below it, which no assignment can reach "
                "under our model.", ""]
        ref = tables.reference.copy()
        ref["ours_ci"] = [_ci(pd.Series(dict(success_rate=r["ours_success_rate"], success_ci_low=r["ours_ci_low"],
                                             success_ci_high=r["ours_ci_high"]))) if r["ours_runs"] else "-"
                          for _, r in ref.iterrows()]
        out.append(markdown_table(ref, {
            "instance": ("instance", ""), "model": ("model", ""), "source": ("paper source", ""),
            "optimum": ("proven optimum", ".4f"), "paper_best": ("paper best", ".4f"),
            "paper_best_gap": ("paper best vs optimum", "%"), "paper_mean": ("paper mean", ".4f"),
            "paper_worst": ("paper worst", ".4f"), "paper_success_rate": ("paper at opt", "%1"),
            "paper_below_optimum_rate": ("paper below opt", "%1"),
            "ours_ci": ("our paper-de success (gap <= 1e-9) [95% CI]", ""), "ours_gap_mean": ("our mean gap", "%"),
            "ours_gap_max": ("our max gap", "%"), "ours_best": ("our best", ".4f"),
            "ours_mean": ("our mean", ".4f"), "ours_worst": ("our worst", ".4f"),
            "ours_seconds": ("our mean s (20,000 evals)", ".4f")}))
        out += _paper_sentences(tables.reference, tables.verdicts) + [""]
        out += _attainability_lines(tables) + _summary_check_lines(tables.summary_checks)
    if not tables.rescored.empty:
        out += ["### The paper's reported solutions, re-scored", "",
                "Each reported assignment (1-based, task of UAV 1, 2, ...) scored under our models. "
                "`flights entering zones` applies the design's crossing test (distance from a zone's centre "
                "to the straight segment < R) to the straight flights of that assignment.", ""]
        out.append(markdown_table(tables.rescored, {
            "instance": ("instance", ""), "solution": ("reported solution", ""), "model": ("model", ""),
            "rescored": ("our score", ".4f"), "reported": ("paper figure", ".4f"),
            "matches": ("equals paper figure", ""), "flights_entering_zones": ("flights entering zones (count)", "")}))
        for (name, solution), group in tables.rescored.groupby(["instance", "solution"], sort=True):
            claimed = group[group["model"] == group["reported_model"]]
            if claimed.empty or claimed["matches"].iloc[0] is None or bool(claimed["matches"].iloc[0]):
                continue
            row = claimed.iloc[0]
            others = [m for m, hit in zip(group["model"], group["matches"]) if hit is not None and bool(hit)]
            line = (f"- **{md_text(name)}**: the paper reports {row['reported']:.4f} for [{solution}] under its "
                    f"{row['reported_model']} model; under ours that assignment scores {row['rescored']:.4f} "
                    f"({row['rescored'] - row['reported']:+.4f}).")
            implied = row["implied_entries"]
            if implied is not None and not (isinstance(implied, float) and math.isnan(implied)):
                found = int(row["zone_entries"])
                if found != int(implied):
                    line += (f" So the figure cannot come from Eq. (9) with the crossing test d < R on these "
                             f"coordinates: it equals the straight-line length plus m x (pi - 2) R with m = "
                             f"{int(implied)}, where that test finds {found} zone "
                             f"{'entry' if found == 1 else 'entries'} "
                             f"({row['flights_entering_zones']}).")
                else:
                    line += (f" It equals the straight-line length plus m x (pi - 2) R with m = {int(implied)}, "
                             "the count the crossing test d < R gives.")
            elif others:
                line += (f" The paper's figure is exactly its {' and '.join(others)} length: the zone penalty "
                         "was not added to the reported fitness")
                line += (", although these flights enter a zone: " + row["flights_entering_zones"] + "."
                         if row["flights_entering_zones"] != "none" else ".")
            out.append(line)
        out.append("")
    out += _sensitivity_lines(tables.sensitivity)
    if not tables.model_error.empty:
        out += ["## What the paper's fast model costs", "",
                "`allocation loss` is the exact flight length of the fast model's optimal assignment over the "
                "exact optimum: how much choosing with Eq. (9) misleads the allocation. `fast inflation` is the "
                "fast model's optimum over the exact optimum. `pairs over` is the share of UAV-task pairs whose "
                "fast distance exceeds the exact one. A different assignment with 0% loss is a tie: the fast "
                "model's choice is another assignment of the same exact length.", ""]
        out.append(markdown_table(tables.model_error, {
            "instance": ("instance", ""), "n_zones": ("zones", ""), "exact_optimum": ("exact optimum", ".4f"),
            "exact_cost_of_fast_choice": ("exact length of fast choice", ".4f"),
            "allocation_loss": ("allocation loss", "%"), "different_assignment": ("different assignment", ""),
            "fast_optimum": ("fast optimum", ".4f"), "fast_inflation": ("fast inflation", "%"),
            "pairs_fast_over_exact": ("pairs over", "%1")}))
        out += _model_error_lines(tables.model_error)
    if out:
        out = ["# The paper study", "", "Everything below is about the seed paper's instances, figures and DE; the "
               "general results are above.", ""] + out
    return out


def render_markdown(tables: Tables, prov: dict[str, Any], command: str,
                    plot_files: dict[str, list[str]], figure_failures: list[tuple[str, str]] | None = None) -> str:
    """The whole report.md text from precomputed tables (no computing here beyond formatting);
    ``figure_failures`` lists (file, why) for each figure that could not be drawn."""
    out = ["# allocbench report", "",
           f"Generated by `{command}`. Regenerate it with the same command; never edit it by hand.", "",
           f"allocbench {prov['allocbench']}, commit {prov['commit'] or 'unknown'}"
           f"{' (uncommitted changes)' if prov['dirty'] else ''}, Python {prov['python']}, {prov['machine']}, "
           f"{prov['cpus']} CPUs, {prov['utc']}. Libraries: "
           + ", ".join(f"{k} {v}" for k, v in prov["libraries"].items() if v) + ".", ""]
    cfg = prov["config"]
    milp = (f"; MILP cross-checks only up to {cfg['milp_max_pairs']} UAV x task pairs"
            if cfg.get("milp_max_pairs") is not None
            else "; MILP cross-checks at every size" if any("milp" in str(s) for s in cfg.get("solvers", [])) else "")
    limit = (f"time limit {cfg['time_limit_s']:g} s per run" if cfg.get("time_limit_s") is not None
             else "no time limit")
    out += [f"Runs per heuristic: {cfg.get('runs')}, root seed {cfg.get('seed')}, budget {cfg.get('budget')} "
            f"evaluations, counted by the harness{milp}; {limit}. A run succeeds when its cost is within "
            f"{SUCCESS_RTOL:g} (relative) of the proven optimum. Per-run seeds come from "
            "`SeedSequence(seed, spawn_key=(instance, model, solver, repetition))` and are in results.csv.", ""]

    if figure_failures:
        out += ["## Figures that could not be drawn", "",
                f"{len(figure_failures)} figure{'s' * (len(figure_failures) != 1)} of this report could not be drawn; "
                "the tables and the other figures are complete.", ""]
        out += [f"- `{md_text(name)}`: {md_text(why)}" for name, why in figure_failures] + [""]
    limited = tables.summary[tables.summary["time_limited"] > 0] if "time_limited" in tables.summary else []
    if len(limited):
        cells = ", ".join(f"{md_text(r.solver)} on {md_text(r.instance)} / {md_text(r.model)} "
                          f"({int(r.time_limited)} of {int(r.runs)})" for r in limited.itertuples())
        out += [f"**{int(limited['time_limited'].sum())} runs were stopped by the time limit** (status `time_limit`; "
                "their results depend on the machine's speed, not only on their seed): " + cells + ".", ""]
    from .headline import headline_lines
    out += headline_lines(tables)
    out += ["## Failures", ""]
    if tables.failures.empty:
        out += ["No run failed.", ""]
    else:
        out += [f"**{tables.failed_runs} runs failed.** A failed run has no cost: it counts against its "
                "solver's success rate and is left out of its gaps (`failed` in summary.csv).", ""]
        out.append(markdown_table(tables.failures, {
            "solver": ("solver", ""), "instance": ("instance", ""), "model": ("model", ""),
            "runs": ("failed runs", ""), "of": ("of", ""), "status": ("status", ""),
            "message": ("first message", "")}))

    out += ["## Cross-checks", ""]
    if tables.problems:
        out += ["**FAILED**: these optima are not proven or the exact solvers disagree:", ""]
        out += [f"- {p}" for p in tables.problems] + [""]
    else:
        n_cells = len(tables.proven)
        ran = set(tables.results["problem"]) if "problem" in tables.results else {DEFAULT_FAMILY}
        families = [f for f in family_names() if f in ran]
        proven = n_cells - len(tables.unproven)
        out += [f"{'All' if not tables.unproven else f'{proven} of'} {n_cells} instance x model optima are proven, by "
                + ", ".join(get_family(f).evidence for f in families)
                + ", checked independently of every solver, and all exact solvers that ran agree on them.", ""]
        if tables.unproven:
            out += ["These have no proven optimum, and the report shows their bounds instead:", ""]
            out += [f"- {md_text(line)}" for line in tables.unproven] + [""]
    if tables.errors:
        out += ["Input errors (these files or models were skipped; the rest ran):", ""]
        out += [f"- {md_text(e)}" for e in tables.errors] + [""]
    if tables.notes:
        out += [f"- {md_text(n)}" for n in tables.notes] + [""]

    out += anytime_report.ecdf_lines(tables, plot_files)
    if not tables.suite.empty:
        out += ["## Random suite: heuristics by family and size", "",
                "The instances that record a generator family (the generated `instances/random/`, and problems "
                "converted from a published set, such as `gap or-library`), each run measured against its "
                "instance's proven optimum, per family (never pooled across families: their gaps differ by orders of "
                "magnitude). `instance mean gaps` is the spread of the per-instance mean gaps behind the pooled "
                "mean. Evaluations follow each solver's declared accounting (memetic-de charges a swap delta 4/n "
                "of an evaluation), so read them with the wall time beside them.", ""]
        out.append(markdown_table(tables.suite, {
            "family": ("family", ""), "n_uavs": ("n", ""), "model": ("model", ""), "solver": ("solver", ""),
            "instances": ("instances", ""), "runs": ("runs", ""), "success_rate": ("success (gap <= 1e-9)", "%1"),
            "feasible": ("feasible", ""), "gap_mean": ("mean gap (feasible runs)", "%"),
            "gap_at_most_mean": ("mean gap at most (no optimum)", "%"),
            "instance_gap_min": ("instance mean gaps: min", "%"),
            "instance_gap_median": ("median", "%"), "instance_gap_max": ("max", "%"), "gap_max": ("max gap", "%"),
            "seconds_mean": ("mean s", ".4f")}))
    if not tables.equal_time.empty:
        out += ["## Random suite at equal wall time", "",
                "Each heuristic's best-so-far at the same wall time: in every instance x model, the median time "
                "paper-de's runs took there (`seconds`), read from the time-stamped best-so-far histories. "
                "`no result` counts runs that had no feasible assignment by then.", ""]
        out.append(markdown_table(tables.equal_time, {
            "family": ("family", ""), "n_uavs": ("n", ""), "model": ("model", ""), "solver": ("solver", ""),
            "runs": ("runs", ""), "seconds_median": ("seconds", ".4f"),
            "success_rate": ("success (gap <= 1e-9) at that time", "%1"), "gap_mean": ("mean gap", "%"),
            "no_result": ("no result", "")}))
    out += anytime_report.ert_lines(tables, plot_files)
    out += anytime_report.profile_lines(tables, plot_files)
    out += _tests_lines(tables.tests, tables.reference_solver, tables.results)
    out += anytime_report.rank_lines(tables, plot_files)
    if not tables.accounting.empty:
        out += ["## How each solver's work is counted", "",
                "The harness counts every `evaluate` a solver makes and records the best-so-far history itself; "
                "no solver reports its own evaluations. Solvers marked *reads the matrix* also look at the cost "
                "matrix directly; what they charge for that is their declared accounting, so compare them "
                "with their wall time beside their evaluations.", ""]
        frame = tables.accounting.copy()
        frame["reads"] = ["yes (declared)" if r["reads_costs"] and r["declared"] else
                          "yes (undeclared: not counted)" if r["reads_costs"] else "no"
                          for _, r in frame.iterrows()]
        out.append(markdown_table(frame, {"solver": ("solver", ""), "kind": ("kind", ""),
                                          "reads": ("reads the matrix", ""), "accounting": ("accounting", "")}))
    from .family_report import family_lines
    out += family_lines(tables, plot_files)
    out += paper_study_lines(tables)
    out += ["# Appendix", "", "## Which solvers proved each optimum", ""]
    out.append(markdown_table(tables.proven, {
        "instance": ("instance", ""), "model": ("model", ""), "optimum": ("optimum", ".6f"),
        "proven_by": ("proven by", ""), "not_proven": ("not proven (status)", "")}))
    out += ["## Every instance x model x solver", "", "Full rows: `summary.csv`; every run: `results.csv`.", ""]
    summary = tables.summary.copy()
    summary["success"] = [_ci(r) for _, r in summary.iterrows()]
    summary["gap_mean_ci"] = [_interval(r["gap_mean"], r["gap_mean_ci_low"], r["gap_mean_ci_high"], "%")
                              for _, r in summary.iterrows()]
    summary["gap_median_ci"] = [_interval(r["gap_median"], r["gap_median_ci_low"], r["gap_median_ci_high"], "%")
                                for _, r in summary.iterrows()]
    summary["ert_ci"] = [_interval(r["ert_nfe"], r["ert_ci_low"], r["ert_ci_high"], ".0f")
                         for _, r in summary.iterrows()]
    out += ["Brackets: Wilson 95% interval on success; percentile-bootstrap 95% intervals (2,000 resamples of "
            "the runs) on mean gap, median gap and ERT.", ""]
    out.append(markdown_table(summary, {
        "instance": ("instance", ""), "model": ("model", ""), "solver": ("solver", ""), "runs": ("runs", ""),
        "success": ("success (gap <= 1e-9) [95% CI]", ""), "failed": ("failed", ""),
        "feasible": ("feasible", ""), "time_limited": ("stopped by the time limit", ""),
        "gap_mean_ci": ("mean gap [95% CI]", ""), "gap_median_ci": ("median gap [95% CI]", ""),
        "gap_max": ("max gap", "%"), "gap_at_most_mean": ("mean gap at most (no optimum)", "%"),
        "ert_ci": ("ERT (evals) [95% CI]", ""), "seconds_mean": ("mean s", ".4f")}))
    if plot_files.get("maps"):
        out += ["## Allocation maps", "", "Optimal assignments with the paths flown around the zones "
                "(exact model where the instance has it; the paper's instances under the model the paper used, "
                "with straight flights for the fast and euclidean models).", ""]
        out += [f"![map]({p})" for p in plot_files["maps"]] + [""]
    if plot_files.get("convergence"):
        out += ["## Convergence", "", "Best-so-far relative gap to the proven optimum (log) against evaluations "
                "(log), from each solver's first evaluation: the median over its runs (line) and the quartiles "
                "(shaded); a run counts as infinitely far before its first evaluation and at 1e-10 once optimal.", ""]
        out += [f"![convergence]({p})" for p in plot_files["convergence"]] + [""]
    return "\n".join(out)
