"""The report's anytime sections (ECDF, ERT against n, performance profiles, Friedman and the
critical-difference diagram): their figures and their sentences, each computed from the tables."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from allocbench.analysis.metrics import Tables
from allocbench.analysis.profiles import ERT_TARGETS, EcdfPanel, ecdf_final, profile_curves, target_label
from allocbench.core.family import DEFAULT_FAMILY
from allocbench.report.drawing import Figure

MEASURES = ("final cost", "time to optimum")


def figures(folder: Path, tables: Tables) -> list[Figure]:
    """The anytime figures of a sweep, to be drawn into ``folder``."""
    from allocbench.report import profile_plots as pp
    out: list[Figure] = []
    colors = solver_colors(tables)
    overall, panels = tables.ecdf if tables.ecdf else (None, [])
    if overall is not None and overall.curves:
        path = folder / "ecdf-all.png"
        out.append(Figure("ecdf", path, pp.ecdf, (overall, path, colors)))
    if panels and overall is not None:  # the panels are shown in the overall ECDF's section (ecdf_lines)
        path = folder / "ecdf-by-family-and-size.png"
        out.append(Figure("ecdf_panels", path, pp.ecdf_grid, (panels, path, colors)))
    if not tables.ert.empty:
        labels = [target_label(t) for t in ERT_TARGETS]
        for k, source in enumerate(sorted(set(tables.ert["source"]))):
            if tables.ert.loc[tables.ert["source"] == source, "n_uavs"].nunique() < 2:
                continue  # one size: no curve against n (the numbers are in the table)
            path = folder / f"ert-vs-n-{k}.png"
            out.append(Figure("ert", path, pp.ert_against_n, (tables.ert, source, path, labels, colors)))
    if not tables.ratios.empty:
        curves = {m: profile_curves(tables.ratios, m) for m in MEASURES}
        cells = len(tables.ratios[["instance", "model"]].drop_duplicates())
        path = folder / "performance-profiles.png"
        out.append(Figure("profiles", path, pp.performance_profiles, (curves, cells, path, colors)))
    if tables.rank_test is not None:
        path = folder / "critical-difference.png"
        out.append(Figure("cd", path, pp.critical_difference, (tables.rank_test, path, colors)))
    for family, parts in sorted(tables.families.items()):
        panel = parts.get("ecdf")
        if panel is not None and panel.curves:
            path = folder / f"ecdf-{family}.png"
            out.append(Figure(f"ecdf_{family}", path, pp.ecdf, (panel, path, colors)))
        if parts.get("rank_test") is not None:
            path = folder / f"critical-difference-{family}.png"
            out.append(Figure(f"cd_{family}", path, pp.critical_difference, (parts["rank_test"], path, colors)))
    return out


def solver_colors(tables: Tables) -> dict[str, str]:
    """The report's colour of each heuristic (the same in every figure)."""
    from allocbench.report.profile_plots import palette
    results = tables.results
    return palette(sorted(set(results.loc[results["kind"] == "heuristic", "solver"].astype(str))))


def _pct(value: float) -> str:
    return f"{100 * value:.1f}%"


def _ecdf_sentence(panel: EcdfPanel) -> str:
    final = ecdf_final(panel)
    order = sorted(final, key=lambda s: -final[s])
    parts = [f"{s} {_pct(final[s])}" for s in order]
    line = (f"By the end of its budget each solver reached this share of its (run, target) pairs over "
            f"the {panel.cells} instance x models: " + ", ".join(parts) + ".")
    if panel.left_out:
        line += (" Left out because they did not run on every instance x model: "
                 + ", ".join(panel.left_out) + ".")
    return line


