"""The paper study's report section: the paper's figures beside the proven optima, their
attainability, the rounding bounds of its statistics, the fast model's error, and the paper's DE
under its open readings (every sentence computed from its table)."""

from __future__ import annotations

import math
from typing import Any

import pandas as pd

from allocbench.report.markdown import markdown_table, md_text, success_cell, table_section


def _paper_sentences(reference: pd.DataFrame, verdicts: pd.DataFrame) -> list[str]:
    """One sentence per published figure set, each clause computed from its evidence."""
    from allocbench.studies.evidence import verdict_sentence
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


def _model_error_lines(frame: pd.DataFrame) -> list[str]:
    """The fast model's costs as a distribution over instances, never a bare maximum."""
    lines = [""]
    for column, what in (("allocation_loss", "allocation loss"), ("fast_inflation", "fast inflation")):
        values = frame[column].astype(float)
        zero = int((values.abs() <= 1e-12).sum())
        lines.append(f"- {what.capitalize()} over the {len(values)} instances with zones: at most "
                     f"{100 * values.max():.3f}%, median {100 * values.median():.3f}%, zero on {zero} of them.")
    return lines + [""]


def _attainability_lines(paper: Any) -> list[str]:
    """Whether the published figures are costs of the printed instance at all, under each model."""
    from allocbench.studies.evidence import verdict_sentence
    if paper.verdicts.empty:
        return []
    out = ["### Are the published figures costs of the printed instance?", "",
           "A figure printed to d decimals stands for every cost within half a unit of its last decimal. "
           "All assignments are enumerated (meet in the middle, up to n = 11) to find whether any has such a "
           "cost, under each model, and the local density of assignment costs around each figure gives the "
           "number of matches chance alone would produce. Every figure is in `references.csv`.", ""]
    for _, v in paper.verdicts.iterrows():
        claimed = " (the model the paper claims)" if v["model"] == v["claimed_model"] else ""
        out.append(f"- **{md_text(v['instance'])}**, {md_text(v['source'])}, {v['model']} model{claimed}: "
                   f"{verdict_sentence(v)}.")
    return out + [""]


def _summary_check_lines(checks: pd.DataFrame) -> list[str]:
    """The paper's summary rows against what rounding its per-run values can explain."""
    out = table_section(
        checks, "The paper's summary rows against its own per-run values",
        "Each stated statistic is recomputed from the per-run values it summarises. Those values are printed "
        "to a few decimals, so a statistic may differ from them by as much as rounding can cause: `bound` is "
        "that largest difference (half a unit in the last decimal for best, worst, mean and median; for the "
        "variance, the exact bound from the values' spread). Means and variances are tried as written; the "
        "variance both as sample (n - 1) and population (n); the median under each common convention.", {
            "instance": ("instance", ""), "statistic": ("statistic", ""), "stated": ("stated", ".4f"),
            "computed": ("recomputed", ".4f"), "convention": ("convention that fits best", ""),
            "difference": ("difference", "+.4f"), "bound": ("rounding bound", ".4f"),
            "consistent": ("within the bound", "")}, level=3)
    if not out:
        return []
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
    frame = frame.copy()
    frame["success"] = [success_cell(r) for _, r in frame.iterrows()]
    out = table_section(
        frame, "Which reading of the paper's DE changes the result",
        "The paper leaves some choices of its DE open. Each reading ran beside the faithful default on the "
        "paper's instances, with its own seeds. Success is reaching the proven optimum within 1e-9 (relative); "
        "`p` is Fisher's exact test of the difference from the default's success count.", {
            "instance": ("instance", ""), "model": ("model", ""), "solver": ("solver", ""), "reading": ("reading", ""),
            "runs": ("runs", ""), "success": ("success (gap <= 1e-9) [95% CI]", ""), "gap_mean": ("mean gap", "%"),
            "nfe_mean": ("mean evals", ".0f"), "seconds_mean": ("mean s", ".4f"),
            "fisher_p": ("p vs default", ".3g")})
    significant = frame[frame["fisher_p"] < 0.05]
    if significant.empty:
        from allocbench.analysis.significance import power_large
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


def paper_study_lines(paper: Any) -> list[str]:
    """The forensics of the one paper this suite started from, after the general results: its figures
    against proven optima, their attainability and rounding, its re-scored solutions, its DE's open
    readings and its fast model's cost."""
    out: list[str] = []
    if not paper.reference.empty:
        out += ["## The paper's experiments against proven optima", "",
                "The paper's \"global optimal\" is the best of its 30 DE runs; ours is proven. "
                "`paper at opt` is the share of the paper's per-run figures that equal our optimum (to the 4 "
                "decimals printed), `paper below opt` the share below it, which no assignment can reach "
                "under our model.", ""]
        ref = paper.reference.copy()
        ref["ours_ci"] = [success_cell(pd.Series(dict(success_rate=r["ours_success_rate"],
                                                      success_ci_low=r["ours_ci_low"],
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
        out += _paper_sentences(paper.reference, paper.verdicts) + [""]
        out += _attainability_lines(paper) + _summary_check_lines(paper.summary_checks)
    if not paper.rescored.empty:
        out += ["### The paper's reported solutions, re-scored", "",
                "Each reported assignment (1-based, task of UAV 1, 2, ...) scored under our models. "
                "`flights entering zones` applies the design's crossing test (distance from a zone's centre "
                "to the straight segment < R) to the straight flights of that assignment.", ""]
        out.append(markdown_table(paper.rescored, {
            "instance": ("instance", ""), "solution": ("reported solution", ""), "model": ("model", ""),
            "rescored": ("our score", ".4f"), "reported": ("paper figure", ".4f"),
            "matches": ("equals paper figure", ""), "flights_entering_zones": ("flights entering zones (count)", "")}))
        for (name, solution), group in paper.rescored.groupby(["instance", "solution"], sort=True):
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
    out += _sensitivity_lines(paper.sensitivity)
    if not paper.model_error.empty:
        out += ["## What the paper's fast model costs", "",
                "`allocation loss` is the exact flight length of the fast model's optimal assignment over the "
                "exact optimum: how much choosing with Eq. (9) misleads the allocation. `fast inflation` is the "
                "fast model's optimum over the exact optimum. `pairs over` is the share of UAV-task pairs whose "
                "fast distance exceeds the exact one. A different assignment with 0% loss is a tie: the fast "
                "model's choice is another assignment of the same exact length.", ""]
        out.append(markdown_table(paper.model_error, {
            "instance": ("instance", ""), "n_zones": ("zones", ""), "exact_optimum": ("exact optimum", ".4f"),
            "exact_cost_of_fast_choice": ("exact length of fast choice", ".4f"),
            "allocation_loss": ("allocation loss", "%"), "different_assignment": ("different assignment", ""),
            "fast_optimum": ("fast optimum", ".4f"), "fast_inflation": ("fast inflation", "%"),
            "pairs_fast_over_exact": ("pairs over", "%1")}))
        out += _model_error_lines(paper.model_error)
    if out:
        out = ["# The paper study", "", "Everything below is about the seed paper's instances, figures and DE; the "
               "general results are above.", ""] + out
    return out
