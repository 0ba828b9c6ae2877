"""The `allocbench` command line: run, solve, matrix, generate, check, solvers (a thin layer over the API)."""

from __future__ import annotations

import argparse
import json
import math
import shlex
import sys
from typing import Any, NoReturn

EXIT_BAD_INPUT = 2
EXIT_QUALITY = 1


class UsageError(Exception):
    """Bad input or usage: reported as one `allocbench: error:` line, exit code 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        raise UsageError(message)


def _add_budget(parser: argparse.ArgumentParser) -> None:
    from .solvers.base import DEFAULT_BUDGET
    parser.add_argument("--budget", type=int, default=DEFAULT_BUDGET,
                        help="cost evaluations per heuristic run (default %(default)s = Np 100 x G 200)")
    parser.add_argument("--time-limit", type=float, default=30.0, dest="time_limit",
                        help="seconds allowed to each MILP solve (default %(default)s)")


def build_parser() -> argparse.ArgumentParser:
    """The argparse tree of every verb; usage errors raise UsageError instead of exiting."""
    parser = _Parser(prog="allocbench", description="Benchmark multi-UAV task-allocation heuristics "
                                                    "against proven optima.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    run = sub.add_parser("run", help="run instances x models x solvers x seeds and write a report")
    run.add_argument("--instances", required=True, help="folder of *.json instance files (searched recursively)")
    run.add_argument("--models", nargs="+", help="distance models to evaluate (default: each instance's own)")
    run.add_argument("--solvers", nargs="+", help="solver names or package.module:callable (default: all)")
    run.add_argument("--runs", type=int, default=30, help="runs per heuristic (default %(default)s, as in the paper)")
    run.add_argument("--seed", type=int, default=0, help="root seed (default %(default)s)")
    run.add_argument("--out", default="reports/latest", help="output folder (default %(default)s)")
    run.add_argument("--workers", type=int, default=0, help="local processes (default: one per CPU)")
    run.add_argument("--scheduler", help="Dask scheduler address (tcp://host:port) instead of local processes")
    run.add_argument("--milp-max-pairs", type=int, dest="milp_max_pairs",
                     help="run the MILP cross-checks only up to this many UAV x task pairs (default 10000)")
    run.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    _add_budget(run)

    solve = sub.add_parser("solve", help="solve one instance with one solver")
    solve.add_argument("file")
    solve.add_argument("--model", help="distance model (default: exact, or matrix for a matrix-only instance)")
    solve.add_argument("--solver", default="lsa", help="solver name or package.module:callable (default lsa)")
    solve.add_argument("--seed", type=int, default=0)
    solve.add_argument("--json", action="store_true", help="print one JSON object")
    _add_budget(solve)

    matrix = sub.add_parser("matrix", help="print an instance's cost matrix")
    matrix.add_argument("file")
    matrix.add_argument("--model", help="distance model (default: exact, or matrix for a matrix-only instance)")
    matrix.add_argument("--json", action="store_true", help="JSON with null for unreachable pairs (default CSV)")

    gen = sub.add_parser("generate", help="write seeded random instance files")
    gen.add_argument("--family", required=True, choices=["uniform", "corridor"])
    gen.add_argument("--n-uavs", type=int, required=True, dest="n_uavs")
    gen.add_argument("--n-tasks", type=int, required=True, dest="n_tasks")
    gen.add_argument("--zones", type=int, default=0)
    gen.add_argument("--seed", type=int, default=0)
    gen.add_argument("--count", type=int, default=1)
    gen.add_argument("--out", required=True)

    check = sub.add_parser("check", help="re-run the quality suite of a baseline; exit 1 if quality regressed")
    check.add_argument("--baseline", required=True, help="baseline JSON (see --write)")
    check.add_argument("--write", action="store_true", help="record a new baseline instead of checking")
    check.add_argument("--instances", help="with --write: the instance folder of the quality suite")
    check.add_argument("--solvers", nargs="+", help="with --write: solvers to guard")
    check.add_argument("--runs", type=int, default=10, help="with --write: runs per heuristic (default %(default)s)")
    check.add_argument("--out", help="where the re-run writes its report (default: a temporary folder)")

    sub.add_parser("solvers", help="list every solver with its kind and parameters")
    scale = sub.add_parser("scaling", help="success rate and gap of each heuristic against n (the scaling study)")
    scale.add_argument("--sizes", nargs="+", type=int, default=[10, 20, 50, 100, 200])
    scale.add_argument("--instances-per-size", type=int, default=3, dest="per_size")
    scale.add_argument("--runs", type=int, default=10, help="runs per heuristic (default %(default)s)")
    scale.add_argument("--solvers", nargs="+")
    scale.add_argument("--seed", type=int, default=0)
    scale.add_argument("--out", default="reports/scaling")
    scale.add_argument("--workers", type=int, default=0)
    _add_budget(scale)
    return parser


def _default_model(instance: Any, model: str | None) -> str:
    if model is not None:
        return model
    return "matrix" if instance.is_matrix else "exact"


def _load(path: str) -> Any:
    from .instance import InstanceError, load_instance
    try:
        return load_instance(path)
    except InstanceError as exc:
        raise UsageError(str(exc)) from None


def _matrix_for(instance: Any, model: str) -> Any:
    from .distance import cost_matrix
    from .instance import ALL_MODELS
    if model not in ALL_MODELS:
        raise UsageError(f"{instance.path}: --model: unknown model {model!r} (expected one of {', '.join(ALL_MODELS)})")
    try:
        return cost_matrix(instance, model)
    except ValueError as exc:
        raise UsageError(str(exc)) from None


def cmd_matrix(args: argparse.Namespace) -> int:
    instance = _load(args.file)
    model = _default_model(instance, args.model)
    costs = _matrix_for(instance, model)
    if args.json:
        rows = [[float(x) if math.isfinite(x) else None for x in row] for row in costs.tolist()]
        json.dump({"instance": instance.name, "model": model, "matrix": rows}, sys.stdout)
        sys.stdout.write("\n")
    else:
        for row in costs:
            sys.stdout.write(",".join(repr(float(x)) if math.isfinite(x) else "inf" for x in row) + "\n")
    return 0


def cmd_solve(args: argparse.Namespace) -> int:
    from .api import solve
    from .harness import unreachable_problem
    instance = _load(args.file)
    model = _default_model(instance, args.model)
    costs = _matrix_for(instance, model)
    problem = unreachable_problem(instance, model, costs)
    if problem:
        raise UsageError(problem)
    try:
        result = solve(costs, solver=args.solver, seed=args.seed, budget=args.budget, time_limit_s=args.time_limit)
    except ValueError as exc:
        raise UsageError(f"{instance.path}: {exc}") from None
    if args.json:
        json.dump({"instance": instance.name, "model": model, "solver": result.solver,
                   "cost": result.cost if math.isfinite(result.cost) else None,
                   "assignment": list(result.assignment), "proven": result.proven, "nfe": result.nfe,
                   "seconds": result.wall_time_s, "seed": args.seed}, sys.stdout)
        sys.stdout.write("\n")
    else:
        shown = " ".join("-" if j is None else str(j + 1) for j in result.assignment)
        print(f"{instance.name} [{model}] {result.solver}: cost {result.cost:.6f} "
              f"({'proven optimal' if result.proven else 'not proven optimal'}), status {result.status}")
        print(f"assignment (1-based task of UAV 1..{instance.n_uavs}): [{shown}]")
        print(f"evaluations {result.nfe}, best found at {result.nfe_to_best}, {result.wall_time_s:.3f} s")
        if result.message:
            print(result.message)
    return 0 if result.status not in ("error", "infeasible", "unavailable") else EXIT_QUALITY


def cmd_run(args: argparse.Namespace, argv: list[str]) -> int:
    from .harness import SchedulerError, SweepConfig, run_sweep, stderr_progress
    if args.runs < 1:
        raise UsageError("--runs: must be at least 1")
    if args.budget < 1:
        raise UsageError("--budget: must be at least 1")
    if args.models:
        from .instance import ALL_MODELS
        for model in args.models:
            if model not in ALL_MODELS:
                raise UsageError(f"--models: unknown model {model!r} (expected one of {', '.join(ALL_MODELS)})")
    if args.solvers:
        from .solvers import resolve_solver
        for name in args.solvers:
            try:
                resolve_solver(name)
            except ValueError as exc:
                raise UsageError(f"--solvers: {exc}") from None
    config = SweepConfig(instances=args.instances, out=args.out, models=tuple(args.models) if args.models else None,
                         solvers=tuple(args.solvers) if args.solvers else None, runs=args.runs, seed=args.seed,
                         budget=args.budget, time_limit_s=args.time_limit, milp_max_pairs=args.milp_max_pairs,
                         workers=args.workers, scheduler=args.scheduler, plots=not args.no_plots)
    try:
        outcome = run_sweep(config, command="allocbench " + " ".join(shlex.quote(a) for a in argv),
                            progress=stderr_progress())
    except FileNotFoundError as exc:
        raise UsageError(f"--instances: {exc}") from None
    except SchedulerError as exc:
        raise UsageError(str(exc)) from None
    print(f"allocbench: {outcome.executed} new runs ({outcome.total - outcome.executed} kept from the store); "
          f"report: {outcome.report}", file=sys.stderr)
    for problem in outcome.problems:
        print(f"allocbench: cross-check failed: {problem}", file=sys.stderr)
    if outcome.errors:
        return EXIT_BAD_INPUT
    return EXIT_QUALITY if outcome.problems else 0


def cmd_generate(args: argparse.Namespace) -> int:
    from .generate import write_family
    try:
        paths = write_family(args.family, args.n_uavs, args.n_tasks, args.zones, args.seed, args.count, args.out)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    for path in paths:
        print(path)
    return 0


def cmd_solvers(args: argparse.Namespace) -> int:
    from .solvers import SOLVERS
    width = max(len(name) for name in SOLVERS)
    for spec in SOLVERS.values():
        params = ", ".join(f"{k}={v}" for k, v in spec.params.items()) or "-"
        limit = f"; run uses it up to {spec.max_pairs_in_run} pairs" if spec.max_pairs_in_run else ""
        print(f"{spec.name:<{width}}  {spec.kind:<9}  {spec.summary}{limit}\n{'':<{width}}  {'':<9}  params: {params}")
    return 0


def cmd_check(args: argparse.Namespace) -> int:
    from .quality import check_baseline, write_baseline
    if args.write:
        if not args.instances:
            raise UsageError("check --write: --instances is required")
        path = write_baseline(args.baseline, args.instances, args.solvers, args.runs)
        print(f"allocbench: baseline written to {path}", file=sys.stderr)
        return 0
    try:
        regressions = check_baseline(args.baseline, args.out)
    except (OSError, ValueError, KeyError) as exc:
        raise UsageError(f"{args.baseline}: {exc}") from None
    for line in regressions:
        print(f"allocbench: regression: {line}", file=sys.stderr)
    print(f"allocbench: quality check {'FAILED' if regressions else 'passed'} against {args.baseline}", file=sys.stderr)
    return EXIT_QUALITY if regressions else 0


def cmd_scaling(args: argparse.Namespace, argv: list[str]) -> int:
    from .scaling import run_scaling
    report = run_scaling(sizes=args.sizes, per_size=args.per_size, runs=args.runs, solvers=args.solvers,
                         seed=args.seed, out=args.out, budget=args.budget, workers=args.workers,
                         command="allocbench " + " ".join(shlex.quote(a) for a in argv))
    print(f"allocbench: report: {report}", file=sys.stderr)
    return 0


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        args = build_parser().parse_args(argv)
        if args.command == "run":
            return cmd_run(args, argv)
        if args.command == "scaling":
            return cmd_scaling(args, argv)
        return {"solve": cmd_solve, "matrix": cmd_matrix, "generate": cmd_generate, "check": cmd_check,
                "solvers": cmd_solvers}[args.command](args)
    except UsageError as exc:
        print(f"allocbench: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("allocbench: error: interrupted (finished runs are kept in the store)", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
