"""The report's sections, each a function of the report's context returning its lines (compute is
done beforehand by :mod:`allocbench.analysis.tables`); a report is a list of them (:mod:`allocbench.report.outputs`
puts the studies' sections between :data:`BEFORE_STUDIES` and :data:`APPENDIX`)."""

from __future__ import annotations

import math

import pandas as pd

from allocbench.analysis.metrics import SUCCESS_RTOL
from allocbench.analysis.significance import GAP_TESTS
from allocbench.core.family import DEFAULT_FAMILY, family_names, get_family
from allocbench.report import anytime as anytime_report
from allocbench.report.document import ReportContext
from allocbench.report.markdown import interval_cell, markdown_table, md_text, success_cell


def _table_section(frame: pd.DataFrame, title: str, intro: str, columns: dict[str, tuple[str, str]]) -> list[str]:
    """A section that is one table: its heading, its intro and the table; nothing when the table is empty."""
    if frame.empty:
        return []
    return [f"## {title}", "", intro, "", markdown_table(frame, columns)]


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


def header(context: ReportContext) -> list[str]:
    """Title, how to regenerate, provenance and the sweep's configuration."""
    prov, command = context.prov, context.command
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
    return out


def figure_failures(context: ReportContext) -> list[str]:
    """The figures that could not be drawn (the tables are complete without them)."""
    failed = context.figure_failures
    if not failed:
        return []
    out = ["## Figures that could not be drawn", "",
           f"{len(failed)} figure{'s' * (len(failed) != 1)} of this report could not be drawn; "
           "the tables and the other figures are complete.", ""]
    return out + [f"- `{md_text(name)}`: {md_text(why)}" for name, why in failed] + [""]


def time_limited(context: ReportContext) -> list[str]:
    """The runs the time limit stopped: their results depend on the machine."""
    tables = context.tables
    limited = tables.summary[tables.summary["time_limited"] > 0] if "time_limited" in tables.summary else []
    if not len(limited):
        return []
    cells = ", ".join(f"{md_text(r.solver)} on {md_text(r.instance)} / {md_text(r.model)} "
                      f"({int(r.time_limited)} of {int(r.runs)})" for r in limited.itertuples())
    return [f"**{int(limited['time_limited'].sum())} runs were stopped by the time limit** (status `time_limit`; "
            "their results depend on the machine's speed, not only on their seed): " + cells + ".", ""]


def headline(context: ReportContext) -> list[str]:
    """The summary per family (:mod:`allocbench.report.headline`)."""
    from allocbench.report.headline import headline_lines
    return headline_lines(context.tables)


def failures(context: ReportContext) -> list[str]:
    """Every failed run, counted against its solver."""
    tables = context.tables
    out = ["## Failures", ""]
    if tables.failures.empty:
        return out + ["No run failed.", ""]
    out += [f"**{tables.failed_runs} runs failed.** A failed run has no cost: it counts against its "
            "solver's success rate and is left out of its gaps (`failed` in summary.csv).", ""]
    out.append(markdown_table(tables.failures, {
        "solver": ("solver", ""), "instance": ("instance", ""), "model": ("model", ""),
        "runs": ("failed runs", ""), "of": ("of", ""), "status": ("status", ""),
        "message": ("first message", "")}))
    return out


def cross_checks(context: ReportContext) -> list[str]:
    """Whether every optimum is proven and the exact solvers agree; input errors and notes."""
    tables = context.tables
    out = ["## Cross-checks", ""]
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
    return out


def ecdf(context: ReportContext) -> list[str]:
    """The runtime ECDF of the default family (:mod:`allocbench.report.anytime`)."""
    return anytime_report.ecdf_lines(context.tables, context.plot_files)


def random_suite(context: ReportContext) -> list[str]:
    """The generated suite's heuristics by generator layout and size."""
    return _table_section(
        context.tables.suite, "Random suite: heuristics by source and size",
        "The instances that record where they come from (the generated `instances/random/` by their "
        "layout, and problems converted from a published set, such as `gap or-library`), each run measured "
        "against its instance's proven optimum, per source: problem family and layout (never pooled: their "
        "gaps differ by orders of magnitude). `instance mean gaps` is the spread of the per-instance mean "
        "gaps behind the pooled mean. Evaluations follow each solver's declared accounting (memetic-de "
        "charges a swap delta 4/n of an evaluation), so read them with the wall time beside them.", {
            "source": ("source", ""), "n_uavs": ("n", ""), "model": ("model", ""), "solver": ("solver", ""),
            "instances": ("instances", ""), "runs": ("runs", ""), "success_rate": ("success (gap <= 1e-9)", "%1"),
            "feasible": ("feasible", ""), "gap_mean": ("mean gap (feasible runs)", "%"),
            "gap_at_most_mean": ("mean gap at most (no optimum)", "%"),
            "instance_gap_min": ("instance mean gaps: min", "%"),
            "instance_gap_median": ("median", "%"), "instance_gap_max": ("max", "%"), "gap_max": ("max gap", "%"),
            "seconds_mean": ("mean s", ".4f")})


