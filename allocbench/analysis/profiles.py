"""Anytime performance from the harness's counted histories: target hitting times, ECDFs over gap
targets, ERT with bootstrap intervals, log-gap convergence bands, performance profiles and the
Friedman test across instances (computing only; figures are drawn by :mod:`allocbench.report.plots`).

A run's history is the harness's record of every best-so-far improvement as (evaluations, cost,
seconds), so each of these is read from runs already made; nothing is rerun.

References
----------
.. [1] N. Hansen, A. Auger, D. Brockhoff, T. Tusar, "Anytime performance assessment in blackbox
   optimization benchmarking", IEEE TEVC 26(6) (2022), 1293-1305 (ECDF over targets, ERT).
.. [2] E. D. Dolan and J. J. More, "Benchmarking optimization software with performance profiles",
   Math. Program. 91 (2002), 201-213.
.. [3] J. Demsar, "Statistical comparisons of classifiers over multiple data sets", JMLR 7 (2006),
   1-30 (Friedman test, Nemenyi post-hoc test, critical-difference diagram).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from allocbench.analysis.bootstrap import cell_rng, ert_interval
from allocbench.analysis.metrics import SUCCESS_RTOL, family_prefix, sense_of, senses
from allocbench.core.family import entries, get_family
from allocbench.instances.instance_file import Instance

#: relative-gap targets, log-spaced from 1e-1 to 1e-8, then "optimal" (the success tolerance)
GAP_TARGETS: tuple[float, ...] = tuple(10.0 ** -k for k in range(1, 9)) + (SUCCESS_RTOL,)
OPTIMAL_LABEL = "optimal"
#: the targets of the ERT-against-n figure
ERT_TARGETS: tuple[float, ...] = (1e-1, 1e-3, SUCCESS_RTOL)
#: where a zero gap is drawn on a log axis (below every target, labelled "optimal")
GAP_FLOOR = 1e-10

Histories = dict[tuple[str, str, str, int], list[list[float]]]

HIT_COLUMNS = ["source", "n_uavs", "instance", "model", "solver", "repetition", "target", "reached", "evals",
               "seconds", "nfe", "run_seconds", "dimension"]


def target_label(target: float) -> str:
    return OPTIMAL_LABEL if target == SUCCESS_RTOL else f"{target:.0e}"


def source_of(inst: Instance | None) -> str:
    """Where an instance comes from, prefixed by its problem family unless lap (and its objective,
    where it names one): a generated or converted one's layout (and a published type); "paper" for
    one with published figures; else "given"."""
    if inst is None:
        return "given"
    prefix = family_prefix(inst)  # problem families and objectives are never pooled
    if inst.generator:
        kind = inst.generator.get("type")  # a published collection's type (A-E): types are never pooled
        return prefix + (inst.layout or "generated") + (f" type {str(kind).upper()}" if kind else "")
    return prefix + ("paper" if inst.paper_references else "given")


def hitting_times(results: pd.DataFrame, histories: Histories, instances: dict[str, Instance],
                  targets: tuple[float, ...] = GAP_TARGETS) -> pd.DataFrame:
    """One row per heuristic run x target: whether and when (evaluations, seconds) the run's best so far
    first came within ``target`` (relative) of the proven optimum. A failed run, or one that never got
    there, has ``reached`` False and keeps its whole spend in ``nfe`` and ``run_seconds``."""
    ran = results[(results["kind"] == "heuristic") & (results["status"] != "skipped")
                  & np.isfinite(results["optimum"].astype(float))].reset_index(drop=True)
    if ran.empty:
        return pd.DataFrame(columns=HIT_COLUMNS)
    t = np.asarray(targets, dtype=float)
    points = [_points(histories.get((r.instance, r.model, r.solver, int(r.repetition))))
              if not r.failed else np.empty((0, 3)) for r in ran.itertuples(index=False)]
    lengths = np.array([len(p) for p in points])
    evals = np.full((len(ran), t.size), np.inf)
    seconds = np.full((len(ran), t.size), np.inf)
    has = lengths > 0
    if has.any():
        stacked = np.concatenate([p for p in points if len(p)])
        optimum = np.repeat(ran["optimum"].to_numpy(float)[has], lengths[has])
        sense = np.repeat(senses(ran)[has], lengths[has])  # -1 where the cost is maximised
        hit = (sense * stacked[:, 1])[:, None] <= (sense * optimum)[:, None] + t[None, :] * np.abs(optimum)[:, None]
        starts = np.concatenate([[0], np.cumsum(lengths[has])[:-1]])
        # histories are in evaluation order, so the least evaluation count of a hit is the first hit
        evals[has] = np.minimum.reduceat(np.where(hit, stacked[:, [0]], np.inf), starts, axis=0)
        seconds[has] = np.minimum.reduceat(np.where(hit, stacked[:, [2]], np.inf), starts, axis=0)
    source = ran["instance"].map(lambda name: source_of(instances.get(str(name))))
    n_uavs = ran["instance"].map(lambda name: instances[str(name)].n_uavs if str(name) in instances else -1)
    dimension = ran["instance"].map(lambda name: _dimension(instances.get(str(name))))
    nfe = pd.to_numeric(ran["nfe"], errors="coerce").fillna(0.0).to_numpy(float)
    k = t.size
    return pd.DataFrame(dict(
        source=np.repeat(source.to_numpy(object), k), n_uavs=np.repeat(n_uavs.to_numpy(int), k),
        instance=np.repeat(ran["instance"].to_numpy(object), k), model=np.repeat(ran["model"].to_numpy(object), k),
        solver=np.repeat(ran["solver"].to_numpy(object), k), repetition=np.repeat(ran["repetition"].to_numpy(int), k),
        target=np.tile(t, len(ran)), reached=np.isfinite(evals).ravel(), evals=evals.ravel(),
        seconds=seconds.ravel(), nfe=np.repeat(nfe, k),
        run_seconds=np.repeat(pd.to_numeric(ran["seconds"], errors="coerce").to_numpy(float), k),
        dimension=np.repeat(dimension.to_numpy(int), k)))[HIT_COLUMNS]


def _dimension(inst: Instance | None) -> int:
    """Entries of an assignment (gap: one per task; otherwise one per UAV): cocopp's dimension."""
    if inst is None:
        return 1
    return max(1, entries(get_family(inst.problem), inst.n_uavs, inst.n_tasks))


