"""The report's section per problem family beyond lap (gap, bottleneck, routing): what "proven" means there,
each instance's evidence (engines, agreement, certified bound), and the heuristics against it."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from allocbench.analysis.metrics import NO_FEASIBLE, Tables, relative_gap, sense_of, tidy_gap
from allocbench.core.family import DEFAULT_FAMILY, family_names, get_family
from allocbench.report import anytime as anytime_report


def _fmt(value: float, spec: str = ".6g") -> str:
    if value is None or math.isnan(float(value)):
        return "-"
    return "inf" if math.isinf(float(value)) else format(float(value), spec)


def _gap(value: float) -> str:
    return format(tidy_gap(value), ".3%")


def _evidence_rows(ran: pd.DataFrame, bound_words: str, sense: float = 1.0) -> list[str]:
    lines = ["| instance | model | n_uavs x n_tasks | optimum | proven by | engines (status, cost) | best known | "
             f"{bound_words} | bound gap |", "|---|---|---|---|---|---|---|---|---|"]
    for (name, model), cell in ran.groupby(["instance", "model"], sort=True):
        exact = cell[cell["kind"] == "exact"]
        optimum = float(cell["optimum"].iloc[0])
        proven_by = ", ".join(sorted(set(cell.loc[cell["proven"], "solver"]))) if math.isfinite(optimum) else "none"
        engines = "; ".join(f"{r['solver']} {r['status']} {_fmt(r['cost'], '.10g')}" for _, r in exact.iterrows())
        known, lower = float(cell["best_known"].iloc[0]), float(cell["lower_bound"].iloc[0])
        shape = f"{cell['n_uavs'].iloc[0]} x {cell['n_tasks'].iloc[0]}"
        lines.append(f"| {name} | {model} | {shape} | {_fmt(optimum, '.10g')} | {proven_by} | {engines or '-'} | "
                     f"{_fmt(known, '.10g')} | {_fmt(lower, '.10g')} | "
                     f"{'-' if not math.isfinite(lower) else _gap(relative_gap(known, lower, sense))} |")
    return lines + [""]


def _published_rows(published: pd.DataFrame, names: set[str]) -> list[str]:
    mine = published[published["instance"].isin(names)] if not published.empty else published
    if mine.empty:
        return []
    agree = int((mine["verdict"] == "equals the proven optimum").sum())
    lines = [f"Published optima (each instance's `reference` best, on the cost scale of the file): {agree} of "
             f"{len(mine)} equal the optimum proven here.", "",
             "| instance | model | source | published | proven optimum | best known | certified lower bound | "
             "verdict | a cost gap is this share in profit |", "|---|---|---|---|---|---|---|---|---|"]
    for _, r in mine.iterrows():
        lines.append(f"| {r['instance']} | {r['model']} | {r['source']} | {_fmt(r['published'], '.10g')} | "
                     f"{_fmt(r['optimum'], '.10g')} | {_fmt(r['best_known'], '.10g')} | "
                     f"{_fmt(r['lower_bound'], '.10g')} | {r['verdict']} | {_fmt(r['cost_to_profit'], '.4f')} |")
    if mine["cost_to_profit"].notna().any():
        lines += ["", "A maximisation set is written as costs offset - p_ij, so every gap on it (here and below) is "
                  "relative to that cost, not to the profit: a cost gap g is g times the last column in profit "
                  f"(from {mine['cost_to_profit'].min():.4f} to {mine['cost_to_profit'].max():.4f} here)."]
    return lines + [""]


def _heuristic_rows(summary: pd.DataFrame, results: pd.DataFrame, tables: Tables) -> list[str]:
    """Per solver, one row per source and size (never pooled across them silently), then the pooled
    row beside its parts."""
    from allocbench.report.headline import source_of
    heur = summary[summary["kind"] == "heuristic"]
    heur = heur.assign(source=[source_of(tables, str(r.instance), r.n_uavs, r.n_tasks) for r in heur.itertuples()])
    lines = ["| solver | source and size | instance x models | runs | failed | feasible | no feasible found | "
             "success on proven optima (gap <= 1e-9) | mean gap (proven, feasible runs) | "
             "mean gap at most (unproven, vs bound) | mean s |", "|---|---|---|---|---|---|---|---|---|---|---|"]

    def row(solver: str, label: str, cell: pd.DataFrame) -> str:
        mine = results[(results["solver"] == solver) & results["instance"].isin(set(cell["instance"]))]
        nothing = int((mine["status"] == NO_FEASIBLE).sum())
        proven = cell[np.isfinite(cell["optimum"].astype(float))]
        unproven = cell[~np.isfinite(cell["optimum"].astype(float))]
        wins = float((proven["success_rate"] * proven["runs"]).sum())
        rate = f"{wins / proven['runs'].sum():.1%} of {int(proven['runs'].sum())}" if len(proven) else "-"
        gap = _fmt(proven["gap_mean"].mean(), ".3%") if len(proven) else "-"
        at_most = _fmt(unproven["gap_at_most_mean"].mean(), ".3%") if len(unproven) else "-"
        return (f"| {solver} | {label} | {len(cell)} | {int(cell['runs'].sum())} | {int(cell['failed'].sum())} | "
                f"{int(cell['feasible'].sum())} | {nothing} | {rate} | {gap} | {at_most} | "
                f"{_fmt(cell['seconds_mean'].mean(), '.3f')} |")
    for solver, cell in heur.groupby("solver", sort=True):
        parts = list(cell.groupby("source", sort=True))
        lines += [row(str(solver), str(source), part) for source, part in parts]
        if len(parts) > 1:
            lines.append(row(str(solver), "**all of the above (pooled)**", cell))
    return lines + [""]


def _published_best(generator: dict) -> float:
    value = generator.get("published_optimum", generator.get("published_best_known"))
    return float(value) if value is not None else math.nan


def _median(values: pd.Series, spec: str) -> str:
    finite = values[np.isfinite(values.astype(float))]
    return _fmt(float(finite.median()), spec) if len(finite) else "-"


def frontier_lines(tables: Tables, ran: pd.DataFrame) -> list[str]:
    """The published GAP collections (instances converted with their published values) per type and
    size: what is proven here, the certified bound against the published best, and each heuristic's
    median gap to both; a type is never pooled with another."""
    labels = {name: inst.generator for name, inst in tables.instances.items()
              if get_family(inst.problem).bounded and "published_status" in inst.generator and "type" in inst.generator}
    mine = ran[ran["instance"].isin(labels)]
    if mine.empty:
        return []
    mine = mine.assign(type=[str(labels[i]["type"]).upper() for i in mine["instance"]],
                       size=[f"{labels[i]['agents']} x {labels[i]['jobs']}" for i in mine["instance"]],
                       published=[_published_best(labels[i]) for i in mine["instance"]])
    mine = mine.assign(to_bound=[relative_gap(c, b) if math.isfinite(c) and b > 0 else math.nan
                                 for c, b in zip(mine["cost"].astype(float), mine["lower_bound"].astype(float))],
                       to_published=[relative_gap(c, p) if math.isfinite(c) and p > 0 else math.nan
                                     for c, p in zip(mine["cost"].astype(float), mine["published"])])
    lines = ["### The published GAP instances, per type and size", "",
             "Instances converted by `allocbench convert-gap` with their published values (OR-Library types A-D, "
             "Yagiura's types C-E; `data/gap-hard/`). *Proven here* counts instance x models with an optimum proven "
             "in this sweep; the bound gap is (best known - certified bound) / certified bound, the certified bound "
             "being the best of the LP bound and the Lagrangian bounds recomputed from gap-lagrange's multipliers.", "",
             "| type | agents x jobs | instances | proven here | equal to the published optimum | median bound gap | "
             "median best known vs published best | exact engines' median s |", "|---|---|---|---|---|---|---|---|"]
    for (kind, size), cell in mine.groupby(["type", "size"], sort=True):
        first = cell.drop_duplicates(["instance", "model"])
        proven = first[np.isfinite(first["optimum"].astype(float))]
        equal = int(sum(abs(o - p) <= 1e-9 * max(1.0, abs(p)) for o, p in zip(proven["optimum"].astype(float),
                                                                              proven["published"])))
        bound_gap = pd.Series([relative_gap(k, b) if math.isfinite(k) and b > 0 else math.nan
                               for k, b in zip(first["best_known"].astype(float), first["lower_bound"].astype(float))])
        known_gap = pd.Series([relative_gap(k, p) if math.isfinite(k) else math.nan
                               for k, p in zip(first["best_known"].astype(float), first["published"])])
        exact = cell[cell["kind"] == "exact"]
        lines.append(f"| {kind} | {size} | {len(first)} | {len(proven)} of {len(first)} | {equal} of {len(proven)} | "
                     f"{_median(bound_gap, '.3%')} | {_median(known_gap, '.3%')} | "
                     f"{_median(exact['seconds'].astype(float), '.2f')} |")
    lines += ["", "Heuristics on them: the median over feasible runs of the gap to the certified bound (an upper bound "
              "on the gap to the optimum) and to the published optimum or best known.", "",
              "| type | agents x jobs | solver | runs | feasible | median gap to the certified bound | "
              "median gap to the published best | median s |", "|---|---|---|---|---|---|---|---|"]
    heur = mine[mine["kind"] == "heuristic"]
    for (kind, size, solver), cell in heur.groupby(["type", "size", "solver"], sort=True):
        feasible = cell[np.isfinite(cell["to_published"].astype(float))]
        lines.append(f"| {kind} | {size} | {solver} | {len(cell)} | {len(feasible)} | "
                     f"{_median(feasible['to_bound'], '.3%')} | {_median(feasible['to_published'], '.3%')} | "
                     f"{_median(cell['seconds'].astype(float), '.3f')} |")
    return lines + [""]


def _objective(tables: Tables, name: str) -> str:
    instance = tables.instances.get(name)
    return str(instance.extra.get("objective", "total")) if instance is not None else "-"


def _proving_by_size(sized: pd.DataFrame, tables: Tables) -> list[str]:
    """Per size and objective: how many instance x models an engine closed, each engine's count of
    zero-gap optimal claims and its median seconds; where none closed, the median engines' bound gap."""
    sized = sized.assign(objective=[_objective(tables, str(name)) for name in sized["instance"]])
    sense = sense_of(sized["problem"].iloc[0]) if len(sized) else 1.0
    lines = ["### Routing: where the exact engines stop proving, by size", "",
             "| n_uavs x n_tasks | objective | instance x models | proven | each engine: optimal claims / runs, "
             "median s | median bound gap where not proven |", "|---|---|---|---|---|---|"]
    for (pairs, shape, objective), group in sized.assign(shape=sized["n_uavs"].astype(str) + " x "
                                                         + sized["n_tasks"].astype(str)).groupby(
            ["pairs", "shape", "objective"], sort=True):
        cells = group.drop_duplicates(["instance", "model"])
        proven = cells["optimum"].astype(float).map(math.isfinite)
        exact = group[group["kind"] == "exact"]
        engines = "; ".join(f"{solver} {int((runs['status'] == 'optimal').sum())}/{len(runs)}, "
                            f"{_median(runs['seconds'].astype(float), '.1f')}"
                            for solver, runs in exact.groupby("solver", sort=True))
        open_cells = cells[~proven.to_numpy(bool)]
        gaps = pd.Series([tidy_gap(relative_gap(float(k), float(b), sense)) for k, b in zip(open_cells["best_known"],
                                                                          open_cells["lower_bound"])
                          if math.isfinite(float(k)) and math.isfinite(float(b))], dtype=float)
        lines.append(f"| {shape} | {objective} | {len(cells)} | {int(proven.sum())} | {engines or '-'} | "
                     f"{_median(gaps, '.3%') if len(open_cells) else '-'} |")
    return lines + [""]


