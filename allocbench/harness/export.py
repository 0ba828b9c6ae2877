"""Export a sweep's best-so-far traces: IOHprofiler's format (for IOHanalyzer and iohinspector) or a long CSV.

IOHprofiler (IOHexperimenter 0.3 layout): one folder per algorithm (solver, with its parameters),
one problem per instance x model (``function_id`` numbered in sorted order, ``dimension`` = entries
of an assignment), one run per repetition. Each problem has a JSON meta file beside a ``data_f*``
folder whose ``.dat`` file holds, run after run, the header ``evaluations raw_y cost`` and one row
per improvement of the best-so-far cost. ``raw_y`` is the relative gap to the proven optimum
(cost - optimum) / |optimum|, so IOHanalyzer's and iohinspector's fixed-target views (targets
1e-1, 1e-2, ...) need no lookup; where no optimum is proven it is the gap to the certified lower
bound (an *at most* gap), and without either the cost itself. The meta file says which
(``experiment_attributes``: ``optimum`` and ``lower_bound`` on the cost scale where known, ``raw_y_is``
0 = gap to the optimum, 1 = gap to the bound, 2 = cost), and each run's ``best.y`` is on the same
scale as ``raw_y``. The harness records every improvement, so a trace starts at evaluation 1; a
run whose first feasible cost came later starts with ``1 inf`` (nothing known yet). For a family
whose cost is maximised (routing's prize) a gap is (optimum - cost) / optimum, so ``raw_y`` is
minimised either way, and a raw cost (kind 2) is exported with ``maximization`` true and a first
row of ``-inf``. Only the runs of ``results.csv`` (the sweep's own, made by its code) are exported; an
interrupted sweep's results.csv is written from its store first (:func:`allocbench.harness.sweep.report_from_store`).
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import pandas as pd

from allocbench.harness.store import ResultStore

FORMATS = ("ioh", "csv")


class ExportError(ValueError):
    """The sweep cannot be exported (not an output folder, or a bad format)."""


def _slug(text: str) -> str:
    from allocbench.report.markdown import file_stem
    return file_stem(text)


def sweep_runs(out: str | Path) -> tuple[pd.DataFrame, dict[str, list[list[float]]]]:
    """The sweep's heuristic runs (from results.csv) and their traces (from the store), by run key."""
    folder = Path(out)
    if not folder.is_dir():
        raise ExportError(f"OUT: {out}: no such folder")
    results_path, store_path = folder / "results.csv", folder / "store.sqlite"
    if not store_path.is_file():
        raise ExportError(f"OUT: {out}: holds no store.sqlite (not an allocbench run output)")
    if not results_path.is_file():  # an interrupted sweep: its results.csv is written from the store first
        from allocbench.harness.sweep import NoSweepError, report_from_store
        try:
            report_from_store(folder, plots=False)
        except NoSweepError as exc:
            raise ExportError(str(exc)) from None
    from allocbench.report.results_file import ResultsFileError, read_results_csv
    try:
        results = read_results_csv(results_path, {"instance", "model", "solver", "kind", "status", "run_key",
                                                  "code_id", "repetition", "nfe", "nfe_to_best", "cost", "optimum"})
        if "lower_bound" in results:
            results["lower_bound"] = pd.to_numeric(results["lower_bound"], errors="coerce")
    except ResultsFileError as exc:
        raise ExportError(f"OUT: {exc}") from None
    results = results[(results["kind"] == "heuristic") & (results["status"] != "skipped")]
    wanted = dict(zip(results["run_key"], results["code_id"]))
    with ResultStore(store_path) as store:
        histories = {r["run_key"]: r["history"] or [] for r in store.records(wanted)}
    return results, histories


def export_csv(results: pd.DataFrame, histories: dict[str, list[list[float]]], to: Path) -> Path:
    """One row per improvement: instance, model, solver, run, evaluations, best_cost, best_gap (in the
    family's sense: (optimum - cost) / optimum for a maximised prize), seconds."""
    rows = []
    from allocbench.analysis.metrics import sense_of
    for _, run in results.iterrows():
        optimum, sense = float(run["optimum"]), sense_of(str(run.get("problem", "")))
        for point in histories.get(run["run_key"], []):
            cost = float(point[1])
            rows.append(dict(instance=run["instance"], model=run["model"], solver=run["solver"],
                             run=int(run["repetition"]), evaluations=int(point[0]), best_cost=cost,
                             best_gap=sense * (cost - optimum) / abs(optimum) if optimum and math.isfinite(optimum)
                             else math.nan, seconds=float(point[2]) if len(point) > 2 else math.nan))
    to.mkdir(parents=True, exist_ok=True)
    path = to / "traces.csv"
    from allocbench.report.markdown import csv_safe
    csv_safe(pd.DataFrame(rows, columns=["instance", "model", "solver", "run", "evaluations", "best_cost",
                                         "best_gap", "seconds"])).to_csv(path, index=False)
    return path


