"""The evidence behind the report's sentences on published figures: attainability, rounding bounds and
the sensitivity of the paper's DE to the choices the paper leaves open."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pandas as pd

from allocbench.instances.instance_file import Instance
from allocbench.studies.attainability import MAX_ENUMERATED, AssignmentCosts, attainability_many, printed_half_width
from allocbench.studies.rounding import check_summary

FIGURE_COLUMNS = ["instance", "model", "source", "figure", "value", "attainable", "nearest_cost",
                  "expected_by_chance", "matches"]
CHANCE_P = 0.01  # fewer matches than this Poisson tail from the chance level is "at chance level"


def _figures(ref: Any) -> list[tuple[str, float]]:
    out = [(f"values[{k}]", v) for k, v in enumerate(ref.values or ())]
    for name in ("best", "worst"):
        value = getattr(ref, name)
        if value is not None:
            out.append((name, value))
    return out


def reference_figures(instances: dict[str, Instance],
                      matrices: dict[tuple[str, str], np.ndarray]) -> pd.DataFrame:
    """One row per published figure (best, worst, each per-run value) and model built for its
    instance: is it the cost of some assignment, to its printed precision?"""
    rows = []
    for name, inst in sorted(instances.items()):
        if not inst.paper_references:
            continue
        for model in ("euclidean", "fast", "exact", "matrix"):
            costs = matrices.get((name, model))
            if costs is None:
                continue
            enumerated = AssignmentCosts(costs) if max(costs.shape) <= MAX_ENUMERATED else None
            for ref in inst.paper_references:
                figures = _figures(ref)
                if not figures:
                    continue
                half = (0.5 * 10.0 ** -ref.decimals if ref.decimals is not None
                        else printed_half_width([v for _, v in figures]))
                found = attainability_many(costs, [v for _, v in figures], half, enumerated)
                for (figure, value), result in zip(figures, found):
                    rows.append(dict(instance=name, model=model, source=ref.source, figure=figure, value=value,
                                     attainable=result.attainable, nearest_cost=result.nearest_cost,
                                     expected_by_chance=result.expected_by_chance, matches=result.matches,
                                     claimed_model=ref.model, half_width=half))
    return pd.DataFrame(rows, columns=FIGURE_COLUMNS + ["claimed_model", "half_width"])


def attainability_verdicts(figures: pd.DataFrame) -> pd.DataFrame:
    """Per instance x model x source: how many figures are assignment costs, how many chance alone
    would give, and what that allows one to say."""
    from scipy.stats import poisson
    rows = []
    if figures.empty:
        return pd.DataFrame(columns=["instance", "model", "source", "claimed_model", "figures", "attainable",
                                     "expected", "verdict"])
    for (name, model, source), cell in figures.groupby(["instance", "model", "source"], sort=True):
        cell = cell[cell["figure"].str.startswith("values")] if cell["figure"].str.startswith("values").any() else cell
        checked = cell[cell["attainable"].notna()]
        n = len(checked)
        if n == 0:
            verdict = "not checked"
            hits, expected = math.nan, math.nan
        else:
            hits = int(checked["attainable"].astype(bool).sum())
            expected = float(checked["expected_by_chance"].sum())
            if expected / n >= 0.5:
                verdict = "uninformative"
            elif hits == 0:
                verdict = "none attainable"
            elif hits == n:
                verdict = "all attainable"
            elif poisson.sf(hits - 1, expected) > CHANCE_P:
                verdict = "chance level"
            else:
                verdict = "above chance"
        rows.append(dict(instance=name, model=model, source=source, claimed_model=cell["claimed_model"].iloc[0],
                         figures=int(n) if n else len(cell), attainable=hits, expected=expected, verdict=verdict,
                         half_width=float(cell["half_width"].iloc[0])))
    return pd.DataFrame(rows)


def verdict_sentence(row: pd.Series) -> str:
    """The sentence an attainability verdict earns, worded from its numbers."""
    precision = f"to the printed precision (+-{row['half_width']:g})"
    counts = (f"{row['attainable']} of {row['figures']} published figures are the cost of some assignment "
              f"{precision}, where {row['expected']:.2f} would match by chance alone")
    verdict = row["verdict"]
    if verdict == "not checked":
        return f"not checked (more than {MAX_ENUMERATED} UAVs or tasks to enumerate)"
    if verdict == "uninformative":
        return (f"{counts}: assignment costs are so dense around these figures that matching them proves "
                "nothing either way")
    if verdict == "all attainable":
        return f"{counts}: every figure can be a cost of the printed instance under this model"
    if verdict == "none attainable":
        return (f"no published figure is the cost of any assignment {precision} ({row['figures']} checked; "
                f"{row['expected']:.2f} would match by chance alone), so the figures cannot be reproduced from the "
                "printed instance under this model, and their gap to our optimum is not evidence about the algorithm")
    if verdict == "chance level":
        return (f"{counts}: that is chance level, so the published figures cannot be reproduced from the printed "
                "instance under this model, and their gap to our optimum is not evidence about the algorithm")
    return f"{counts}: more than chance, so some figures may be costs of this instance under this model"


def summary_checks(instances: dict[str, Instance]) -> pd.DataFrame:
    """Each stated summary statistic against the per-run values, with the bound rounding allows."""
    rows = []
    for name, inst in sorted(instances.items()):
        for ref in inst.paper_references:
            if not ref.values or len(ref.values) < 2:
                continue
            stated = {k: getattr(ref, k) for k in ("best", "worst", "mean", "median", "variance")}
            half = 0.5 * 10.0 ** -ref.decimals if ref.decimals is not None else printed_half_width(list(ref.values))
            stated_half = (half if ref.decimals is not None
                           else printed_half_width([v for v in stated.values() if v is not None]))
            for check in check_summary(list(ref.values), stated, half, stated_half):
                rows.append(dict(instance=name, source=ref.source, statistic=check.statistic, stated=check.stated,
                                 computed=check.computed, convention=check.convention,
                                 difference=check.difference, bound=check.bound, consistent=check.consistent,
                                 runs=len(ref.values)))
    return pd.DataFrame(rows, columns=["instance", "source", "statistic", "stated", "computed", "convention",
                                       "difference", "bound", "consistent", "runs"])


VARIANT_MEANING = {
    "paper-de": "faithful defaults (stable tie-break, donors exclude the target, generation 0 counts toward G)",
    "paper-de[tie_break=random]": "ties in the rank repair broken at random",
    "paper-de[donors=include-target]": "donors may equal the target",
    "paper-de[budget=20100]": "generation 0 not counted in G: 200 generations after it (20,100 evaluations)",
}


def sensitivity(results: pd.DataFrame, instances: dict[str, Instance]) -> pd.DataFrame:
    """Per paper instance x model: success of each reading of the paper's DE, with a Wilson interval
    and Fisher's exact test of its difference from the faithful default."""
    from scipy.stats import fisher_exact

    from allocbench.analysis.metrics import wilson_interval
    rows = []
    names = {name for name, inst in instances.items() if inst.paper_references}
    ran = results[results["instance"].isin(names) & results["solver"].str.startswith("paper-de")
                  & (results["status"] != "skipped")]
    for (name, model), cell in ran.groupby(["instance", "model"], sort=True):
        base = cell[cell["solver"] == "paper-de"]
        if base.empty or cell["solver"].nunique() < 2:
            continue
        base_wins = int(base["success"].sum())
        for solver, runs in cell.groupby("solver", sort=False):
            wins = int(runs["success"].sum())
            low, high = wilson_interval(wins, len(runs))
            p = (math.nan if solver == "paper-de" else
                 float(fisher_exact([[wins, len(runs) - wins], [base_wins, len(base) - base_wins]])[1]))
            rows.append(dict(instance=name, model=model, solver=solver,
                             reading=VARIANT_MEANING.get(str(solver), str(solver)), runs=len(runs),
                             success_rate=wins / len(runs), success_ci_low=low, success_ci_high=high,
                             gap_mean=float(runs["gap"].mean()), seconds_mean=float(runs["seconds"].mean()),
                             nfe_mean=float(runs["nfe"].mean()), fisher_p=p))
    frame = pd.DataFrame(rows, columns=["instance", "model", "solver", "reading", "runs", "success_rate",
                                        "success_ci_low", "success_ci_high", "gap_mean", "seconds_mean", "nfe_mean",
                                        "fisher_p"])
    order = {name: k for k, name in enumerate(VARIANT_MEANING)}
    return frame.sort_values(["instance", "model", "solver"], key=lambda c: c.map(order) if c.name == "solver" else c,
                             kind="stable", ignore_index=True)
