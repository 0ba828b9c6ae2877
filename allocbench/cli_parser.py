"""The `allocbench` command line's parser: its verbs, their flags, the types that check them, and
the one-line usage error."""

from __future__ import annotations

import argparse
import math
from typing import Callable, NoReturn

from allocbench.core.family import DEFAULT_FAMILY, problem_names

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

            from allocbench.solvers import did_you_mean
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


LAYOUT_NAMES = ("uniform", "corridor", "domain")


def _layout(text: str) -> str:
    if text in LAYOUT_NAMES:
        return text
    if text in problem_names():
        raise argparse.ArgumentTypeError(f"{text!r} is a problem family: give it as --problem {text} (--layout is "
                                         "uniform, corridor or domain)")
    raise argparse.ArgumentTypeError(f"invalid choice: {text!r} (choose from 'uniform', 'corridor', 'domain')")


def _clearance(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a distance, got {text!r}") from None
    if not (math.isfinite(value) and value >= 0):
        raise argparse.ArgumentTypeError(f"must be a finite distance >= 0, got {text!r}")
    return value


def _add_budget(parser: argparse.ArgumentParser, time_limit: float | None = 30.0, time_limit_note: str = "") -> None:
    from allocbench.core.problem import DEFAULT_BUDGET  # not the registry: `matrix` must not import every solver
    parser.add_argument("--budget", type=_int_at_least(1), default=DEFAULT_BUDGET,
                        help="cost evaluations per heuristic run, counted by the harness (Np 100 x G 200)")
    parser.add_argument("--time-limit", type=_positive_float, default=time_limit, dest="time_limit",
                        help="seconds allowed to each run: MILPs stop at it, heuristics are stopped at their next "
                             "evaluation, and a run still going at 1.5 x this + 5 s is killed" + time_limit_note)


def _add_clearance(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--clearance", type=_clearance,
                        help="safety margin added to every zone's radius, by every model (default: the "
                             "instance's clearance field, else 0)")


def _suite_names() -> list[str]:
    from allocbench.studies.suites import SUITES
    return list(SUITES)


def _solver_help() -> str:
    from allocbench.solvers import SOLVERS
    return ", ".join(SOLVERS)


def build_parser(describe_solvers: bool = True) -> argparse.ArgumentParser:
    """The argparse tree of every verb; usage errors raise UsageError instead of exiting. The help
    lists the registered solvers when ``describe_solvers`` (importing the registry costs 0.2 s, which
    `matrix` and the other small calls do not pay unless help is asked for)."""
    from allocbench import __version__
    parser = _Parser(prog="allocbench", description="Benchmark multi-UAV task-allocation heuristics "
                                                    "against proven optima.", formatter_class=_Help)
    parser.add_argument("--version", action="version", version=f"allocbench {__version__}")
    sub = parser.add_subparsers(dest="command", parser_class=_Parser, metavar="COMMAND")
    solvers = _solver_help() if describe_solvers else "see `allocbench solvers`"

    run = sub.add_parser("run", help="run instances x models x solvers x seeds and write a report",
                         formatter_class=_Help, description="The main job. Resumes from the store in --out: "
                         "finished runs made by the same code are kept, never repeated.")
    run.add_argument("--instances", required=True, nargs="+", metavar="DIR",
                     help="folders of *.json instance files (searched recursively), or instance files")
    run.add_argument("--suite", default="main", choices=_suite_names(),
                     help="the solvers when --solvers is not given: main (the main job: each family's heuristics "
                          "and its strongest engine), engines (every exact engine: the cross-checks), wall-time "
                          "(routing: PyVRP at a ladder of wall times beside the counted heuristics)")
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
    _add_budget(run, time_limit=None,  # run's limit is its suite's unless given
                time_limit_note=" (default: the suite's, 60 s for main and 30 s for the others)")
    _add_clearance(run)

    rep = sub.add_parser("report", help="write the report of a sweep's output folder from its store, finished or "
                                        "not", formatter_class=_Help,
                         description="Plans the sweep again from the configuration its store keeps and writes "
                                     "report.md and the CSVs from the runs stored so far; an incomplete sweep's "
                                     "report says at its top how many planned runs are missing. Nothing is run.")
    rep.add_argument("out", metavar="OUT", help="the output folder of allocbench run (holding store.sqlite)")
    rep.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    rep.add_argument("--quiet", action="store_true", help="no progress output")

    solve = sub.add_parser("solve", help="solve one instance with one solver", formatter_class=_Help)
    solve.add_argument("file", help="instance file (*.json)")
    solve.add_argument("--model", help=f"distance model: {MODELS_HELP} (default: exact if the instance lists it "
                                       "or lists no "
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
    matrix.add_argument("--model", help=f"distance model: {MODELS_HELP} (default: exact if the instance lists it "
                                        "or lists no "
                              "models, else the first it lists; matrix for a matrix-only instance)")
    matrix.add_argument("--json", action="store_true", help="JSON with null for unreachable pairs (default CSV)")
    _add_clearance(matrix)

    gen = sub.add_parser("generate", help="write seeded random instance files", formatter_class=_Help)
    gen.add_argument("--layout", "--family", required=True, type=_layout, metavar="{uniform,corridor,domain}",
                     dest="layout", help="the layout of the points and zones (--family is its older name; the "
                                         "problem family is --problem); domain: the Multi-UAV Task Assignment "
                                         "Benchmark's (one depot in the centre, tasks uniform)")
    gen.add_argument("--n-uavs", type=_int_at_least(1), required=True, dest="n_uavs", help="UAVs per instance")
    gen.add_argument("--n-tasks", type=_int_at_least(1), required=True, dest="n_tasks", help="tasks per instance")
    gen.add_argument("--zones", type=_int_at_least(0), default=0, help="no-fly zones per instance")
    gen.add_argument("--seed", type=_int_at_least(0), default=0, help="root seed of the instances")
    gen.add_argument("--count", type=_int_at_least(1), default=1, help="instances to write")
    gen.add_argument("--field", type=_positive_float, default=1000.0,
                     help="edge of the square field [0, FIELD]^2 (distance units)")
    gen.add_argument("--radius", type=_positive_float, nargs=2, metavar=("LOW", "HIGH"), default=[40.0, 140.0],
                     help="zone radii are drawn uniformly from [LOW, HIGH]")
    gen.add_argument("--problem", choices=list(problem_names()), default=DEFAULT_FAMILY,
                     help="problem family written into the files")
    gen.add_argument("--tightness", type=_positive_float, default=0.8,
                     help="gap: each range is this share of the UAV's mean load (type C; 1 is loose), raised where "
                          "needed so a feasible assignment exists")
    gen.add_argument("--objective", choices=["total", "makespan", "prize"], default="total",
                     help="routing: the summed tour lengths, the longest tour time, or the prize collected within "
                          "each UAV's limit (maximised)")
    gen.add_argument("--out", required=True, help="folder to write into")

    conv = sub.add_parser("convert-gap",
                          help="write OR-Library GAP files (gap1-12, gapa-d, types A-E) as instance files",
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

    tsp = sub.add_parser("convert-tsplib", formatter_class=_Help,
                         help="write a TSPLIB EUC_2D file as mTSPLib's min-max multiple TSP (a routing instance)",
                         description="Every salesman (UAV) at node DEPOT, every other node a task, closed tours, "
                                     "objective makespan, unrounded Euclidean distances, as mTSPLib states its "
                                     "optima; written as NAME-mK.json.")
    tsp.add_argument("file", metavar="FILE", help="a TSPLIB file (NODE_COORD_SECTION, EDGE_WEIGHT_TYPE EUC_2D)")
    tsp.add_argument("--salesmen", type=_int_at_least(1), required=True, help="UAVs, all at the depot")
    tsp.add_argument("--depot", type=_int_at_least(1), default=1, help="the depot's TSPLIB node number")
    tsp.add_argument("--to", required=True, help="folder to write into")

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