def export_ioh(results: pd.DataFrame, histories: dict[str, list[list[float]]], to: Path) -> list[Path]:
    """The IOHprofiler layout described in the module docstring; returns every file written (each
    problem's meta file and its data file)."""
    from allocbench import __version__
    problems = sorted({(str(i), str(m)) for i, m in zip(results["instance"], results["model"])})
    function_id = {problem: k + 1 for k, problem in enumerate(problems)}
    written = []
    for solver, by_solver in results.groupby("solver", sort=True):
        folder = to / _slug(str(solver))
        for (name, model), cell in by_solver.groupby(["instance", "model"], sort=True):
            fid = function_id[(str(name), str(model))]
            fname = re.sub(r"[^A-Za-z0-9_-]+", "_", f"{name}_{model}")
            dimension = int(cell["assignment"].astype(str).str.split().str.len().max())
            data_dir = folder / f"data_f{fid}_{fname}"
            data_dir.mkdir(parents=True, exist_ok=True)
            data_file = data_dir / f"IOHprofiler_f{fid}_DIM{dimension}.dat"
            optimum = float(cell["optimum"].iloc[0])
            bound = float(cell["lower_bound"].iloc[0]) if "lower_bound" in cell else math.nan
            reference, kind = ((optimum, 0) if math.isfinite(optimum) else
                               (bound, 1) if math.isfinite(bound) and bound > 0 else (math.nan, 2))
            sense = _sense(cell)
            lines, runs = [], []
            for _, run in cell.sort_values("repetition").iterrows():
                trace = [(int(p[0]), float(p[1])) for p in histories.get(run["run_key"], [])]
                if not trace or trace[0][0] != 1:
                    trace.insert(0, (1, sense * math.inf))
                lines.append("evaluations raw_y cost")
                lines += [f"{e} {_scaled(y, reference, kind, sense)!r} {y!r}" for e, y in trace]
                x = [-1 if t == "-" else int(t) for t in str(run["assignment"]).split()] if isinstance(
                    run["assignment"], str) else []
                runs.append({"instance": 1, "evals": int(run["nfe"]),
                             "best": {"evals": int(run["nfe_to_best"]),
                                      "y": _scaled(float(run["cost"]), reference, kind, sense), "x": x}})
            data_file.write_text("\n".join(lines) + "\n")
            meta = {"version": f"allocbench-{__version__}", "suite": "allocbench", "function_id": fid,
                    "function_name": fname, "maximization": bool(kind == 2 and sense < 0),
                    "algorithm": {"name": str(solver), "info": f"allocbench solver {solver}"},
                    # only the known references (a missing one reads as null, not as text)
                    "experiment_attributes": [{"raw_y_is": str(kind)}]
                    + [{name: repr(value)} for name, value in (("optimum", optimum), ("lower_bound", bound))
                       if math.isfinite(value)],
                    "attributes": ["evaluations", "raw_y", "cost"],
                    "scenarios": [{"dimension": dimension, "path": f"{data_dir.name}/{data_file.name}", "runs": runs}]}
            path = folder / f"IOHprofiler_f{fid}_{fname}.json"
            path.write_text(json.dumps(meta, indent=1) + "\n")
            written += [path, data_file]
    return written


def _sense(cell: pd.DataFrame) -> float:
    """+1 where the cell's cost is minimised, -1 where its family maximises it (routing's prize)."""
    from allocbench.analysis.metrics import sense_of
    return sense_of(str(cell["problem"].iloc[0])) if "problem" in cell and len(cell) else 1.0


def _scaled(cost: float, reference: float, kind: int, sense: float = 1.0) -> float:
    """A cost as ``raw_y``: the relative gap to ``reference`` (kinds 0, 1; (reference - cost) / reference
    where the cost is maximised, so that it is minimised either way), or the cost (kind 2)."""
    if kind == 2:
        return cost
    if not math.isfinite(cost):
        return math.inf  # nothing known yet: the worst gap in either sense
    gap = sense * (cost - reference) / abs(reference) if reference else (0.0 if cost == 0 else math.inf)
    return 0.0 if abs(gap) <= 1e-9 else gap  # within the success tolerance is optimal


def export_sweep(out: str | Path, fmt: str, to: str | Path) -> list[Path]:
    """Export the sweep in ``out`` as ``fmt`` (ioh or csv) into ``to``."""
    if fmt not in FORMATS:
        from allocbench.solvers import did_you_mean
        raise ExportError(f"--format: unknown format {fmt!r}{did_you_mean(fmt, FORMATS)} "
                          f"(expected one of {', '.join(FORMATS)})")
    results, histories = sweep_runs(out)
    if results.empty:
        raise ExportError(f"OUT: {out}: the sweep has no heuristic run to export")
    target = Path(to)
    return [export_csv(results, histories, target)] if fmt == "csv" else export_ioh(results, histories, target)
