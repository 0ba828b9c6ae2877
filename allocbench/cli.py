"""The `allocbench` command line: run, solve, matrix, generate, check, solvers, scaling (a thin layer over the API)."""

from __future__ import annotations

import argparse
import json
import math
import os
import shlex
import sys
from pathlib import Path
from typing import Any, Callable, NoReturn

from .failures import first_line
from .family import DEFAULT_FAMILY, family_names

EXIT_BAD_INPUT = 2
EXIT_QUALITY = 1
PROVE_MAX_PAIRS = 4_000_000  # `solve` shows the optimum beside a heuristic up to 2000 x 2000 (LSA is fast there)
MODELS_HELP = "euclidean, fast, exact (coordinate instances) or matrix (matrix-only instances)"
JOIN_HELP = ("Zones whose gap is smaller than 1e-9 of the sum of their radii count as touching: no path passes "
             "between them. Use --clearance (or the instance's clearance field) for a real safety margin.")


class UsageError(Exception):
    """Bad input or usage: reported as one `allocbench: error:` line, exit code 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        if "invalid choice" in message:
            import re

            from .solvers import did_you_mean
            found = re.search(r"invalid choice: '([^']*)' \(choose from (.*)\)", message)
            if found:
                choices = [c.strip(" '") for c in found.group(2).split(",")]
                message += did_you_mean(found.group(1), choices).replace("; ", " - ", 1)
        raise UsageError(message)


class _Help(argparse.ArgumentDefaultsHelpFormatter):
    """Show defaults, but not a meaningless 'default: None' or 'default: False'."""

    def _get_help_string(self, action: argparse.Action) -> str:
        # `is`, not `in`: 0 == False, and a default of 0 is worth showing
        if action.default is None or action.default is False or action.default == argparse.SUPPRESS:
            return action.help or ""
        return super()._get_help_string(action)


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number of seconds, got {text!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"must be a finite number of seconds > 0, got {text!r}")
    return value


def _numbers_list(text: str) -> list[float]:
    try:
        values = [float(part) for part in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected numbers separated by commas, got {text!r}") from None
    if not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(f"expected finite numbers, got {text!r}")
    return [int(v) if v.is_integer() else v for v in values]


def _int_at_least(low: int) -> Callable[[str], int]:
    def parse(text: str) -> int:
        import re
        # "2584615852.0": a whole number as earlier results.csv files wrote it
        whole = re.fullmatch(r"\s*([+-]?\d+)\.0*\s*", text)
        try:
            value = int(whole.group(1) if whole else text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
        if value < low:
            raise argparse.ArgumentTypeError(f"must be at least {low}, got {value}")
        return value
    parse.__name__ = f"integer >= {low}"
    return parse


def _layout(text: str) -> str:
    if text in ("uniform", "corridor"):
        return text
    from .family import family_names
    if text in family_names():
        raise argparse.ArgumentTypeError(f"{text!r} is a problem family: give it as --problem {text} (--family is "
                                         "the layout: uniform or corridor)")
    raise argparse.ArgumentTypeError(f"invalid choice: {text!r} (choose from 'uniform', 'corridor')")


def _clearance(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a distance, got {text!r}") from None
    if not (math.isfinite(value) and value >= 0):
        raise argparse.ArgumentTypeError(f"must be a finite distance >= 0, got {text!r}")
    return value


def _add_budget(parser: argparse.ArgumentParser) -> None:
    from .problem import DEFAULT_BUDGET  # not the registry: `matrix` must not import every solver
    parser.add_argument("--budget", type=_int_at_least(1), default=DEFAULT_BUDGET,
                        help="cost evaluations per heuristic run, counted by the harness (Np 100 x G 200)")
    parser.add_argument("--time-limit", type=_positive_float, default=30.0, dest="time_limit",
                        help="seconds allowed to each run: MILPs stop at it, heuristics are stopped at their next "
                             "evaluation, and a run still going at 1.5 x this + 5 s is killed")


def _add_clearance(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--clearance", type=_clearance,
                        help="safety margin added to every zone's radius, by every model (default: the "
                             "instance's clearance field, else 0)")


def _solver_help() -> str:
    from .solvers import SOLVERS
    return ", ".join(SOLVERS)


def build_parser(describe_solvers: bool = True) -> argparse.ArgumentParser:
    """The argparse tree of every verb; usage errors raise UsageError instead of exiting. The help
    lists the registered solvers when ``describe_solvers`` (importing the registry costs 0.2 s, which
    `matrix` and the other small calls do not pay unless help is asked for)."""
    from . import __version__
    parser = _Parser(prog="allocbench", description="Benchmark multi-UAV task-allocation heuristics "
                                                    "against proven optima.", formatter_class=_Help)
    parser.add_argument("--version", action="version", version=f"allocbench {__version__}")
    sub = parser.add_subparsers(dest="command", parser_class=_Parser, metavar="COMMAND")
    solvers = _solver_help() if describe_solvers else "see `allocbench solvers`"

    run = sub.add_parser("run", help="run instances x models x solvers x seeds and write a report",
                         formatter_class=_Help, description="The main job. Resumes from the store in --out: "
                         "finished runs made by the same code are kept, never repeated.")
    run.add_argument("--instances", required=True, help="folder of *.json instance files (searched recursively)")
    run.add_argument("--models", nargs="+", metavar="MODEL",
                     help=f"distance models to evaluate: {MODELS_HELP} (default: each instance's own)")
    run.add_argument("--solvers", nargs="+", metavar="SOLVER",
                     help=f"solvers: {solvers}, or package.module:callable (default: all registered)")
    run.add_argument("--runs", type=_int_at_least(1), default=30, help="runs per heuristic (as in the paper)")
    run.add_argument("--seed", type=_int_at_least(0), default=0, help="root seed of every run's seed")
    run.add_argument("--out", default="reports/latest", help="output folder (report, CSVs, plots, store)")
    run.add_argument("--workers", type=_int_at_least(0), default=0,
                     help="local worker processes (default 0: one per CPU; capped at the CPUs available)")
    run.add_argument("--scheduler", help="Dask scheduler address (tcp://host:port) instead of local processes")
    run.add_argument("--milp-max-pairs", type=_int_at_least(1), dest="milp_max_pairs",
                     help="run the MILP cross-checks only up to this many UAV x task pairs (default 10000), and "
                          "nevergrad (default 2000); a larger problem is a skipped row")
    run.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    run.add_argument("--fresh", action="store_true", help="ignore the store: run everything again")
    run.add_argument("--rerun-failed", action="store_true", dest="rerun_failed",
                     help="rerun the stored runs that failed (error, crashed, timeout, ...)")
    run.add_argument("--quiet", action="store_true", help="no progress output")
    run.add_argument("--reference", default="paper-de",
                     help="the heuristic every other one is tested against (tests.csv, report)")
    run.add_argument("--open-readings", action=argparse.BooleanOptionalAction, dest="open_readings",
                     help="also run paper-de under the readings of the paper's open choices (tie_break=random, "
                          "donors=include-target, budget=20100) on the instances with published figures (default: "
                          "on when --solvers is not given, the main job; off when it is)")
    _add_budget(run)
    _add_clearance(run)

    solve = sub.add_parser("solve", help="solve one instance with one solver", formatter_class=_Help)
    solve.add_argument("file", help="instance file (*.json)")
    solve.add_argument("--model", help=f"distance model: {MODELS_HELP} (default: exact if the instance lists it or lists no "
                              "models, else the first it lists; matrix for a matrix-only instance)")
    solve.add_argument("--solver", help=f"solver: {solvers}, or package.module:callable (default: the family's "
                                        "exact solver: lsa, milp-cvxpy for gap, bottleneck-threshold)")
    solve.add_argument("--seed", type=_int_at_least(0), default=0, help="the run's seed")
    solve.add_argument("--json", action="store_true", help="print one JSON object")
    _add_budget(solve)
    _add_clearance(solve)

    matrix = sub.add_parser("matrix", help="print an instance's cost matrix", formatter_class=_Help,
                            epilog=JOIN_HELP)
    matrix.add_argument("file", help="instance file (*.json)")
    matrix.add_argument("--model", help=f"distance model: {MODELS_HELP} (default: exact if the instance lists it or lists no "
                              "models, else the first it lists; matrix for a matrix-only instance)")
    matrix.add_argument("--json", action="store_true", help="JSON with null for unreachable pairs (default CSV)")
    _add_clearance(matrix)

    gen = sub.add_parser("generate", help="write seeded random instance files", formatter_class=_Help)
    gen.add_argument("--family", required=True, type=_layout, metavar="{uniform,corridor}",
                     help="the layout of the points and zones (the problem family is --problem)")
    gen.add_argument("--n-uavs", type=_int_at_least(1), required=True, dest="n_uavs", help="UAVs per instance")
    gen.add_argument("--n-tasks", type=_int_at_least(1), required=True, dest="n_tasks", help="tasks per instance")
    gen.add_argument("--zones", type=_int_at_least(0), default=0, help="no-fly zones per instance")
    gen.add_argument("--seed", type=_int_at_least(0), default=0, help="root seed of the family")
    gen.add_argument("--count", type=_int_at_least(1), default=1, help="instances to write")
    gen.add_argument("--field", type=_positive_float, default=1000.0,
                     help="edge of the square field [0, FIELD]^2 (distance units)")
    gen.add_argument("--radius", type=_positive_float, nargs=2, metavar=("LOW", "HIGH"), default=[40.0, 140.0],
                     help="zone radii are drawn uniformly from [LOW, HIGH]")
    gen.add_argument("--problem", choices=list(family_names()), default=DEFAULT_FAMILY,
                     help="problem family written into the files")
    gen.add_argument("--tightness", type=_positive_float, default=0.8,
                     help="gap: each range is this share of the UAV's mean load (type C; 1 is loose), raised where "
                          "needed so a feasible assignment exists")
    gen.add_argument("--out", required=True, help="folder to write into")

    conv = sub.add_parser("convert-gap", help="write OR-Library GAP files (gap1-12, gapa-d, types A-E) as instance files",
                          formatter_class=_Help,
                          description="One matrix-only gap instance per problem of FILE, named STEM-K.json, or "
                                      "STEM.json for a file holding one problem without OR-Library's leading count "
                                      "(the published types A-E); a FOLDER converts every file in it and its "
                                      "subfolders, and a bad file is reported without stopping the others (exit "
                                      "2). A maximisation file (gap1-12 as OR-Library states them) is written as "
                                      "costs c_ij = offset - p_ij with offset its largest profit, so the least cost "
                                      "is the greatest profit (profit = n_jobs * offset - cost); the file says so.")
    conv.add_argument("file", metavar="FILE|FOLDER", help="an OR-Library GAP data file, or a folder of them")
    conv.add_argument("--sense", choices=["max", "min"],
                      help="max for profits (OR-Library's gap1-gap12), min for costs (gapa-gapd, types A-E); "
                           "default: each file's sense in --values")
    conv.add_argument("--values", metavar="CSV",
                      help="published values by file stem (columns instance and any of lower_bound, optimum, "
                           "best_known, status, type, set, sense), kept in each file; the optimum, or the best "
                           "known value marked as not proven, becomes its reference")
    conv.add_argument("--optima", type=_numbers_list, metavar="V,V,...",
                      help="the published optimum of each problem, in the file's sense, written as a reference "
                           "(default: the optima stated in the file, if any)")
    conv.add_argument("--to", required=True, help="folder to write into")

    check = sub.add_parser("check", help="re-run the quality suite of a baseline; exit 1 if quality regressed",
                           formatter_class=_Help)
    check.add_argument("--baseline", required=True, help="baseline JSON (see --write)")
    check.add_argument("--write", action="store_true", help="record a new baseline instead of checking")
    check.add_argument("--instances", help="with --write: the instance folder of the quality suite")
    check.add_argument("--solvers", nargs="+", metavar="SOLVER",
                       help=f"with --write: registered solvers to guard ({solvers})")
    check.add_argument("--runs", type=_int_at_least(1), default=10, help="with --write: runs per heuristic")
    check.add_argument("--out", help="where the re-run writes its report (default: a temporary folder)")
    check.add_argument("--quiet", action="store_true", help="no progress output")

    sub.add_parser("solvers", help="list every solver with its kind, parameters and accounting",
                   formatter_class=_Help)
    comp = sub.add_parser("compare", help="compare two sweeps cell by cell (before/after a change)",
                          formatter_class=_Help,
                          description="Per instance x model x solver cell that both sweeps ran: the change in "
                                      "success, gap and time, Mann-Whitney U and Fisher tests (Holm-corrected), "
                                      "and a verdict per solver. Cells in only one sweep are listed.")
    comp.add_argument("out_a", metavar="OUT_A", help="the output folder of the first sweep (before)")
    comp.add_argument("out_b", metavar="OUT_B", help="the output folder of the second sweep (after)")
    comp.add_argument("--alpha", type=_positive_float, default=0.05, help="significance level")
    comp.add_argument("--out", default="reports/latest-compare", help="where compare.md and compare.csv go")
    comp.add_argument("--fail-on-worse", action="store_true", dest="fail_on_worse",
                      help="exit 1 if any solver is significantly worse in OUT_B")
    exp = sub.add_parser("export", help="export a sweep's best-so-far traces (IOHprofiler format or long CSV)",
                         formatter_class=_Help)
    exp.add_argument("out", metavar="OUT", help="the output folder of allocbench run")
    exp.add_argument("--format", required=True, dest="fmt", choices=["ioh", "csv"],
                     help="ioh (IOHprofiler: JSON meta files + .dat traces, for IOHanalyzer and iohinspector) or "
                          "csv (one long table, traces.csv)")
    exp.add_argument("--to", required=True, help="the folder to write into")
    scale = sub.add_parser("scaling", help="success rate and gap of each heuristic against n (the scaling study)",
                           formatter_class=_Help)
    scale.add_argument("--sizes", nargs="+", type=_int_at_least(2), default=[10, 20, 50, 100, 200],
                       help="values of n (UAVs = tasks)")
    scale.add_argument("--instances-per-size", type=_int_at_least(1), default=3, dest="per_size",
                       help="generated instances per size")
    scale.add_argument("--runs", type=_int_at_least(1), default=10, help="runs per heuristic")
    scale.add_argument("--solvers", nargs="+", metavar="SOLVER", help=f"solvers ({solvers}; default: lsa and "
                                                                      "every heuristic)")
    scale.add_argument("--seed", type=_int_at_least(0), default=0, help="root seed")
    scale.add_argument("--zones", nargs="+", type=_int_at_least(0), default=[2], metavar="K",
                       help="zones per instance: one count for every size, or one per size (more than 20 "
                            "zones get radii 15 to 45)")
    scale.add_argument("--out", default="reports/latest-scaling", help="output folder")
    scale.add_argument("--workers", type=_int_at_least(0), default=0, help="local processes (0: one per CPU)")
    scale.add_argument("--quiet", action="store_true", help="no progress output")
    _add_budget(scale)
    return parser


def progress_for(quiet: bool, label: str = "allocbench") -> Callable[..., None] | None:
    """A bar with percentage, rate and the time left on a terminal (tqdm); one line at intervals
    otherwise. The time left is the harness's estimate per kind of run (solver x size), not tqdm's
    mean rate; the callback's ``close()`` ends the bar (an interrupted sweep closes it first)."""
    if quiet:
        return None
    from .progress import stderr_progress, time_left_text
    if not sys.stderr.isatty():
        return stderr_progress(label)
    from tqdm import tqdm
    state: dict[str, Any] = {}

    def report(done: int, total: int, seconds_left: Any = None) -> None:
        bar = state.get("bar")
        if bar is None or bar.total != total:
            if bar is not None:
                bar.close()
            bar = state["bar"] = tqdm(total=total, unit="run", desc=label, file=sys.stderr, dynamic_ncols=True,
                                      bar_format="{desc}: {percentage:3.0f}%|{bar}| {n_fmt}/{total_fmt} "
                                                 "[{elapsed}, {rate_fmt}{postfix}]")
        bar.set_postfix_str(time_left_text(seconds_left) if done < total else "", refresh=False)
        bar.update(done - bar.n)
        if done >= total:
            bar.close()

    def close() -> None:
        if state.get("bar") is not None:
            state["bar"].close()
    report.close = close  # type: ignore[attr-defined]
    report.bar = lambda: state.get("bar")  # type: ignore[attr-defined]
    return report