def equal_time(context: ReportContext) -> list[str]:
    """The suite's heuristics at the reference's wall time."""
    return _table_section(
        context.tables.equal_time, "Random suite at equal wall time",
        "Each heuristic's best-so-far at the same wall time: in every instance x model, the median time "
        "paper-de's runs took there (`seconds`), read from the time-stamped best-so-far histories. "
        "`no result` counts runs that had no feasible assignment by then.", {
            "source": ("source", ""), "n_uavs": ("n", ""), "model": ("model", ""), "solver": ("solver", ""),
            "runs": ("runs", ""), "seconds_median": ("seconds", ".4f"),
            "success_rate": ("success (gap <= 1e-9) at that time", "%1"), "gap_mean": ("mean gap", "%"),
            "no_result": ("no result", "")})


def ert(context: ReportContext) -> list[str]:
    """Expected running times by size (:mod:`allocbench.report.anytime`)."""
    return anytime_report.ert_lines(context.tables, context.plot_files)


def profiles(context: ReportContext) -> list[str]:
    """Dolan-More performance profiles (:mod:`allocbench.report.anytime`)."""
    return anytime_report.profile_lines(context.tables, context.plot_files)


def tests(context: ReportContext) -> list[str]:
    """Every heuristic against the reference solver, per cell (tests.csv)."""
    tables = context.tables
    return _tests_lines(tables.tests, tables.reference_solver, tables.results)


def ranks(context: ReportContext) -> list[str]:
    """Friedman, Nemenyi and the critical-difference diagram of the default family."""
    return anytime_report.rank_lines(context.tables, context.plot_files)


def accounting(context: ReportContext) -> list[str]:
    """How each solver's work is counted."""
    frame = context.tables.accounting.copy()
    frame["reads"] = ["yes (declared)" if r["reads_costs"] and r["declared"] else
                      "yes (undeclared: not counted)" if r["reads_costs"] else "no"
                      for _, r in frame.iterrows()]
    return _table_section(
        frame, "How each solver's work is counted",
        "The harness counts every `evaluate` a solver makes and records the best-so-far history itself; "
        "no solver reports its own evaluations. Solvers marked *reads the matrix* also look at the cost "
        "matrix directly; what they charge for that is their declared accounting, so compare them "
        "with their wall time beside their evaluations.", {
            "solver": ("solver", ""), "kind": ("kind", ""), "reads": ("reads the matrix", ""),
            "accounting": ("accounting", "")})


def families(context: ReportContext) -> list[str]:
    """One section per family other than the default (:mod:`allocbench.report.families`)."""
    from allocbench.report.families import family_lines
    return family_lines(context.tables, context.plot_files)


def proofs(context: ReportContext) -> list[str]:
    """Appendix: which solvers proved each optimum."""
    out = ["# Appendix", "", "## Which solvers proved each optimum", ""]
    out.append(markdown_table(context.tables.proven, {
        "instance": ("instance", ""), "model": ("model", ""), "optimum": ("optimum", ".6f"),
        "proven_by": ("proven by", ""), "not_proven": ("not proven (status)", "")}))
    return out


def every_cell(context: ReportContext) -> list[str]:
    """Appendix: every instance x model x solver with its intervals."""
    out = ["## Every instance x model x solver", "", "Full rows: `summary.csv`; every run: `results.csv`.", ""]
    summary = context.tables.summary.copy()
    summary["success"] = [success_cell(r) for _, r in summary.iterrows()]
    summary["gap_mean_ci"] = [interval_cell(r["gap_mean"], r["gap_mean_ci_low"], r["gap_mean_ci_high"], "%")
                              for _, r in summary.iterrows()]
    summary["gap_median_ci"] = [interval_cell(r["gap_median"], r["gap_median_ci_low"], r["gap_median_ci_high"], "%")
                                for _, r in summary.iterrows()]
    summary["ert_ci"] = [interval_cell(r["ert_nfe"], r["ert_ci_low"], r["ert_ci_high"], ".0f")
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
    return out


def maps(context: ReportContext) -> list[str]:
    """Appendix: the allocation maps."""
    return _plots_section(context, "maps", "Allocation maps",
                          "Optimal assignments with the paths flown around the zones (exact model where the instance "
                          "has it; the paper's instances under the model the paper used, with straight flights for "
                          "the fast and euclidean models).")


def convergence(context: ReportContext) -> list[str]:
    """Appendix: best-so-far convergence."""
    return _plots_section(context, "convergence", "Convergence",
                          "Best-so-far relative gap to the proven optimum (log) against evaluations (log), from each "
                          "solver's first evaluation: the median over its runs (line) and the quartiles (shaded); a "
                          "run counts as infinitely far before its first evaluation and at 1e-10 once optimal.")


def _plots_section(context: ReportContext, kind: str, title: str, intro: str) -> list[str]:
    """A section that is a list of plots of one kind (``kind`` is also their alt text); nothing without any."""
    files = context.plot_files.get(kind)
    if not files:
        return []
    return [f"## {title}", "", intro, ""] + [f"![{kind}]({p})" for p in files] + [""]


BEFORE_STUDIES = (header, figure_failures, time_limited, headline, failures, cross_checks, ecdf, random_suite,
                  equal_time, ert, profiles, tests, ranks, accounting, families)
APPENDIX = (proofs, every_cell, maps, convergence)