def routing_lines(tables: Tables, ran: pd.DataFrame) -> list[str]:
    """Per routing instance and model (by size): where the engines stop proving, the best known value
    beside the engines' bound and any published optimum, and each heuristic's median distance from
    them; the uncounted solvers (which evaluate inside compiled code) are marked as such."""
    from allocbench.solvers import registered
    sense = sense_of(ran["problem"].iloc[0]) if len(ran) else 1.0
    which = "highest lower bound" if sense > 0 else "lowest upper bound on the prize"
    lines = ["### Routing: where the engines stop proving, and the heuristics against the best known", "",
             f"Per instance x model, by size. *Engines* lists each exact engine's status and seconds; the bound is the "
             f"{which} the engines reported (their claim, not recomputed); *published* is mTSPLib's optimum where the "
             "instance is one of its cases. A heuristic's gap is its median over feasible runs against the proven "
             "optimum where there is one, else against the best known (*at most* against the bound is then the "
             "figure that bounds its distance from the optimum).", "",
             "| instance | model | n_uavs x n_tasks | objective | engines (status, s) | proven optimum | best known | "
             "engines' bound | published |", "|---|---|---|---|---|---|---|---|---|"]
    sized = ran.assign(pairs=ran["n_uavs"] * ran["n_tasks"])
    order = sized.drop_duplicates(["instance", "model"]).sort_values(["pairs", "instance", "model"], kind="stable")
    lines = _proving_by_size(sized, tables) + lines
    heuristic_lines = []
    for _, first in order.iterrows():
        cell = sized[(sized["instance"] == first["instance"]) & (sized["model"] == first["model"])]
        instance = tables.instances.get(str(first["instance"]))
        objective = _objective(tables, str(first["instance"]))
        published = _published_best(instance.generator) if instance is not None else math.nan
        exact = cell[cell["kind"] == "exact"]
        engines = "; ".join(f"{r['solver']} {r['status']} {_fmt(r['seconds'], '.1f')}" for _, r in exact.iterrows())
        optimum, known = float(first["optimum"]), float(first["best_known"])
        lines.append(f"| {first['instance']} | {first['model']} | {first['n_uavs']} x {first['n_tasks']} | "
                     f"{objective} | "
                     f"{engines or '-'} | {_fmt(optimum, '.10g')} | {_fmt(known, '.10g')} | "
                     f"{_fmt(float(first['lower_bound']), '.10g')} | {_fmt(published, '.10g')} |")
        target = optimum if math.isfinite(optimum) else known
        for solver, runs in cell[cell["kind"] == "heuristic"].groupby("solver", sort=True):
            spec = registered(str(solver))
            counted = "uncounted" if spec is not None and spec.accounting.startswith("uncounted") else "counted"
            feasible = runs[runs["feasible"].astype("boolean").fillna(False).to_numpy(bool)]
            costs = feasible["cost"].astype(float)
            to_target = (pd.Series([tidy_gap(relative_gap(c, target, sense)) for c in costs])
                         if math.isfinite(target) else pd.Series([]))
            at_most = feasible["gap_at_most"].astype(float)
            heuristic_lines.append(
                f"| {first['instance']} | {first['model']} | {solver} ({counted}) | {len(runs)} | {len(feasible)} | "
                f"{_median(costs, '.10g')} | {_median(to_target, '.3%')} | {_median(at_most, '.3%')} | "
                f"{_median(runs['seconds'].astype(float), '.3f')} |")
    lines += ["", "Heuristics per instance x model, against the proven optimum, else the best known:", "",
              "| instance | model | solver | runs | feasible | median cost | median gap | "
              "median gap at most (vs bound) | median s |", "|---|---|---|---|---|---|---|---|---|"]
    uncounted = sorted(str(solver) for solver in set(sized.loc[sized["kind"] == "heuristic", "solver"])
                       if (spec := registered(str(solver))) is not None and spec.accounting.startswith("uncounted"))
    closing = ["", "Counted solvers spend the evaluation budget the harness counts; an *uncounted* one"
               + (f" ({', '.join(uncounted)})" if uncounted else "") + " evaluates inside compiled code and runs for a "
               "wall time instead (its `seconds` parameter), so it is compared at wall time, not at evaluations (its "
               "median s beside the others').", ""]
    if sense < 0:
        everything = [name for name, cell in sized.groupby("instance", sort=True)
                      if cell["proven"].any() and not (cell["kind"] == "exact").loc[cell["proven"]].any()]
        closing += [("Tours that collect every prize are optimal whoever found them (the sum of the prizes bounds "
                     "every solution): the harness's own certificate, which proves "
                     + (", ".join(everything) if everything else "no instance here")
                     + " where no engine closed it in its time limit (its *proven by* lists the solvers whose tours "
                     "collected everything)."), ""]
    return lines + heuristic_lines + closing