def _say(quiet: bool, progress: Any = None) -> Callable[[str], None]:
    """Lines for the user on stderr; above the progress bar when one is drawn."""
    if quiet:
        return lambda text: None

    def say(text: str) -> None:
        bar = progress.bar() if hasattr(progress, "bar") else None
        if bar is not None and not bar.disable:
            bar.write(f"allocbench: {text}", file=sys.stderr)
        else:
            print(f"allocbench: {text}", file=sys.stderr, flush=True)
    return say


def _default_model(instance: Any, model: str | None) -> str:
    """--model, else exact when the instance lists it (or lists no models), else its first listed
    model (a held-out instance evaluated only as euclidean is solved as euclidean)."""
    if model is not None:
        return model
    if instance.is_matrix:
        return "matrix"
    return "exact" if "exact" in instance.models else instance.models[0]


def _load(path: str) -> Any:
    from .instance import InstanceError, load_instance
    try:
        return load_instance(path)
    except InstanceError as exc:
        raise UsageError(str(exc)) from None


def _check_model(model: str, where: str) -> None:
    from .instance import ALL_MODELS
    if model not in ALL_MODELS:
        from .solvers import did_you_mean
        raise UsageError(f"{where}: unknown model {model!r}{did_you_mean(model, ALL_MODELS)} "
                         f"(expected one of {', '.join(ALL_MODELS)})")