def _points(history: list[list[float]] | None) -> np.ndarray:
    """A history as a k x 3 array (evaluations, best cost, seconds; seconds NaN where not recorded)."""
    rows = [(p[0], p[1], p[2] if len(p) > 2 else math.nan) for p in history or [] if len(p) >= 2]
    return np.array(rows, dtype=float).reshape(-1, 3)


def complete_solvers(hits: pd.DataFrame) -> tuple[list[str], list[str]]:
    """Solvers that ran on every instance x model of ``hits`` (compared), and the others (left out)."""
    cells = hits.groupby("solver")[["instance", "model"]].apply(lambda g: len(g.drop_duplicates()))
    total = len(hits[["instance", "model"]].drop_duplicates())
    return (sorted(str(s) for s in cells.index[cells == total]),
            sorted(str(s) for s in cells.index[cells < total]))


@dataclass(frozen=True)
class EcdfPanel:
    """The ECDF curves of one panel: per solver, evaluations and the fraction of (run, target) pairs
    reached by then; ``budget`` is the largest spend of the solver's runs (the curve ends there)."""

    title: str
    cells: int
    curves: dict[str, tuple[np.ndarray, np.ndarray]]
    budget: dict[str, float]
    left_out: list[str] = field(default_factory=list)
    per_dimension: bool = False   # evaluations divided by the dimension (sizes are mixed in the panel)
    per_run: dict[str, np.ndarray] = field(default_factory=dict)  # per solver: each run's share of targets reached