# the tables a family's section adds beyond the shared ones
FAMILY_TABLES = {"gap": frontier_lines, "routing": routing_lines, "routing-prize": routing_lines}


def family_lines(tables: Tables, files: dict[str, list[str]]) -> list[str]:
    """One section per problem family other than the default (lap) that the sweep ran, in the
    registry's order; each opens with its family's summary."""
    results, summary = tables.results, tables.summary
    out: list[str] = []
    for family in [f for f in family_names() if f != DEFAULT_FAMILY]:
        spec = get_family(family)
        ran = results[(results["problem"] == family) & (results["status"] != "skipped")]
        if ran.empty:
            continue
        sizes = summary[["instance", "n_uavs", "n_tasks"]].drop_duplicates("instance")
        ran = ran.merge(sizes, on="instance", how="left")
        cells = ran[["instance", "model"]].drop_duplicates()
        proven = int(np.isfinite(ran.drop_duplicates(["instance", "model"])["optimum"].astype(float)).sum())
        out += [f"## Problem family: {family}", "", spec.summary, "",
                f"{proven} of {len(cells)} instance x models have a proven optimum"
                + ("." if proven == len(cells) else "; the others are reported with their best known cost and "
                   f"{spec.bound_words}, and are never called optimal."), ""]
        out += _evidence_rows(ran, spec.bound_words, spec.sense)
        out += _published_rows(tables.published, set(ran["instance"]))
        if family in FAMILY_TABLES:
            out += FAMILY_TABLES[family](tables, ran)
        out += [f"Heuristics on {family} (cost: {spec.cost_words}; "
                "success = within 1e-9 of a proven optimum; every row from summary.csv):", ""]
        out += _heuristic_rows(summary[summary["problem"] == family], results[results["problem"] == family], tables)
        if spec.may_find_nothing:
            out += ["A run with *no feasible found* met the constraints nowhere in its budget: it counts as "
                    "unsuccessful, has no gap (`feasible` is False in results.csv), and is an outcome, not a failure "
                    "of the run.", ""]
        skipped = results[(results["problem"] == family) & (results["status"] == "skipped")]
        not_run = sorted(set(skipped.loc[skipped["message"].str.contains("does not solve"), "solver"]))
        if not_run:
            out += [f"Not run on {family} because they do not solve it (each listed in results.csv as `skipped`): "
                    + ", ".join(not_run) + ".", ""]
        panel = tables.families.get(family, {}).get("ecdf")
        if panel is not None and panel.curves:
            out += [anytime_report._ecdf_sentence(panel), ""]
            out += [f"![ECDF {family}]({p})" for p in files.get(f"ecdf_{family}", [])] + [""]
        out += anytime_report.rank_lines(tables, files, family=family)
    return out