def _matrix_for(instance: Any, model: str, clearance: float | None) -> Any:
    from .distance import cost_matrix
    _check_model(model, f"{instance.path}: --model")
    try:
        return cost_matrix(instance, model, clearance=clearance)
    except ValueError as exc:
        raise UsageError(str(exc)) from None


def cmd_matrix(args: argparse.Namespace) -> int:
    instance = _load(args.file)
    model = _default_model(instance, args.model)
    costs = _matrix_for(instance, model, args.clearance)
    if args.json:
        # the rows by float.__repr__ (what json writes for a float): the same text as json.dump's
        # encoder in half its time (benchmarks/bench_startup.py); inf, the only non-finite value a
        # cost matrix holds, becomes null
        rows = ", ".join("[" + ", ".join(map(float.__repr__, row)) + "]" for row in costs.tolist())
        head = json.dumps({"instance": instance.name, "model": model})[:-1]
        sys.stdout.write(f'{head}, "matrix": [{rows.replace("inf", "null")}]}}\n')
    else:
        for row in costs:
            sys.stdout.write(",".join(repr(float(x)) if math.isfinite(x) else "inf" for x in row) + "\n")
    return 0


def _optimum_beside(data: Any, result: Any) -> float | None:
    """The proven optimum to show beside a result: its own cost if proven, else the family's exact
    solver's when small enough and polynomial (not for gap, whose exact solve is NP-hard: its bound
    is shown)."""
    from .family import get_family
    if result.proven:
        return float(result.cost)
    if data.costs.size > PROVE_MAX_PAIRS or not get_family(data.family).polynomial:
        return None
    from .api import solve
    reference = solve(data)
    return float(reference.cost) if reference.proven else None


