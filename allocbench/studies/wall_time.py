"""The wall-time study of routing's uncounted reference: PyVRP run at a ladder of wall times on every
routing instance, each run scored by the harness, so that the report can say at what wall time PyVRP
reaches the proven optimum (else the best known) and compare it with the counted heuristics at their
own median wall time. PyVRP evaluates inside compiled code, so no evaluation count can compare it; a
run at each rung of the ladder is the harness's own measurement of its time to target (the solver's
internal trajectory is never read)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from allocbench.core.measures import reaches, relative_gap, tidy_gap
from allocbench.instances.instance_file import Instance
from allocbench.report.markdown import csv_safe
from allocbench.studies.study import Study

REFERENCE = "pyvrp"
# beside the default pyvrp (1 s); 0.03 s is about the shortest median run of a counted heuristic on the
# committed instances (the one-evaluation greedy aside), so most have a rung that took them no longer
LADDER = ("pyvrp[seconds=0.03]", "pyvrp[seconds=0.1]", "pyvrp[seconds=0.3]")
COLUMNS = ["instance", "model", "objective", "target", "target_is", "solver", "kind", "seconds_limit", "runs",
           "reached", "median_gap", "median_s"]


def _spec(label: str) -> tuple[Any, dict[str, Any]]:
    """A solver label's registered spec (None for an unknown name) and its parameters."""
    from allocbench.solvers import registered
    from allocbench.solvers.params import split_label
    name, params = split_label(label)
    return registered(name), params


def _seconds_limit(label: str) -> float:
    spec, params = _spec(label)
    default = spec.params.get("seconds", math.nan) if spec is not None else math.nan
    return float(params.get("seconds", default))


def _uncounted(label: str) -> bool:
    spec, _ = _spec(label)
    return spec is not None and spec.accounting.startswith("uncounted")


def analyse(instances: dict[str, Instance], results: pd.DataFrame, summary: pd.DataFrame,
            matrices: dict[tuple[str, str], np.ndarray]) -> pd.DataFrame:
    """Per routing instance x model and heuristic: runs, the share that reached the target (the proven
    optimum, else the best known), the median gap to it and the median wall time (computing only)."""
    from allocbench.analysis.metrics import sense_of
    ran = results[results["problem"].astype(str).str.startswith("routing") & (results["kind"] == "heuristic")
                  & (results["status"] != "skipped")]
    if ran.empty or not (ran["solver"].astype(str).str.split("[").str[0] == REFERENCE).any():
        return pd.DataFrame(columns=COLUMNS)
    rows = []
    for (instance, model), cell in ran.groupby(["instance", "model"], sort=True):
        sense = sense_of(str(cell["problem"].iloc[0]))
        optimum = float(cell["optimum"].astype(float).iloc[0])
        target = optimum if math.isfinite(optimum) else float(cell["best_known"].astype(float).iloc[0])
        doc = instances.get(str(instance))
        objective = str(doc.extra.get("objective", "total")) if doc is not None else "-"
        for solver, runs in cell.groupby("solver", sort=True):
            feasible = runs[runs["feasible"].astype("boolean").fillna(False).to_numpy(bool)]
            costs = feasible["cost"].astype(float)
            gaps = [tidy_gap(relative_gap(c, target, sense)) for c in costs]
            uncounted = _uncounted(str(solver))
            rows.append(dict(instance=instance, model=model, objective=objective,
                             target=target, target_is="proven optimum" if math.isfinite(optimum) else "best known",
                             solver=solver, kind="uncounted" if uncounted else "counted",
                             seconds_limit=_seconds_limit(str(solver)) if uncounted else math.nan, runs=len(runs),
                             reached=sum(reaches(c, target, sense) for c in costs),
                             median_gap=float(np.median(gaps)) if gaps else math.nan,
                             median_s=float(runs["seconds"].astype(float).median())))
    return pd.DataFrame(rows, columns=COLUMNS)


def _fmt(value: float, spec: str) -> str:
    return "-" if not math.isfinite(value) else format(value, spec)