def ecdf_lines(tables: Tables, files: dict[str, list[str]]) -> list[str]:
    """The headline section: the suite-wide ECDF, then one panel per family and size."""
    overall, panels = tables.ecdf if tables.ecdf else (None, [])
    if overall is None:
        return []
    out = ["## Anytime performance: ECDF over gap targets", "",
           "cocopp's headline plot with proven optima as the reference: for each heuristic, the fraction of "
           "(run, target) pairs whose best-so-far cost came within the target of the proven optimum, against "
           "the evaluations the harness counted; targets are the relative gaps 1e-1, 1e-2, ..., 1e-8 and "
           "optimal (gap <= 1e-9). A curve ends (x) where the solver's budget ran out. Read from the runs' "
           "histories, so nothing was rerun.", ""]
    out += [f"![ECDF over gap targets]({p})" for p in files.get("ecdf", [])] + [""]
    out += [_ecdf_sentence(overall), ""]
    if files.get("ecdf_panels"):
        out += ["Per source and size (the curves of a panel compare only solvers that ran on all its cells):", ""]
        out += [f"![ECDF per source and size]({p})" for p in files["ecdf_panels"]] + [""]
        out += [leader_sentence(panel) for panel in panels] + [""]
    return out


def leader_sentence(panel: EcdfPanel) -> str:
    """Who reached the most (run, target) pairs in a panel, with a bootstrap interval over runs; a
    leader whose interval holds the runner-up's share is not named."""
    from allocbench.analysis.profiles import share_interval
    final = ecdf_final(panel)
    if not final:
        return f"- {panel.title}: no solver ran on every cell."
    order = sorted(final, key=lambda s: (-final[s], s))
    leader = order[0]
    low, high = share_interval(panel, leader)
    runs = len(panel.per_run.get(leader, ()))
    shown = f"{leader} ({_pct(final[leader])}" + (f" [{_pct(low)}, {_pct(high)}] over {runs} runs)"
                                                 if math.isfinite(low) else f", {runs} run{'s' * (runs != 1)})")
    if final[leader] == 0:
        return f"- {panel.title}: no solver reached any (run, target) pair."
    if len(order) == 1:
        return f"- {panel.title}: only {shown} ran on every cell."
    second = order[1]
    if not math.isfinite(low) or low <= final[second]:
        return (f"- {panel.title}: no leader is named: {shown} and {second} ({_pct(final[second])}) are within the "
                "noise of these runs (the runner-up's share lies inside the leader's 95% interval).")
    return f"- {panel.title}: most pairs reached by {shown}; next {second} ({_pct(final[second])})."


def _ert_text(row: pd.Series) -> str:
    if not math.isfinite(row["ert"]):
        return f"never reached (0 of {row['runs']} runs)"
    high = "inf" if not math.isfinite(row["ci_high"]) else f"{row['ci_high']:.0f}"
    return f"{row['ert']:.0f} [{row['ci_low']:.0f}, {high}]"


def ert_lines(tables: Tables, files: dict[str, list[str]]) -> list[str]:
    if tables.ert.empty:
        return []
    frame = tables.ert.copy()
    frame["ert_text"] = [_ert_text(r) for _, r in frame.iterrows()]
    frame["reached"] = [f"{r['successes']} / {r['runs']}" for _, r in frame.iterrows()]
    wide = frame.pivot_table(index=["source", "n_uavs", "solver"], columns="target", values="ert_text",
                             aggfunc="first").reset_index()
    labels = [target_label(t) for t in ERT_TARGETS if target_label(t) in wide.columns]
    from allocbench.report.markdown import markdown_table
    out = ["## Expected running time against n", "",
           "ERT (COCO): all evaluations the runs spent, to the target or to the end of the budget, divided by "
           "the number of runs that reached it, pooled over the instances of a source and size; in brackets a "
           "bootstrap 95% interval over the runs (2,000 resamples). An upper end of inf means the data cannot "
           "rule out a solver that never gets there; a target no run reached is shown as such.", ""]
    out += [f"![ERT against n]({p})" for p in files.get("ert", [])] + [""]
    columns = {"source": ("source", ""), "n_uavs": ("n", ""), "solver": ("solver", "")}
    columns.update({label: (f"ERT to {label} [95% CI]", "") for label in labels})
    out.append(markdown_table(wide, columns))
    return out + [""]