def cmd_solve(args: argparse.Namespace) -> int:
    from .api import FAILED_STATUSES, solve
    from .families import problem_data, unreachable_problem
    from .family import get_family
    instance = _load(args.file)
    model = _default_model(instance, args.model)
    costs = _matrix_for(instance, model, args.clearance)
    problem = unreachable_problem(instance, model, costs)
    if problem:
        raise UsageError(problem)
    try:
        data = problem_data(instance, model, clearance=args.clearance)
    except ValueError as exc:
        text = str(exc)
        raise UsageError(text if text.startswith(f"{instance.path}:") else f"{instance.path}: {text}") from None
    solver = _solver_spec(args.solver, data.family)
    try:
        result = solve(data, solver=solver.name, seed=args.seed, budget=args.budget, time_limit_s=args.time_limit)
    except ValueError as exc:
        if solver.builtin:  # a parameter or budget the solver refuses: bad input
            text = str(exc)
            raise UsageError(text if text.startswith(f"{instance.path}:") else f"{instance.path}: {text}") from None
        return _solver_failed(solver.name, exc)
    except Exception as exc:  # noqa: BLE001 - a user's solver that raises is a failed run, not a traceback
        return _solver_failed(solver.name, exc)
    optimum = _optimum_beside(data, result) if math.isfinite(result.cost) else None
    gap = None
    if optimum is not None:
        gap = (result.cost - optimum) / abs(optimum) if optimum else (0.0 if result.cost == 0 else math.inf)
    family = get_family(data.family)
    if args.json:
        # the default family (lap) is not named, as design.md's record; the others name theirs
        extra: dict[str, Any] = {} if data.family == DEFAULT_FAMILY else {"problem": data.family}
        for key, _ in family.shown:
            value = getattr(result, key)
            extra[key] = value if math.isfinite(value) else None
        json.dump({"instance": instance.name, "model": model, "solver": result.solver,
                   "cost": result.cost if math.isfinite(result.cost) else None,
                   "assignment": list(result.assignment), "proven": result.proven, "nfe": result.nfe,
                   "seconds": result.wall_time_s, "seed": args.seed, "optimum": optimum,
                   "gap": gap if gap is not None and math.isfinite(gap) else None, "status": result.status,
                   **extra}, sys.stdout)
        sys.stdout.write("\n")
    else:
        offset = 1
        shown = " ".join("-" if j is None else str(j + offset) for j in result.assignment)
        beside = ""
        if optimum is not None and not result.proven:
            beside = f"; proven optimum {optimum:.6f}, gap {100 * gap:.4f}%"
        if math.isfinite(result.cost):
            print(f"{instance.name} [{model}, {data.family}] {result.solver}: {family.cost_words} {result.cost:.6f} "
                  f"({'proven optimal' if result.proven else 'not proven optimal'}{beside}), status {result.status}")
            for key, label in family.shown:
                if math.isfinite(getattr(result, key)):
                    print(f"{label} {getattr(result, key):.6f}")
            largest = instance.generator.get("offset") if instance.generator.get("sense") == "max" else None
            if isinstance(largest, (int, float)):  # a maximisation set written as costs offset - p (convert-gap)
                print(f"profit {instance.n_tasks * largest - result.cost:.6f} (the file's transformation: profit = "
                      f"{instance.n_tasks} * {largest:g} - cost)")
        else:
            print(f"{instance.name} [{model}, {data.family}] {result.solver}: no cost: the solver found no complete, "
                  f"feasible assignment, status {result.status}")
        if family.per_task:
            print(f"assignment (1-based UAV of task 1..{instance.n_tasks}): [{shown}]")
        else:
            print(f"assignment (1-based task of UAV 1..{instance.n_uavs}): [{shown}]")
        print(f"evaluations {result.nfe} (counted by the harness), best found at {result.nfe_to_best}, "
              f"{result.wall_time_s:.3f} s")
        if result.message:
            print(result.message)
    # a solver that did not finish says so: no cost it did not find, and exit 1
    return EXIT_QUALITY if result.status in FAILED_STATUSES or not math.isfinite(result.cost) else 0