def wall_time_lines(table: pd.DataFrame) -> list[str]:
    """The study's report section: PyVRP's ladder per routing instance x model, beside the counted
    heuristics' median gap and time, and what it shows, each sentence computed from the table."""
    if table.empty:
        return []
    uncounted = table[table["kind"] == "uncounted"].sort_values(["seconds_limit", "solver"], kind="stable")
    reference = uncounted[uncounted["solver"].astype(str).str.split("[").str[0] == REFERENCE]
    limits = sorted(set(reference["seconds_limit"].astype(float)))
    cells = table[["instance", "model"]].drop_duplicates()
    lines = ["## PyVRP against wall time (routing)", "",
             "PyVRP evaluates inside compiled code, so it is compared at wall time: it ran at "
             + ", ".join(f"{limit:g} s" for limit in limits) + " of wall time on every routing instance x model "
             "(each run scored by the harness; its own trajectory is never read). *Reached* counts the runs that "
             "reached the target (the proven optimum, else the best known, which PyVRP's own runs may have set); the "
             "counted heuristics' rows give their median wall time at the run's evaluation budget, for comparison "
             "at equal time; the other uncounted solvers run for their own `seconds`.", ""]
    for limit in limits:
        at = reference[reference["seconds_limit"] == limit]
        every = int((at["reached"] == at["runs"]).sum())
        some = int((at["reached"] > 0).sum())
        lines.append(f"- At {limit:g} s PyVRP reached the target in every run on {every} of {len(at)} instance x "
                     f"models, and in at least one run on {some}.")
    counted = table[table["kind"] == "counted"]
    for solver, rows in counted.groupby("solver", sort=True):
        every = int((rows["reached"] == rows["runs"]).sum())
        lines.append(f"- {solver} (counted), median wall time {_fmt(float(rows['median_s'].median()), '.3f')} s per "
                     f"run over its cells: target reached in every run on {every} of {len(rows)}.")
    lines += _no_more_time_lines(counted, reference)
    lines += ["", "| instance | model | objective | target | solver | runs | reached | median gap | median s |",
              "|---|---|---|---|---|---|---|---|---|"]
    order = {label: k for k, label in enumerate(
        [*uncounted.drop_duplicates("solver")["solver"], *sorted(set(counted["solver"]))])}
    for _, cell in cells.iterrows():
        rows = table[(table["instance"] == cell["instance"]) & (table["model"] == cell["model"])]
        rows = rows.assign(_order=rows["solver"].map(order)).sort_values("_order", kind="stable")
        for _, row in rows.iterrows():
            lines.append(f"| {row['instance']} | {row['model']} | {row['objective']} | "
                         f"{_fmt(float(row['target']), '.10g')} ({row['target_is']}) | {row['solver']} "
                         f"({row['kind']}) | {row['runs']} | {row['reached']} | "
                         f"{_fmt(float(row['median_gap']), '.3%')} | {_fmt(float(row['median_s']), '.3f')} |")
    return lines + [""]


def _no_more_time(counted: pd.DataFrame, reference: pd.DataFrame) -> pd.DataFrame:
    """Per counted row, PyVRP's rung on the same instance x model whose median run took no longer than
    the counted heuristic's median (the longest such; none when every rung took longer): its label
    and the share of its runs that reached the target, beside the heuristic's own share."""
    rows = []
    for _, row in counted.iterrows():
        same = reference[(reference["instance"] == row["instance"]) & (reference["model"] == row["model"])
                         & (reference["median_s"].astype(float) <= float(row["median_s"]))]
        rung = same.sort_values("median_s", kind="stable").iloc[-1] if not same.empty else None
        rows.append(dict(solver=row["solver"], instance=row["instance"], model=row["model"],
                         share=row["reached"] / row["runs"] if row["runs"] else math.nan,
                         rung=None if rung is None else rung["solver"],
                         rung_share=math.nan if rung is None else rung["reached"] / rung["runs"]))
    return pd.DataFrame(rows, columns=["solver", "instance", "model", "share", "rung", "rung_share"])


def _no_more_time_lines(counted: pd.DataFrame, reference: pd.DataFrame) -> list[str]:
    """The comparison at no more wall time, counted from :func:`_no_more_time` (shares of runs, no test)."""
    table = _no_more_time(counted, reference)
    if table.empty:
        return []
    lines = ["- At no more wall time: each counted heuristic beside PyVRP's longest rung whose median run took no "
             "longer than the heuristic's own on the same instance x model, by the share of runs that reached the "
             "target (shares, not a test):"]
    for solver, rows in table.groupby("solver", sort=True):
        paired = rows[rows["rung"].notna()]
        ahead = int((paired["share"] > paired["rung_share"]).sum())
        behind = int((paired["share"] < paired["rung_share"]).sum())
        rungs = sorted({_seconds_limit(str(label)) for label in paired["rung"]})
        used = f" (rungs {', '.join(f'{limit:g} s' for limit in rungs)})" if rungs else ""
        lines.append(f"  - {solver}: a larger share on {ahead}, PyVRP's on {behind}, the same on "
                     f"{len(paired) - ahead - behind}{used}; no rung that short on {len(rows) - len(paired)}.")
    return lines


def section(context: Any) -> list[str]:
    """The wall-time study's section of the report."""
    return wall_time_lines(context.tables.studies["wall-time"])


def write_files(table: pd.DataFrame, out_dir: Path) -> list[str]:
    """wall_time.csv: the study's table (nothing when no routing instance ran PyVRP)."""
    if table.empty:
        return []
    csv_safe(table).to_csv(out_dir / "wall_time.csv", index=False)
    return ["wall_time.csv"]


def _note(solvers: Sequence[str], cells: int) -> str:
    return (f"also running PyVRP at a ladder of wall times ({', '.join(solvers)}) on the {cells} routing instance x "
            "models, beside its default")


def _covers(instance: Instance) -> bool:
    return instance.problem == "routing"


STUDY = Study(name="wall-time", analyse=analyse, sections=(section,), write_files=write_files,
              extra_solvers=LADDER,
              adds_extra=lambda config, solvers: (not config.solvers and config.suite == "wall-time"
                                                  and REFERENCE in solvers),
              covers=_covers, extra_note=_note,
              extra_accounting="PyVRP at a shorter wall time (the wall-time study), on routing instances only; ")