def _ecdf(group: pd.DataFrame, title: str) -> EcdfPanel:
    """One panel; where its problems have different sizes, evaluations are divided by the dimension
    (entries of an assignment), as cocopp divides by the dimension, so sizes share one axis."""
    solvers, left_out = complete_solvers(group)
    per_dimension = "dimension" in group and group["dimension"].nunique() > 1
    scale = group["dimension"].to_numpy(float) if per_dimension else np.ones(len(group))
    group = group.assign(evals=group["evals"].to_numpy(float) / scale, nfe=group["nfe"].to_numpy(float) / scale)
    floor = float(1.0 / scale.max()) if per_dimension else 1.0
    curves, budget = {}, {}
    for solver in solvers:
        mine = group[group["solver"] == solver]
        x = np.sort(mine.loc[mine["reached"], "evals"].to_numpy(float))
        x = np.maximum(x, floor)
        curves[solver] = (x, np.arange(1, x.size + 1) / len(mine))
        budget[solver] = float(mine["nfe"].max()) if len(mine) else math.nan
    per_run = {solver: group[group["solver"] == solver].groupby(["instance", "model", "repetition"])["reached"]
               .mean().to_numpy(float) for solver in solvers}
    return EcdfPanel(title=title, cells=len(group[["instance", "model"]].drop_duplicates()), curves=curves,
                     budget=budget, left_out=left_out, per_dimension=per_dimension, per_run=per_run)


def share_interval(panel: EcdfPanel, solver: str) -> tuple[float, float]:
    """Bootstrap 95% interval of a solver's final share of (run, target) pairs, resampling its runs
    (the targets of one run are not independent)."""
    from allocbench.analysis.bootstrap import mean_interval
    shares = panel.per_run.get(solver, np.empty(0))
    if shares.size < 2:
        return math.nan, math.nan
    return mean_interval(shares, cell_rng("ecdf", panel.title, solver))


def ecdf_panels(hits: pd.DataFrame) -> tuple[EcdfPanel | None, list[EcdfPanel]]:
    """The suite-wide ECDF and one panel per (source, n); a panel compares only solvers that ran on
    all its cells, and names the ones it leaves out."""
    if hits.empty:
        return None, []
    overall = _ecdf(hits, "all instances x models")
    panels = [_ecdf(group, f"{source}, n = {n}")
              for (source, n), group in hits.groupby(["source", "n_uavs"], sort=True)]
    return overall, panels


def ecdf_final(panel: EcdfPanel) -> dict[str, float]:
    """Fraction of (run, target) pairs each solver reached by the end of its budget."""
    return {s: float(y[-1]) if y.size else 0.0 for s, (_, y) in panel.curves.items()}


ERT_COLUMNS = ["source", "n_uavs", "solver", "target", "instances", "runs", "successes", "ert", "ci_low", "ci_high"]


def ert_by_size(hits: pd.DataFrame, targets: tuple[float, ...] = ERT_TARGETS) -> pd.DataFrame:
    """Aggregated ERT per source x n x solver x target over all runs of that size (COCO's ERT: all
    evaluations spent, to the target or to the end, per success), with a bootstrap 95% interval over
    the runs. No success gives ``inf``: shown as never reached, not dropped."""
    rows = []
    chosen = hits[hits["target"].isin(targets)]
    for (source, n, solver, target), group in chosen.groupby(["source", "n_uavs", "solver", "target"], sort=True):
        reached = group["reached"].to_numpy(bool)
        spent = np.where(reached, group["evals"].to_numpy(float), group["nfe"].to_numpy(float))
        wins = int(reached.sum())
        ert = float(spent.sum() / wins) if wins else math.inf
        low, high = ert_interval(reached, spent, cell_rng("ert", source, n, solver, target))
        rows.append(dict(source=source, n_uavs=int(n), solver=solver, target=target_label(float(target)),
                         instances=group["instance"].nunique(), runs=len(group), successes=wins, ert=ert,
                         ci_low=low, ci_high=high))
    return pd.DataFrame(rows, columns=ERT_COLUMNS)