def _solver_spec(name: str | None, family: str) -> Any:
    from .family import get_family
    from .solvers import resolve_solver
    try:
        return resolve_solver(get_family(family).default_exact if name is None else name)
    except ValueError as exc:
        raise UsageError(str(exc)) from None


def _solver_failed(solver: str, exc: BaseException) -> int:
    from .failures import describe_failure
    print(f"allocbench: the run failed: {solver} raised {describe_failure(exc)}", file=sys.stderr)
    return EXIT_QUALITY


def _check_out(out: str) -> None:
    path = Path(out)
    if path.exists() and not path.is_dir():
        raise UsageError(f"--out: {out} is a file, not a folder")
    probe = path
    while not probe.exists():
        probe = probe.parent
    if not os.access(probe, os.W_OK | os.X_OK):
        raise UsageError(f"--out: cannot write into {probe}")


def _workers(requested: int) -> int:
    from .workers import available_cpus
    cpus = available_cpus()
    if requested > cpus:
        print(f"allocbench: --workers {requested} capped at the {cpus} CPUs available", file=sys.stderr)
    return min(requested, cpus) if requested else 0


def _reference(name: str) -> str:
    """The canonical label of the --reference heuristic; an unknown or exact solver is a usage error."""
    from .solvers import resolve_solver
    try:
        spec = resolve_solver(name)
    except ValueError as exc:
        raise UsageError(f"--reference: {exc}") from None
    if spec.kind != "heuristic":
        raise UsageError(f"--reference: {spec.name} is an exact solver; the tests compare heuristics against a "
                         "heuristic (default paper-de)")
    return spec.name