def profile_lines(tables: Tables, files: dict[str, list[str]]) -> list[str]:
    if tables.ratios.empty:
        return []
    cells = len(tables.ratios[["instance", "model"]].drop_duplicates())
    out = ["## Performance profiles", "",
           f"Dolan-More profiles over the {cells} instance x models with a proven optimum: for a solver, the share "
           "of instance x models on which its measure is within a factor tau of the best solver's there. "
           "`final cost` is the mean final cost of its runs (so tau - 1 is a relative excess over the best "
           "mean; within 1e-9 of the best is a tie); `time to optimum` is its expected wall time to the optimum "
           "(seconds spent, to the optimum or "
           "to the end, per run that reached it; infinite without one, so that curve never reaches 1).", ""]
    out += [f"![performance profiles]({p})" for p in files.get("profiles", [])] + [""]
    for measure in MEASURES:
        mine = tables.ratios[tables.ratios["measure"] == measure]
        best = mine.groupby("solver")["ratio"].apply(lambda r: float((r == 1.0).mean()))
        never = mine.groupby("solver")["ratio"].apply(lambda r: int((~np.isfinite(r)).sum()))
        parts = [f"{s} {_pct(best[s])}" + (f" (infinite on {never[s]})" if never[s] else "")
                 for s in best.sort_values(ascending=False).index]
        out.append(f"- {measure}: share of instance x models where the solver is the best (tau = 1): "
                   + ", ".join(parts) + ".")
    return out + [""]


def rank_lines(tables: Tables, files: dict[str, list[str]], alpha: float = 0.05,
               family: str = DEFAULT_FAMILY) -> list[str]:
    """Friedman, Nemenyi and the critical-difference diagram of one problem family."""
    primary = family == DEFAULT_FAMILY  # the default family's sections are the report's own
    test = tables.rank_test if primary else tables.families.get(family, {}).get("rank_test")
    if test is None:
        return []
    ranks = sorted(test.mean_ranks.items(), key=lambda kv: kv[1])
    separated = [(a, b) for i, a in enumerate(test.solvers) for b in test.solvers[i + 1:]
                 if test.nemenyi_p.loc[a, b] < alpha]
    heading = "##" if primary else "###"
    scope = "" if primary else f" ({family})"
    out = [f"{heading} Across instances{scope}: Friedman test and critical differences", "",
           f"Friedman's test over {test.blocks} distinct problems (blocks: {test.blocking}) of the mean final gap "
           f"of {len(test.solvers)} heuristics (a failed or infeasible run counts as an infinite gap, a gap within "
           "the success "
           "tolerance as 0; ties share a rank), "
           "followed by Nemenyi's all-pairs test (scikit-posthocs); Demsar (2006).", "",
           f"Friedman chi-square = {test.statistic:.3f}, p = {test.p:.3g}, Kendall's W = {test.kendall_w:.3f}. "
           "Mean ranks (1 = smallest mean gap): " + ", ".join(f"{s} {r:.2f}" for s, r in ranks) + ".", ""]
    if test.p >= alpha:
        out.append(f"At alpha = {alpha:g} no difference between the solvers' ranks is detected with {test.blocks} "
                   "blocks (not evidence that they are equal).")
    elif separated:
        out.append(f"Nemenyi separates at alpha = {alpha:g} (critical difference {test.critical_difference:.2f}): "
                   + "; ".join(f"{a} and {b}" for a, b in separated) + ". Pairs not named are not separated.")
    else:
        out.append(f"Nemenyi separates no pair at alpha = {alpha:g} (critical difference "
                   f"{test.critical_difference:.2f}), although Friedman's test rejects equal ranks.")
    if test.left_out:
        out[-1] += " Left out because they did not run on every instance x model: " + ", ".join(test.left_out) + "."
    key = "cd" if primary else f"cd_{family}"
    out += [""] + [f"![critical-difference diagram]({p})" for p in files.get(key, [])] + [""]
    label = "(all)" if primary else f"(all {family})"
    out.append(f"The Friedman row and one Nemenyi row per pair are in `tests.csv` (`instance` = `{label}`; Nemenyi's "
               "p-values are already adjusted for all pairs, so they have no `p_holm`).")
    return out + [""]