@dataclass(frozen=True)
class Band:
    """Median and quartiles of the best-so-far gap over one solver's runs, on an evaluation grid."""

    evals: np.ndarray
    q25: np.ndarray
    median: np.ndarray
    q75: np.ndarray
    runs: int
    spend: float = math.inf   # the most evaluations any of the runs used: the curve ends there


def gap_bands(cell: pd.DataFrame, histories: Histories, points: int = 120) -> dict[str, Band]:
    """Per solver of one instance x model: the best-so-far relative gap at log-spaced evaluations from
    the first (1) to the largest spend. Before a run's first evaluation its gap is infinite, so every run
    counts at every point; a gap of 0 (optimal) is drawn at :data:`GAP_FLOOR`."""
    bands = {}
    spent = cell["nfe"].to_numpy(float)
    spend = float(np.nanmax(spent)) if np.isfinite(spent).any() else 1.0  # no run counted anything: one point
    grid = np.unique(np.round(np.geomspace(1.0, max(spend, 1.0), points)))
    for solver, runs in cell.groupby("solver", sort=True):
        rows = []
        for run in runs.itertuples(index=False):
            h = _points(histories.get((run.instance, run.model, run.solver, int(run.repetition))))
            optimum, sense = float(run.optimum), sense_of(getattr(run, "problem", ""))
            curve = np.full(grid.size, np.inf)
            feasible = getattr(run, "feasible", True)  # an infeasible run's penalised values are no gap
            if len(h) and not run.failed and feasible is not pd.NA and bool(feasible):
                idx = np.searchsorted(h[:, 0], grid, side="right") - 1
                gaps = (sense * (h[:, 1] - optimum) / abs(optimum) if optimum
                        else np.where(h[:, 1] == 0, 0.0, np.inf))
                curve = np.where(idx >= 0, gaps[np.maximum(idx, 0)], np.inf)
            rows.append(np.maximum(curve, GAP_FLOOR))
        data = np.array(rows)
        q25, median, q75 = np.quantile(data, [0.25, 0.5, 0.75], axis=0, method="inverted_cdf")
        spent = pd.to_numeric(runs["nfe"], errors="coerce").max()
        bands[str(solver)] = Band(evals=grid, q25=q25, median=median, q75=q75, runs=len(rows),
                                  spend=float(spent) if np.isfinite(spent) else math.inf)
    return bands


PROFILE_COLUMNS = ["instance", "model", "solver", "measure", "value", "ratio"]


def performance_ratios(results: pd.DataFrame, hits: pd.DataFrame) -> pd.DataFrame:
    """Dolan-More ratios per instance x model x heuristic, for two measures:

    * ``final cost``: the mean final cost over the runs, over the best such mean of any solver
      (= (1 + mean gap) / (1 + least mean gap)); for a maximised cost (routing's prize) the best mean
      over the solver's, so a ratio is >= 1 either way; a failed run makes it infinite, and a ratio
      within the success tolerance (1e-9) of 1 is a tie, 1;
    * ``time to optimum``: the expected wall time to the optimum (ERT in seconds: all time spent, to
      the optimum or to the end, per success), over the least; infinite without a success.

    Only solvers that ran on every instance x model take part.
    """
    heur = results[(results["kind"] == "heuristic") & (results["status"] != "skipped")
                   & np.isfinite(results["optimum"].astype(float))]
    if heur.empty or hits.empty:
        return pd.DataFrame(columns=PROFILE_COLUMNS)
    solvers, _ = complete_solvers(hits)
    heur = heur[heur["solver"].isin(solvers)]
    optimal = hits[(hits["target"] == SUCCESS_RTOL) & hits["solver"].isin(solvers)]
    rows = []
    for (name, model), cell in heur.groupby(["instance", "model"], sort=True):
        sense = sense_of(cell["problem"].iloc[0]) if "problem" in cell else 1.0
        for solver, runs in cell.groupby("solver", sort=True):
            costs = np.where(runs["failed"].to_numpy(bool), sense * np.inf, runs["cost"].to_numpy(float))
            rows.append(dict(instance=name, model=model, solver=solver, measure="final cost",
                             value=float(np.mean(costs)), sense=sense))
        for solver, runs in optimal[(optimal["instance"] == name) & (optimal["model"] == model)].groupby("solver"):
            reached = runs["reached"].to_numpy(bool)
            spent = np.where(reached, runs["seconds"].to_numpy(float), runs["run_seconds"].to_numpy(float))
            rows.append(dict(instance=name, model=model, solver=solver, measure="time to optimum",
                             value=float(spent.sum() / reached.sum()) if reached.any() else math.inf, sense=1.0))
    frame = pd.DataFrame(rows)
    signed = frame["value"] * frame["sense"]  # the least is the best in either sense
    best = frame["sense"] * signed.groupby([frame["instance"], frame["model"], frame["measure"]]).transform("min")
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(frame["sense"] > 0, frame["value"] / best, best / frame["value"])
        ratio = np.where(np.isfinite(frame["value"]) & (ratio >= 0), ratio, np.inf)
        ratio = np.where(frame["value"] == best, 1.0, ratio)  # also 0/0 when two solvers tie at no time
    # costs equal but for rounding (two optimal assignments summed in another order) tie
    ratio = np.where((frame["measure"] == "final cost") & (ratio <= 1 + SUCCESS_RTOL), 1.0, ratio)
    frame["ratio"] = ratio
    return frame[PROFILE_COLUMNS]