def cmd_run(args: argparse.Namespace, argv: list[str]) -> int:
    from .harness import (
        NoInstancesError,
        SchedulerError,
        SweepConfig,
        SweepInterrupted,
        interrupts_stop_the_sweep,
        run_sweep,
    )
    from .store import StoreError
    for model in args.models or []:
        _check_model(model, "--models")
    if args.solvers:
        from .solvers import resolve_solver
        for name in args.solvers:
            try:
                resolve_solver(name)
            except ValueError as exc:
                raise UsageError(f"--solvers: {exc}") from None
    reference = _reference(args.reference)
    _check_out(args.out)
    config = SweepConfig(instances=args.instances, out=args.out, models=tuple(args.models) if args.models else None,
                         solvers=tuple(args.solvers) if args.solvers else None, runs=args.runs, seed=args.seed,
                         budget=args.budget, time_limit_s=args.time_limit, milp_max_pairs=args.milp_max_pairs,
                         workers=_workers(args.workers), scheduler=args.scheduler, plots=not args.no_plots,
                         fresh=args.fresh, rerun_failed=args.rerun_failed, clearance=args.clearance,
                         reference=reference,
                         open_readings=args.open_readings if args.open_readings is not None else not args.solvers)
    progress = progress_for(args.quiet)
    try:
        with interrupts_stop_the_sweep():
            outcome = run_sweep(config, command="allocbench " + " ".join(shlex.quote(a) for a in argv),
                                progress=progress, say=_say(args.quiet, progress))
    except SweepInterrupted as exc:
        getattr(progress, "close", lambda: None)()  # the bar is not drawn again after the message
        stored = f"{exc.stored} runs are stored in {exc.store}" if exc.store else "no run had started"
        print(f"allocbench: interrupted ({exc}): {stored}; run the same command to resume", file=sys.stderr)
        return exc.exit_code
    except (SchedulerError, StoreError, NoInstancesError) as exc:
        raise UsageError(str(exc)) from None
    except OSError as exc:  # writing the outputs failed (read-only, immutable or full --out)
        raise UsageError(f"--out: cannot write {exc.filename or args.out}: {exc.strerror or exc}") from None
    for note in outcome.set_aside:
        print(f"allocbench: {note}", file=sys.stderr)
    print(f"allocbench: {outcome.executed} new runs ({outcome.kept} kept from the store); "
          f"report: {outcome.report}", file=sys.stderr)
    for problem in outcome.problems:
        print(f"allocbench: cross-check failed: {problem}", file=sys.stderr)
    for line in outcome.unproven:
        print(f"allocbench: bounds only: {line}", file=sys.stderr)
    if outcome.failed_runs:
        print(f"allocbench: {outcome.failed_runs} runs failed (see Failures in {outcome.report}):", file=sys.stderr)
        for line in outcome.failures[:10]:
            print(f"allocbench:   {line}", file=sys.stderr)
        if len(outcome.failures) > 10:
            print(f"allocbench:   ... and {len(outcome.failures) - 10} more solver x cell pairs", file=sys.stderr)
    if outcome.errors:
        return EXIT_BAD_INPUT
    return EXIT_QUALITY if outcome.problems or outcome.failed_runs else 0


