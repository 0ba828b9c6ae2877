"""Metrics: per-run optimum, gap, feasibility and success; per-cell summaries (Wilson intervals, ERT);
cross-checks; failures, accounting and the suite tables (the published figures' tables are
:mod:`allocbench.analysis.published`)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from allocbench.analysis.bootstrap import cell_rng, ert_interval, mean_interval, median_interval
from allocbench.analysis.columns import RESULT_FIELDS, SUMMARY_FIELDS
from allocbench.core.family import DEFAULT_FAMILY, Family, get_family
from allocbench.core.measures import (  # noqa: F401
    AGREE_RTOL,
    NO_FEASIBLE,
    SUCCESS_RTOL,
    WILSON_Z,
    reaches,
    relative_gap,
    tidy_gap,
    wilson_interval,
)
from allocbench.instances.instance_file import Instance


@dataclass
class Tables:
    """Everything a report shows, computed beforehand by :mod:`allocbench.analysis.metrics`."""

    results: pd.DataFrame
    summary: pd.DataFrame
    problems: list[str]
    proven: pd.DataFrame
    suite: pd.DataFrame
    histories: dict[tuple[str, str, str, int], list[list[float]]] = field(default_factory=dict)
    errors: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    failures: pd.DataFrame = field(default_factory=pd.DataFrame)
    accounting: pd.DataFrame = field(default_factory=pd.DataFrame)
    equal_time: pd.DataFrame = field(default_factory=pd.DataFrame)    # the random suite at equal wall time
    tests: pd.DataFrame = field(default_factory=pd.DataFrame)         # every heuristic against the reference
    reference_solver: str = "paper-de"
    hits: pd.DataFrame = field(default_factory=pd.DataFrame)          # per run x gap target: when reached
    ert: pd.DataFrame = field(default_factory=pd.DataFrame)           # ERT by source x n, bootstrap CIs
    ratios: pd.DataFrame = field(default_factory=pd.DataFrame)        # Dolan-More performance ratios
    ecdf: Any = None                                                  # (suite-wide panel, per source x n)
    rank_test: Any = None                                             # Friedman + Nemenyi, or None (lap)
    families: dict[str, dict[str, Any]] = field(default_factory=dict)  # gap, bottleneck: their own tests
    unproven: list[str] = field(default_factory=list)  # gap cells no engine proved: bounds only
    published: pd.DataFrame = field(default_factory=pd.DataFrame)  # gap, bottleneck: published optima
    instances: dict[str, Instance] = field(default_factory=dict)  # the sweep's instances, by name
    studies: dict[str, Any] = field(default_factory=dict)  # each study's own tables, by its name

    @property
    def failed_runs(self) -> int:
        return int(self.failures["runs"].sum()) if not self.failures.empty else 0

    @property
    def failure_lines(self) -> list[str]:
        """One line per failing solver x cell: how many runs failed and the first message."""
        return [f"{r['solver']} on {r['instance']} / {r['model']}: {r['runs']} of {r['of']} runs failed "
                f"({r['status']}): {r['message']}" for _, r in self.failures.iterrows()]


RESULT_COLUMNS = list(RESULT_FIELDS)
SUMMARY_COLUMNS = list(SUMMARY_FIELDS)


def is_failed(status: str, cost: float) -> bool:
    """A run failed when it produced no usable assignment: an error status or no finite cost, except
    an outcome that is not a fault: a heuristic that never met the constraints (``no_feasible``) and an
    engine stopped by its time limit with no valid incumbent (``time_limit``, no cost)."""
    from allocbench.api import FAILED_STATUSES
    return status in FAILED_STATUSES or (not math.isfinite(cost) and status not in (NO_FEASIBLE, "time_limit"))


def _of(record: dict[str, Any]) -> Family:
    """The family of a record (lap when it names none, as records written before families did)."""
    return get_family(record.get("problem") or DEFAULT_FAMILY)


def sense_of(problem: Any) -> float:
    """+1 for a family whose cost is minimised, -1 for one whose cost is maximised (routing's prize)."""
    return get_family(problem if isinstance(problem, str) and problem else DEFAULT_FAMILY).sense


def senses(frame: pd.DataFrame) -> np.ndarray:
    """The sense of each row of a results or summary frame, from its ``problem`` (+1 without one)."""
    if "problem" not in frame:
        return np.ones(len(frame))
    return frame["problem"].map(sense_of).to_numpy(float) if len(frame) else np.ones(0)


def optima(records: list[dict[str, Any]]) -> dict[tuple[str, str], float]:
    """Per (instance, model), the best proven cost (any solver; the least, or the largest for a
    maximised family): a verified certificate (lap, bottleneck), or for gap a cost at the certified
    bound, or an engine's zero-gap optimum, but for gap only when every exact engine that claims an
    optimum there agrees on it."""
    best: dict[tuple[str, str], float] = {}  # sense x cost: the least is the best
    claims: dict[tuple[str, str], list[float]] = {}
    senses_of: dict[tuple[str, str], float] = {}
    for r in records:
        key = (r["instance"], r["model"])
        sense = senses_of.setdefault(key, _of(r).sense)
        if _of(r).proof_by_agreement and r["kind"] == "exact" and r["status"] == "optimal":
            claims.setdefault(key, []).append(r["cost"])
        if r["proven"] and math.isfinite(r["cost"]):
            best[key] = min(best.get(key, math.inf), sense * r["cost"])
    for key, values in claims.items():
        lo, hi = min(values), max(values)
        if not (math.isfinite(hi) and math.isfinite(lo) and hi - lo <= AGREE_RTOL * max(1.0, abs(lo))):
            best.pop(key, None)  # the engines disagree: nothing is proven (cross_check says so)
    return {key: senses_of[key] * value for key, value in best.items()}


def bound_figures(records: list[dict[str, Any]]) -> dict[tuple[str, str], tuple[float, float]]:
    """Per (instance, model) of a bounded family (gap, routing): (best known feasible cost, the best
    bound: the largest lower bound, or for a maximised family the least upper bound)."""
    signed: dict[tuple[str, str], tuple[float, float, float]] = {}  # (sense, sense x known, sense x bound)
    for r in records:
        family = _of(r)
        if not family.bounded:
            continue
        key, sense = (r["instance"], r["model"]), family.sense
        _, known, bound = signed.get(key, (sense, math.inf, -math.inf))
        cost = r["cost"] if math.isfinite(r["cost"]) and not is_failed(r["status"], r["cost"]) else math.nan
        given = r.get("lower_bound")
        given = float(given) if given is not None and math.isfinite(float(given)) else math.nan
        signed[key] = (sense, min(known, sense * cost) if math.isfinite(cost) else known,
                       max(bound, sense * given) if math.isfinite(given) else bound)
    return {key: (sense * known, sense * bound) for key, (sense, known, bound) in signed.items()}


def first_hit(history: Any, optimum: float, sense: float = 1.0) -> float:
    """Evaluations at which a history (evaluations, best value, ...) first came within the success
    tolerance of ``optimum`` on the primary objective (``sense`` -1: a maximised one); NaN if it
    never did."""
    if not math.isfinite(optimum):
        return math.nan
    for point in history or ():
        if len(point) >= 2 and reaches(float(point[1]), optimum, sense):
            return float(point[0])
    return math.nan


def typed(frame: pd.DataFrame, fields: dict[str, tuple[str, str]], ints: bool = True) -> pd.DataFrame:
    """Flags as nullable booleans (an unanswered flag stays empty) and, with ``ints`` (when writing or
    reading a CSV), integer columns as pandas' nullable integers, so that a CSV writes
    ``2584615852``, not ``2584615852.0``. In memory the integer columns stay floats (NaN: none)."""
    out = frame.copy()
    for name, (kind, _) in fields.items():
        if name not in out:
            continue
        if kind == "int" and ints:
            values = pd.to_numeric(out[name], errors="coerce")
            out[name] = values.where(np.isfinite(values.astype(float))).round().astype("Int64")
        elif kind == "flag":
            out[name] = out[name].astype("boolean")
    return out


def results_frame(records: list[dict[str, Any]], skipped: list[dict[str, Any]] | None = None) -> pd.DataFrame:
    """One row per run (and per skipped solver), with the design's results.csv columns first.

    A skipped row has no success, feasibility or gap; a run without a proven optimum has no
    success or gap (its ``gap_at_most`` is the figure to read); an infeasible run has no gap."""
    best = optima(records)
    bounds = bound_figures(records)
    rows = []
    for r in records + list(skipped or []):
        optimum = best.get((r["instance"], r["model"]), math.nan)
        known, lower = bounds.get((r["instance"], r["model"]), (math.nan, math.nan))
        cost = r.get("cost", math.nan)
        sense = _of(r).sense
        ran = r.get("status") not in ("skipped",)
        failed = ran and is_failed(r["status"], cost)
        feasible = ran and not failed and math.isfinite(cost) and r["status"] != NO_FEASIBLE
        gap = tidy_gap(relative_gap(cost, optimum, sense)) if feasible else math.nan
        # a cost better than the proven optimum (a negative gap past the tolerance) contradicts the proof:
        # never a success (the audit flags it), whatever the store says
        success = (None if not ran or not math.isfinite(optimum)
                   else bool(feasible and reaches(cost, optimum, sense)
                             and not (math.isfinite(gap) and gap < -SUCCESS_RTOL)))
        to_optimum = first_hit(r.get("history"), optimum, sense) if success else math.nan
        if success and not math.isfinite(to_optimum):
            to_optimum = float(r.get("nfe_to_best") or 0)  # a run without a history (an exact one)
        rows.append(dict(
            instance=r["instance"], model=r["model"], solver=r["solver"], seed=r.get("seed"),
            cost=cost, optimum=optimum, gap=gap, success=success,
            nfe=r.get("nfe"), nfe_to_best=r.get("nfe_to_best"), nfe_to_optimum=to_optimum, seconds=r.get("seconds"),
            status=r["status"], message=r.get("message", ""), kind=r["kind"], repetition=r.get("repetition", 0),
            proven=bool(r.get("proven", False)),
            assignment=" ".join("-" if j is None else str(j) for j in r.get("assignment", []) or []),
            failed=failed, feasible=feasible if ran else None,
            read_costs=bool(r.get("read_costs", False)), budget=r.get("budget"),
            run_key=r.get("run_key"), instance_hash=r.get("instance_hash"), code_id=r.get("code_id"),
            certificate_s=r.get("certificate_s"), problem=r.get("problem") or DEFAULT_FAMILY, total=r.get("total",
                                                                                                          math.nan),
            best_known=known if math.isfinite(known) else math.nan,
            lower_bound=lower if math.isfinite(lower) else math.nan,
            gap_at_most=(tidy_gap(relative_gap(cost, lower, sense))
                         if feasible and math.isfinite(lower) and lower > 0 else math.nan)))
    frame = typed(pd.DataFrame(rows, columns=RESULT_COLUMNS), RESULT_FIELDS, ints=False)
    return frame.sort_values(["instance", "model", "kind", "solver", "repetition"], kind="stable",
                             ignore_index=True)


def flags(column: pd.Series) -> np.ndarray:
    """A nullable flag column as a plain bool array (an empty flag reads False)."""
    return column.astype("boolean").fillna(False).to_numpy(bool)


def expected_running_time(success: np.ndarray, nfe: np.ndarray, nfe_to_optimum: np.ndarray) -> float:
    """COCO's ERT: evaluations summed over all runs (to the first hit of the target, or all spent)
    per success.

    Hansen et al., "COCO: performance assessment", arXiv:1605.03560, Section 3.
    """
    wins = int(success.sum())
    if wins == 0:
        return math.inf
    return float(np.where(success, nfe_to_optimum, nfe).sum() / wins)


def summary_frame(results: pd.DataFrame, instances: dict[str, Instance]) -> pd.DataFrame:
    """One row per instance x model x solver. A cell without a proven optimum has no success rate,
    gap or ERT (its ``gap_at_most_mean`` and ``feasible`` count say what is known); the gap
    statistics are over the feasible runs."""
    rows = []
    ran = results[results["status"] != "skipped"]
    for (name, model, solver), cell in ran.groupby(["instance", "model", "solver"], sort=True):
        success = flags(cell["success"])
        low, high = wilson_interval(int(success.sum()), len(cell))
        failed = flags(cell["failed"])
        feasible = flags(cell["feasible"])
        gaps = cell.loc[feasible, "gap"].to_numpy(float)
        gaps = gaps[np.isfinite(gaps)]
        kind = cell["kind"].iloc[0]
        inst = instances.get(str(name))
        rng = cell_rng(name, model, solver)
        mean_ci = mean_interval(gaps, rng) if len(gaps) > 1 else (math.nan, math.nan)
        median_ci = median_interval(gaps, rng) if len(gaps) > 1 else (math.nan, math.nan)
        nfe = cell["nfe"].to_numpy(float, na_value=np.nan)
        to_optimum = cell["nfe_to_optimum"].to_numpy(float, na_value=np.nan)
        spent = np.where(success, to_optimum, nfe)
        ert_ci = ert_interval(success, spent, rng) if kind == "heuristic" and len(cell) > 1 else (math.nan, math.nan)
        proven_optimum = bool(np.isfinite(cell["optimum"].astype(float)).all())
        at_most = cell.loc[feasible, "gap_at_most"].to_numpy(float)
        rows.append(dict(
            problem=cell["problem"].iloc[0], best_known=cell["best_known"].iloc[0],
            lower_bound=cell["lower_bound"].iloc[0],
            gap_at_most_mean=float(np.mean(at_most)) if len(at_most) and np.isfinite(at_most).all() else math.nan,
            instance=name, model=model, solver=solver, runs=len(cell),
            success_rate=success.mean() if proven_optimum else math.nan,
            success_ci_low=low if proven_optimum else math.nan, success_ci_high=high if proven_optimum else math.nan,
            failed=int(failed.sum()), feasible=int(feasible.sum()),
            gap_mean=float(np.mean(gaps)) if len(gaps) else math.nan,
            gap_median=float(np.median(gaps)) if len(gaps) else math.nan,
            gap_max=float(np.max(gaps)) if len(gaps) else math.nan,
            ert_nfe=(expected_running_time(success, nfe, to_optimum) if kind == "heuristic" and proven_optimum
                     else math.nan),
            seconds_mean=float(cell["seconds"].mean()), kind=kind, optimum=cell["optimum"].iloc[0],
            n_uavs=inst.n_uavs if inst else None, n_tasks=inst.n_tasks if inst else None,
            n_zones=inst.n_zones if inst else None, gap_mean_ci_low=mean_ci[0], gap_mean_ci_high=mean_ci[1],
            gap_median_ci_low=median_ci[0], gap_median_ci_high=median_ci[1],
            ert_ci_low=ert_ci[0] if proven_optimum else math.nan, ert_ci_high=ert_ci[1] if proven_optimum else math.nan,
            time_limited=int((cell["status"] == "time_limit").sum())))
    return typed(pd.DataFrame(rows, columns=SUMMARY_COLUMNS), SUMMARY_FIELDS, ints=False)


def cross_check(results: pd.DataFrame) -> list[str]:
    """Problems that void a proof: exact solvers disagreeing, or an optimum nobody could prove."""
    problems = []
    exact = results[(results["kind"] == "exact") & (results["status"] != "skipped")]
    for (name, model), cell in exact.groupby(["instance", "model"], sort=True):
        claimed = cell[cell["status"] == "optimal"]
        for _, row in claimed[~claimed["proven"]].iterrows():
            problems.append(f"{name} / {model}: {row['solver']} claims optimal cost {row['cost']:.10g} "
                            f"but its certificate failed ({row['message']})")
        finite = claimed[np.isfinite(claimed["cost"])]
        if len(finite) >= 2:
            lo, hi = finite["cost"].min(), finite["cost"].max()
            if hi - lo > AGREE_RTOL * max(1.0, abs(lo)):
                values = ", ".join(f"{s}={c:.12g}" for s, c in zip(finite["solver"], finite["cost"]))
                problems.append(f"{name} / {model}: exact solvers disagree on the optimum ({values})")
        if get_family(cell["problem"].iloc[0]).bounded:
            continue  # disagreeing claims are problems (above); no claim at all is bounds_only's
        if not cell["proven"].any():
            problems.append(f"{name} / {model}: no exact solver produced a proven optimum")
    return problems + below_optimum(results)


def below_optimum(results: pd.DataFrame) -> list[str]:
    """Runs whose checked cost is beyond the proven optimum of their cell (below it, or above a maximised
    one): a negative gap is never a success but a contradiction (a wrong proof, or a stored run that
    is not what it says)."""
    ran = results[np.isfinite(results["cost"].astype(float)) & np.isfinite(results["optimum"].astype(float))]
    cost, optimum, sense = ran["cost"].astype(float), ran["optimum"].astype(float), senses(ran)
    beyond = ran[sense * cost < sense * optimum - SUCCESS_RTOL * np.maximum(1.0, optimum.abs())]
    return [f"{r['instance']} / {r['model']}: a {r['solver']} run (seed {r['seed']}) has cost {r['cost']:.12g}, "
            f"{'above' if sense_of(r.get('problem', '')) < 0 else 'below'} the proven optimum {r['optimum']:.12g}: "
            "a proof or a stored run is wrong" for _, r in beyond.iterrows()]


def bounds_only(results: pd.DataFrame) -> list[str]:
    """Instance x models of a bounded family (gap) where no engine claimed an optimum (each stopped at the time limit or
    failed): expected beyond the engines' reach, reported with best known cost and bound, never
    called optimal, and not a failed cross-check."""
    lines = []
    bounded = results["problem"].map(lambda name: get_family(name).bounded).astype(bool)
    exact = results[(results["kind"] == "exact") & (results["status"] != "skipped") & bounded]
    for (name, model), cell in exact.groupby(["instance", "model"], sort=True):
        if np.isfinite(cell["optimum"].astype(float)).any() or (cell["status"] == "optimal").any():
            continue
        known, lower = cell["best_known"].iloc[0], cell["lower_bound"].iloc[0]
        lines.append(f"{name} / {model}: {cell['problem'].iloc[0]}: no engine proved the optimum within the time limit "
                     f"({', '.join(f'{s} {st}' for s, st in zip(cell['solver'], cell['status']))}); best known "
                     f"{known:.10g}, {get_family(cell['problem'].iloc[0]).bound_words} {lower:.10g} (gap at most "
                     f"{tidy_gap(relative_gap(known, lower, sense_of(cell['problem'].iloc[0]))):.3%}); "
                     "it is never called optimal")
    return lines


def proven_by(results: pd.DataFrame) -> pd.DataFrame:
    """Per instance x model: the proven optimum and which exact solvers proved it."""
    exact = results[results["kind"] == "exact"]
    rows = []
    for (name, model), cell in exact.groupby(["instance", "model"], sort=True):
        rows.append(dict(instance=name, model=model, optimum=cell["optimum"].iloc[0],
                         proven_by=", ".join(cell.loc[cell["proven"], "solver"]) or "none",
                         not_proven=", ".join(f"{s} ({st})" for s, st in
                                              zip(cell.loc[~cell["proven"], "solver"],
                                                  cell.loc[~cell["proven"], "status"])) or "-"))
    return pd.DataFrame(rows, columns=["instance", "model", "optimum", "proven_by", "not_proven"])


def optimal_assignment(results: pd.DataFrame, name: str, model: str) -> tuple[int | None, ...] | None:
    """A proven-optimal assignment of (instance, model) from the exact runs, or None."""
    cell = results[(results["instance"] == name) & (results["model"] == model) & results["proven"]
                   & (results["kind"] == "exact")]
    if cell.empty:
        return None
    return tuple(None if t == "-" else int(t) for t in cell.iloc[0]["assignment"].split())


def best_plan(results: pd.DataFrame, name: str, model: str) -> tuple[tuple[int | None, ...], str] | None:
    """The plan a map of (instance, model) draws, and what it is: a proven-optimal assignment, else the
    best feasible one any run found ("best known, by SOLVER"); None when no run found one."""
    proven = optimal_assignment(results, name, model)
    if proven is not None:
        return proven, "optimal"
    cell = results[(results["instance"] == name) & (results["model"] == model) & (results["status"] != "skipped")
                   & ~results["failed"].astype(bool)]
    cell = cell[np.isfinite(cell["cost"].astype(float)) & cell["assignment"].astype(str).str.strip().ne("")]
    if "feasible" in cell:
        cell = cell[cell["feasible"].fillna(True).astype(bool)]
    if cell.empty:
        return None
    sense = sense_of(str(cell["problem"].iloc[0])) if "problem" in cell else 1
    best = cell.loc[(sense * cell["cost"].astype(float)).idxmin()]
    plan = tuple(None if t == "-" else int(t) for t in str(best["assignment"]).split())
    return plan, f"best known, by {best['solver']}"


def failure_table(results: pd.DataFrame) -> pd.DataFrame:
    """Per solver x instance x model with a failed run: how many failed, of how many, and the first
    message (the most common status)."""
    columns = ["solver", "instance", "model", "runs", "of", "status", "message"]
    ran = results[results["status"] != "skipped"]
    rows = []
    for (solver, name, model), cell in ran.groupby(["solver", "instance", "model"], sort=True):
        failed = cell[cell["failed"]]
        if failed.empty:
            continue
        rows.append(dict(solver=solver, instance=name, model=model, runs=len(failed), of=len(cell),
                         status=failed["status"].mode().iloc[0], message=str(failed["message"].iloc[0])))
    return pd.DataFrame(rows, columns=columns)


def accounting_table(results: pd.DataFrame, prefixes: dict[str, str] | None = None) -> pd.DataFrame:
    """Per solver in the sweep: how its work is counted, and whether its runs read the matrix directly;
    ``prefixes`` adds words before a solver's accounting (a study's own runs say where they ran)."""
    from allocbench.solvers import registered
    rows = []
    for solver, cell in results[results["status"] != "skipped"].groupby("solver", sort=True):
        spec = registered(str(solver))  # never an import of a user's module
        read = bool(cell["read_costs"].any())
        accounting = spec.accounting if spec else ("user callable: every evaluate() is counted by the harness"
                                                   + ("; it read problem.costs directly, which is not counted"
                                                      if read else ""))
        accounting = (prefixes or {}).get(str(solver), "") + accounting
        rows.append(dict(solver=solver, kind=cell["kind"].iloc[0], accounting=accounting,
                         reads_costs=read, declared=bool(spec.reads_costs) if spec else False))
    return pd.DataFrame(rows, columns=["solver", "kind", "accounting", "reads_costs", "declared"])


def family_prefix(inst: Instance) -> str:
    """An instance's problem family (none for lap) and, where it names one, its objective (routing's
    total, makespan or prize): what a source starts with, so that neither is ever pooled."""
    objective = inst.extra.get("objective") if isinstance(inst.extra, dict) else None
    return get_family(inst.problem).prefix + (f"{objective} " if objective else "")


def _source(inst: Instance) -> str:
    """The generator layout, prefixed by the problem family unless lap and by the objective where the
    instance names one (they are never pooled)."""
    return f"{family_prefix(inst)}{inst.layout or '?'}"


SUITE_COLUMNS = ["source", "n_uavs", "model", "solver", "instances", "runs", "success_rate", "feasible", "gap_mean",
                 "gap_at_most_mean", "instance_gap_min", "instance_gap_median", "instance_gap_max", "gap_max",
                 "seconds_mean"]


def suite_by_size(summary: pd.DataFrame, instances: dict[str, Instance]) -> pd.DataFrame:
    """Heuristics over the generated instances, by source (problem family and generator layout),
    size and model (never pooled across sources), with the spread of the per-instance mean gaps
    beside the pooled mean. A group with a cell that has no proven optimum has no success rate or
    gap: its feasible runs and its mean *at most* gap (against the certified bound) are what is known."""
    source = {name: _source(inst) for name, inst in instances.items() if inst.generator}
    cell = summary[summary["instance"].isin(source) & (summary["kind"] == "heuristic")]
    if cell.empty:
        return pd.DataFrame(columns=SUITE_COLUMNS)
    feasible = cell["feasible"].astype(float)
    proven = np.isfinite(cell["optimum"].astype(float))
    weighted = cell.assign(source=cell["instance"].map(source), wins=cell["success_rate"].astype(float) * cell["runs"],
                           gap_sum=cell["gap_mean"].astype(float).fillna(0) * feasible, ran=feasible,
                           at_most_sum=cell["gap_at_most_mean"].astype(float) * feasible, unproven=~proven,
                           feasible=feasible)
    grouped = weighted.groupby(["source", "n_uavs", "model", "solver"], sort=True)
    out = grouped.agg(instances=("instance", "nunique"), runs=("runs", "sum"), wins=("wins", "sum"),
                      gap_sum=("gap_sum", "sum"), ran=("ran", "sum"), feasible=("feasible", "sum"),
                      at_most_sum=("at_most_sum", "sum"), unproven=("unproven", "sum"),
                      instance_gap_min=("gap_mean", "min"), instance_gap_median=("gap_mean", "median"),
                      instance_gap_max=("gap_mean", "max"), gap_max=("gap_max", "max"),
                      seconds_mean=("seconds_mean", "mean")).reset_index()
    some_unproven = out["unproven"] > 0
    out["success_rate"] = (out["wins"] / out["runs"]).where(~some_unproven)
    out["gap_mean"] = (out["gap_sum"] / out["ran"].where(out["ran"] > 0)).where(~some_unproven)
    out["gap_at_most_mean"] = (out["at_most_sum"] / out["feasible"].where(out["feasible"] > 0)).where(some_unproven)
    for column in ("instance_gap_min", "instance_gap_median", "instance_gap_max", "gap_max"):
        out[column] = out[column].where(~some_unproven)
    out["feasible"] = out["feasible"].astype(int)
    return out[SUITE_COLUMNS]


EQUAL_TIME_REFERENCE = "paper-de"


def equal_time_table(results: pd.DataFrame, histories: dict[tuple[str, str, str, int], list[list[float]]],
                     instances: dict[str, Instance]) -> pd.DataFrame:
    """The random suite at equal wall time: in each instance x model, every heuristic's best-so-far at
    the median wall time of ``paper-de``'s runs there, from the time-stamped histories, so that
    neither evaluation accounting alone decides a comparison."""
    source = {name: _source(inst) for name, inst in instances.items() if inst.generator}
    heuristic = results[results["instance"].isin(source) & (results["kind"] == "heuristic")
                        & (results["status"] != "skipped")]
    rows = []
    for (name, model), cell in heuristic.groupby(["instance", "model"], sort=True):
        reference = cell[cell["solver"] == EQUAL_TIME_REFERENCE]
        if reference.empty:
            continue
        budget_s = float(reference["seconds"].median())
        optimum, sense = float(cell["optimum"].iloc[0]), sense_of(cell["problem"].iloc[0])
        for _, run in cell.iterrows():
            history = histories.get((name, model, run["solver"], int(run["repetition"])), [])
            reached = [sense * point[1] for point in history if len(point) >= 3 and point[2] <= budget_s]
            cost = sense * min(reached) if reached else math.inf
            gap = relative_gap(cost, optimum, sense)
            rows.append(dict(source=source[name], n_uavs=instances[name].n_uavs, model=model, solver=run["solver"],
                             seconds=budget_s, gap=gap, success=reaches(cost, optimum, sense)))
    columns = ["source", "n_uavs", "model", "solver", "runs", "seconds_median", "success_rate", "gap_mean", "no_result"]
    if not rows:
        return pd.DataFrame(columns=columns)
    frame = pd.DataFrame(rows)
    frame["finite"] = np.isfinite(frame["gap"])
    out = frame.groupby(["source", "n_uavs", "model", "solver"], sort=True).agg(
        runs=("gap", "size"), seconds_median=("seconds", "median"), success_rate=("success", "mean"),
        gap_mean=("gap", lambda g: float(g[np.isfinite(g)].mean()) if np.isfinite(g).any() else math.nan),
        no_result=("finite", lambda f: int((~f).sum()))).reset_index()
    return out[columns]