def profile_curves(ratios: pd.DataFrame, measure: str) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """rho_s(tau): per solver, the sorted finite ratios and the share of instance x models within each."""
    mine = ratios[ratios["measure"] == measure]
    curves = {}
    for solver, group in mine.groupby("solver", sort=True):
        r = np.sort(group["ratio"].to_numpy(float))
        finite = r[np.isfinite(r)]
        curves[str(solver)] = (finite, np.arange(1, finite.size + 1) / r.size)
    return curves


@dataclass(frozen=True)
class RankTest:
    """Friedman's test over distinct problems on the mean final gap, with Nemenyi's post-hoc test."""

    solvers: list[str]
    blocks: int
    statistic: float
    p: float
    kendall_w: float
    mean_ranks: dict[str, float]
    nemenyi_p: pd.DataFrame        # solvers x solvers
    critical_difference: float
    left_out: list[str]
    blocking: str = ""             # how the blocks were formed, in words


# Studentized range q_{0.05}(k, inf) / sqrt(2), Demsar (2006) Table 5a, for the CD at alpha = 0.05
def _q_alpha(k: int, alpha: float = 0.05) -> float:
    from scipy.stats import studentized_range
    return float(studentized_range.ppf(1 - alpha, k, np.inf) / math.sqrt(2))


def distinct_blocks(table: pd.DataFrame, matrix_keys: dict[tuple[str, str], str] | None) -> tuple[pd.DataFrame, str]:
    """One block per distinct problem: cells (instance x model) whose data is identical are one
    problem (their rows averaged), and the models of one instance are one block (averaged), since
    the models of an instance are the same tasks measured differently, not independent problems."""
    cells = len(table)
    keys = [(matrix_keys or {}).get((str(i), str(m)), f"{i}\0{m}") for i, m in table.index]
    owner: dict[str, str] = {}
    for (instance, _), key in zip(table.index, keys):
        owner.setdefault(key, str(instance))
    merged = table.groupby(keys, sort=False).mean()
    distinct = len(merged)
    blocks = merged.groupby([owner[k] for k in merged.index], sort=True).mean()
    words = (f"one block per instance ({len(blocks)}): the mean gap over its distinct models; {cells} instance x "
             f"model cells, of which {cells - distinct} repeat the data of another and are merged with it")
    return blocks, words