def cmd_generate(args: argparse.Namespace) -> int:
    from .generate import write_family
    if Path(args.out).exists() and not Path(args.out).is_dir():
        raise UsageError(f"--out: {args.out} is a file, not a folder")
    return _print_written(lambda: write_family(
        args.family, args.n_uavs, args.n_tasks, args.zones, args.seed, args.count, args.out, side=args.field,
        radius=(args.radius[0], args.radius[1]), problem=args.problem, tightness=args.tightness), "--out", args.out)


def _print_written(write: Callable[[], list[Path]], flag: str, folder: str) -> int:
    """Run a command that writes files, print their paths; bad input (ValueError) or an unwritable
    folder becomes the one-line usage error."""
    try:
        paths = write()
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    except OSError as exc:
        raise UsageError(f"{flag}: cannot write into {folder}: {exc.strerror or exc}") from None
    for path in paths:
        print(path)
    return 0


def cmd_convert_gap(args: argparse.Namespace) -> int:
    from .orlib import convert_gap_path
    if not Path(args.file).exists():
        raise UsageError(f"{args.file}: no such file or folder")
    if Path(args.to).exists() and not Path(args.to).is_dir():
        raise UsageError(f"--to: {args.to} is a file, not a folder")
    errors: list[str] = []

    def convert() -> list[Path]:
        written, failed = convert_gap_path(args.file, args.to, args.sense, args.optima, args.values)
        errors.extend(failed)
        return written

    _print_written(convert, "--to", args.to)
    for line in errors:
        print(f"allocbench: error: {line}", file=sys.stderr)
    return 2 if errors else 0


def cmd_solvers(args: argparse.Namespace) -> int:
    from .solvers import SOLVERS
    print("Set parameters as NAME[key=value,...], e.g. 'paper-de[tie_break=random,F=0.7]' (quote it in the shell); "
          "budget=N gives one solver its own evaluation budget.\n")
    width = max(len(name) for name in SOLVERS)
    pad = " " * (width + 13)
    for spec in SOLVERS.values():
        def shown(key: str, value: Any) -> str:
            allowed = spec.choices.get(key)
            options = "|".join(o.__name__ if isinstance(o, type) else str(o) for o in allowed) if allowed else ""
            return f"{key}={value}" + (f" ({options})" if options else "")
        params = ", ".join(shown(k, v) for k, v in spec.params.items()) or "-"
        limit = f"; run uses it up to {spec.max_pairs_in_run} pairs" if spec.max_pairs_in_run else ""
        print(f"{spec.name:<{width}}  {spec.kind:<9}  {spec.summary}{limit}\n{pad}families: "
              f"{', '.join(spec.families)}\n{pad}params: {params}\n{pad}accounting: {spec.accounting}")
    return 0


def cmd_compare(args: argparse.Namespace, argv: list[str]) -> int:
    from .compare import CompareError, compare_sweeps, render_comparison
    if args.alpha >= 1:
        raise UsageError(f"--alpha: must be below 1, got {args.alpha}")
    try:
        comparison = compare_sweeps(args.out_a, args.out_b, args.alpha)
    except CompareError as exc:
        raise UsageError(str(exc)) from None
    except Exception as exc:  # noqa: BLE001 - a damaged folder is one line, never a traceback
        raise UsageError(f"{args.out_a}, {args.out_b}: cannot be compared as allocbench sweeps "
                         f"({first_line(exc)})") from None
    _check_out(args.out)
    out = Path(args.out)
    try:
        out.mkdir(parents=True, exist_ok=True)
        from .markdown import csv_safe
        csv_safe(comparison.cells).to_csv(out / "compare.csv", index=False)
        (out / "compare.md").write_text(render_comparison(comparison, args.out_a, args.out_b,
                                                          "allocbench " + " ".join(shlex.quote(a) for a in argv)))
    except OSError as exc:
        raise UsageError(f"--out: cannot write {exc.filename or args.out}: {exc.strerror or exc}") from None
    for solver, verdict in comparison.verdicts.items():
        print(f"{solver}: {verdict}")
    for label, cells in (("only in OUT_A", comparison.only_a), ("only in OUT_B", comparison.only_b)):
        if cells:
            print(f"{len(cells)} cells {label} (listed in {out / 'compare.md'})")
    worse = [s for s, v in comparison.verdicts.items() if v.startswith("worse")]
    return EXIT_QUALITY if worse and args.fail_on_worse else 0


