"""The report's opening summary: per problem family, each heuristic's rank across distinct problems
(with the critical-difference verdict), success rate and median gap with intervals, and time, in
one table a reader can quote; every pooled figure is printed beside its parts (per source and size)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pandas as pd

from allocbench.analysis.bootstrap import cell_rng, median_interval
from allocbench.analysis.metrics import Tables, flags, wilson_interval
from allocbench.analysis.profiles import source_of as instance_source
from allocbench.core.family import DEFAULT_FAMILY

HEADLINE_COLUMNS = ["problem", "solver", "mean_rank", "rank_verdict", "runs", "proven_runs", "success_rate",
                    "success_ci_low", "success_ci_high", "gap_median", "gap_ci_low", "gap_ci_high", "feasible",
                    "gap_at_most_median", "seconds_median", "parts"]


def _rank_test(tables: Tables, family: str) -> Any:
    return tables.rank_test if family == DEFAULT_FAMILY else tables.families.get(family, {}).get("rank_test")


def _verdict(test: Any, solver: str, alpha: float = 0.05) -> tuple[float, str]:
    """The solver's mean rank, and whether Nemenyi separates it from the best-ranked solver."""
    if test is None or solver not in test.mean_ranks:
        return math.nan, "not ranked (did not run on every problem, or too few solvers or problems)"
    best = min(test.mean_ranks, key=lambda s: test.mean_ranks[s])
    if solver == best:
        return test.mean_ranks[solver], "best mean rank"
    p = float(test.nemenyi_p.loc[solver, best])
    if p < alpha:
        return test.mean_ranks[solver], f"behind {best} (Nemenyi p = {p:.2g})"
    return test.mean_ranks[solver], f"not separated from {best} with {test.blocks} problems (p = {p:.2g})"


def source_of(tables: Tables, instance: str, n_uavs: Any, n_tasks: Any) -> str:
    """Where an instance comes from and its size: the unit a figure is never pooled across silently."""
    return f"{instance_source(tables.instances.get(instance))} {n_uavs}x{n_tasks}"


def _parts(runs: pd.DataFrame) -> str:
    """Success per source and size, beside the pooled figure."""
    pieces = []
    for source, group in runs.groupby("source", sort=True):
        proven = group[np.isfinite(group["optimum"].astype(float))]
        if len(proven):
            pieces.append(f"{source}: {flags(proven['success']).mean():.0%} of {len(proven)}")
        else:
            pieces.append(f"{source}: no optimum, {int(flags(group['feasible']).sum())}/{len(group)} feasible")
    return "; ".join(pieces)


def headline(tables: Tables) -> pd.DataFrame:
    """One row per problem family x heuristic (see the module docstring)."""
    results = tables.results
    heur = results[(results["kind"] == "heuristic") & (results["status"] != "skipped")]
    if heur.empty:
        return pd.DataFrame(columns=HEADLINE_COLUMNS)
    sizes = tables.summary.drop_duplicates("instance").set_index("instance")[["n_uavs", "n_tasks"]]
    heur = heur.assign(source=[source_of(tables, str(i), sizes.loc[i, "n_uavs"] if i in sizes.index else "?",
                                         sizes.loc[i, "n_tasks"] if i in sizes.index else "?")
                               for i in heur["instance"]])
    rows = []
    for (family, solver), runs in heur.groupby(["problem", "solver"], sort=True):
        proven = runs[np.isfinite(runs["optimum"].astype(float))]
        wins = flags(proven["success"])
        low, high = wilson_interval(int(wins.sum()), len(proven))
        gaps = proven.loc[flags(proven["feasible"]), "gap"].to_numpy(float, na_value=np.nan)
        gaps = gaps[np.isfinite(gaps)]
        rng = cell_rng("headline", family, solver)
        gap_ci = median_interval(gaps, rng) if len(gaps) > 1 else (math.nan, math.nan)
        unproven = runs[~np.isfinite(runs["optimum"].astype(float))]
        at_most = unproven["gap_at_most"].to_numpy(float, na_value=np.nan)
        at_most = at_most[np.isfinite(at_most)]
        rank, verdict = _verdict(_rank_test(tables, str(family)), str(solver))
        rows.append(dict(problem=family, solver=solver, mean_rank=rank, rank_verdict=verdict, runs=len(runs),
                         proven_runs=len(proven), success_rate=wins.mean() if len(proven) else math.nan,
                         success_ci_low=low, success_ci_high=high,
                         gap_median=float(np.median(gaps)) if len(gaps) else math.nan,
                         gap_ci_low=gap_ci[0], gap_ci_high=gap_ci[1], feasible=int(flags(runs["feasible"]).sum()),
                         gap_at_most_median=float(np.median(at_most)) if len(at_most) else math.nan,
                         seconds_median=float(runs["seconds"].median()), parts=_parts(runs)))
    frame = pd.DataFrame(rows, columns=HEADLINE_COLUMNS)
    frame["order"] = frame["mean_rank"].fillna(np.inf)
    return frame.sort_values(["problem", "order", "solver"], kind="stable").drop(columns="order")


def _pct(value: float, digits: int = 1) -> str:
    return "-" if not math.isfinite(value) else f"{100 * value:.{digits}f}%"


def headline_lines(tables: Tables) -> list[str]:
    """The summary section's Markdown."""
    from allocbench.report.markdown import md_text
    frame = headline(tables)
    if frame.empty:
        return []
    out = ["## Summary", "",
           "Per problem family, each heuristic: its mean rank across distinct problems (Friedman; 1 = smallest "
           "mean gap) and whether Nemenyi's test separates it from the best-ranked one; its success rate over the "
           "runs on proven optima with the Wilson 95% interval; its median gap over the feasible runs there with a "
           "bootstrap 95% interval; the feasible runs; where no optimum is proven, the median *at most* gap "
           "(against the certified bound); its median wall time per run. The pooled rate is printed beside its "
           "parts (source and size): read the parts before quoting the pool.", ""]
    for family, group in frame.groupby("problem", sort=True):
        out += [f"### {md_text(family)}", "",
                "| solver | mean rank | rank verdict | success (gap <= 1e-9) [95% CI] | median gap [95% CI] | "
                "feasible | "
                "gap at most (no optimum) | median s | success by source and size |",
                "|---|---|---|---|---|---|---|---|---|"]
        for r in group.itertuples(index=False):
            success = (f"{_pct(r.success_rate)} of {r.proven_runs} [{_pct(r.success_ci_low, 0)}, "
                       f"{_pct(r.success_ci_high, 0)}]" if r.proven_runs else "- (no proven optimum)")
            gap = _pct(r.gap_median, 3) + (f" [{_pct(r.gap_ci_low, 3)}, {_pct(r.gap_ci_high, 3)}]"
                                           if math.isfinite(r.gap_ci_low) else "")
            rank = "-" if not math.isfinite(r.mean_rank) else f"{r.mean_rank:.2f}"
            out.append(f"| {md_text(r.solver)} | {rank} | {md_text(r.rank_verdict)} | {success} | {gap} | "
                       f"{r.feasible}/{r.runs} | {_pct(r.gap_at_most_median, 3)} | {r.seconds_median:.3f} | "
                       f"{md_text(r.parts)} |")
        out.append("")
    return out