def friedman(results: pd.DataFrame, hits: pd.DataFrame,
             matrix_keys: dict[tuple[str, str], str] | None = None) -> RankTest | None:
    """Friedman's test of the heuristics that ran on every instance x model, over distinct problems
    (:func:`distinct_blocks`), the measure being each solver's mean final gap (an infeasible or
    failed run counts as infinite, a gap within the success tolerance as 0, so that optima found by
    different assignments tie), with Nemenyi's all-pairs post-hoc test (scikit-posthocs) and the
    critical difference at alpha = 0.05. None when fewer than three solvers or two blocks are
    comparable."""
    from allocbench.analysis.metrics import flags
    if hits.empty:
        return None
    solvers, left_out = complete_solvers(hits)
    heur = results[(results["kind"] == "heuristic") & results["solver"].isin(solvers)
                   & (results["status"] != "skipped") & np.isfinite(results["optimum"].astype(float))]
    gap = heur["gap"].to_numpy(float, na_value=np.nan)
    gap = np.where(gap <= SUCCESS_RTOL, 0.0, gap)  # within the success tolerance is optimal: ties rank as ties
    feasible = flags(heur["feasible"]) if "feasible" in heur else np.ones(len(heur), bool)
    usable = feasible & ~flags(heur["failed"]) & np.isfinite(gap)
    gaps = heur.assign(gap=np.where(usable, gap, np.inf))
    table = gaps.pivot_table(index=["instance", "model"], columns="solver", values="gap", aggfunc="mean")
    table = table[solvers].dropna()
    if table.empty:
        return None
    table, blocking = distinct_blocks(table, matrix_keys)
    k, n = len(solvers), len(table)
    if k < 3 or n < 2:
        return None
    values = table.to_numpy(float)
    finite = np.where(np.isfinite(values), values, np.finfo(float).max)  # inf ranks last; ties stay ties
    ranks = pd.DataFrame(finite, columns=solvers).rank(axis=1)
    if np.all(ranks.to_numpy() == ranks.to_numpy()[:, :1]):  # every block a complete tie: no evidence
        statistic, p = 0.0, 1.0
    else:
        from scipy.stats import friedmanchisquare
        statistic, p = (float(v) for v in friedmanchisquare(*finite.T))
    import scikit_posthocs as sp
    nemenyi = sp.posthoc_nemenyi_friedman(pd.DataFrame(finite, columns=solvers))
    nemenyi = nemenyi.loc[solvers, solvers].fillna(1.0)
    cd = _q_alpha(k) * math.sqrt(k * (k + 1) / (6.0 * n))
    return RankTest(solvers=solvers, blocks=n, statistic=statistic, p=p,
                    kendall_w=statistic / (n * (k - 1)), mean_ranks={s: float(ranks[s].mean()) for s in solvers},
                    nemenyi_p=nemenyi, critical_difference=cd, left_out=left_out, blocking=blocking)


def rank_test_rows(test: RankTest | None) -> list[dict[str, object]]:
    """tests.csv rows: one ``friedman`` row and one ``nemenyi`` row per pair of solvers. Nemenyi's
    p-values are already adjusted for all pairs, so these rows have no Holm value."""
    if test is None:
        return []
    rows: list[dict[str, object]] = [dict(
        instance="(all)", model="(all)", solver=" ".join(test.solvers), reference="", test="friedman",
        statistic=test.statistic, p=test.p, p_holm=math.nan, effect=test.kendall_w, runs=test.blocks,
        reference_runs=len(test.solvers), method="asymptotic (chi-square)", measure="mean gap")]
    k, n = len(test.solvers), test.blocks
    scale = math.sqrt(k * (k + 1) / (6.0 * n))
    for i, a in enumerate(test.solvers):
        for b in test.solvers[i + 1:]:
            diff = test.mean_ranks[a] - test.mean_ranks[b]
            rows.append(dict(instance="(all)", model="(all)", solver=a, reference=b, test="nemenyi",
                             statistic=abs(diff) / scale, p=float(test.nemenyi_p.loc[a, b]), p_holm=math.nan,
                             effect=diff, runs=n, reference_runs=n, method="asymptotic (studentized range)",
                             measure="mean gap"))
    return rows