def cmd_export(args: argparse.Namespace) -> int:
    from .export import ExportError, export_sweep
    from .store import StoreError
    if Path(args.to).exists() and not Path(args.to).is_dir():
        raise UsageError(f"--to: {args.to} is a file, not a folder")
    try:
        written = export_sweep(args.out, args.fmt, args.to)
    except (ExportError, StoreError) as exc:
        raise UsageError(str(exc)) from None
    except OSError as exc:
        raise UsageError(f"--to: cannot write {exc.filename or args.to}: {exc.strerror or exc}") from None
    except Exception as exc:  # noqa: BLE001 - a damaged folder is one line, never a traceback
        raise UsageError(f"OUT: {args.out}: cannot be exported as an allocbench sweep ({first_line(exc)})") from None
    print(f"allocbench: wrote {len(written)} file{'s' if len(written) != 1 else ''} under {args.to}", file=sys.stderr)
    return 0


def cmd_check(args: argparse.Namespace) -> int:
    from .quality import check_baseline, write_baseline
    progress = progress_for(args.quiet, "allocbench check")
    if args.write:
        if not args.instances:
            raise UsageError("check --write: --instances is required")
        if Path(args.baseline).is_dir():
            raise UsageError(f"--baseline: {args.baseline} is a folder; give the baseline file to write")
        try:
            path = write_baseline(args.baseline, args.instances, args.solvers, args.runs, progress=progress)
        except ValueError as exc:
            raise UsageError(str(exc)) from None
        except OSError as exc:
            raise UsageError(f"--baseline: cannot write {args.baseline}: {exc.strerror or exc}") from None
        print(f"allocbench: baseline written to {path}", file=sys.stderr)
        return 0
    try:
        regressions = check_baseline(args.baseline, args.out, progress=progress)
    except OSError as exc:
        raise UsageError(f"{args.baseline}: {exc.strerror or exc}") from None
    except (ValueError, KeyError, TypeError) as exc:
        raise UsageError(f"{args.baseline}: {exc}") from None
    for line in regressions:
        print(f"allocbench: regression: {line}", file=sys.stderr)
    print(f"allocbench: quality check {'FAILED' if regressions else 'passed'} against {args.baseline}", file=sys.stderr)
    return EXIT_QUALITY if regressions else 0


def cmd_scaling(args: argparse.Namespace, argv: list[str]) -> int:
    from .harness import SweepInterrupted, interrupts_stop_the_sweep
    from .scaling import run_scaling
    from .store import StoreError
    _check_out(args.out)
    try:
        with interrupts_stop_the_sweep():
            report = run_scaling(sizes=args.sizes, per_size=args.per_size, runs=args.runs, solvers=args.solvers,
                                 seed=args.seed, out=args.out, budget=args.budget, workers=_workers(args.workers),
                                 time_limit_s=args.time_limit, zones=args.zones,
                                 command="allocbench " + " ".join(shlex.quote(a) for a in argv),
                                 progress=progress_for(args.quiet, "allocbench scaling"), say=_say(args.quiet))
    except SweepInterrupted as exc:
        print(f"allocbench: interrupted ({exc}); run the same command to resume", file=sys.stderr)
        return exc.exit_code
    except (ValueError, StoreError) as exc:  # a busy or damaged output folder is one line, not a traceback
        raise UsageError(str(exc)) from None
    print(f"allocbench: report: {report}", file=sys.stderr)
    return 0


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        parser = build_parser(describe_solvers=any(a in ("-h", "--help") for a in argv))
        args = parser.parse_args(argv)
        if args.command is None:  # bare `allocbench`: the usage and every verb, not just "COMMAND is required"
            sys.stderr.write(parser.format_help())
            return EXIT_BAD_INPUT
        if args.command == "run":
            return cmd_run(args, argv)
        if args.command == "scaling":
            return cmd_scaling(args, argv)
        if args.command == "compare":
            return cmd_compare(args, argv)
        return {"solve": cmd_solve, "matrix": cmd_matrix, "generate": cmd_generate, "convert-gap": cmd_convert_gap, "check": cmd_check,
                "solvers": cmd_solvers, "export": cmd_export}[args.command](args)
    except UsageError as exc:
        print(f"allocbench: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except BrokenPipeError:
        # the reader went away (`allocbench matrix ... | head`): stop quietly, as a SIGPIPE'd tool would
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 141
    except KeyboardInterrupt:
        print("allocbench: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
