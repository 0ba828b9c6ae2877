"""The `allocbench` command line: run, solve, matrix, generate, check, solvers, scaling (a thin layer over the API);
the verbs that read an output folder (report, compare, export) are :mod:`allocbench.cli_outputs`."""

from __future__ import annotations

import argparse
import json
import math
import os
import shlex
import sys
from pathlib import Path
from typing import Any, Callable

from allocbench.cli_outputs import _check_out, cmd_compare, cmd_export, cmd_report
from allocbench.cli_parser import EXIT_BAD_INPUT, EXIT_QUALITY, PROVE_MAX_PAIRS, UsageError, build_parser  # noqa: F401 - public
from allocbench.core.family import DEFAULT_FAMILY
from allocbench.harness.progress import progress_for, say_for


def _default_model(instance: Any, model: str | None) -> str:
    """--model, else exact when the instance lists it (or lists no models), else its first listed
    model (a held-out instance evaluated only as euclidean is solved as euclidean)."""
    if model is not None:
        return model
    if instance.is_matrix:
        return "matrix"
    return "exact" if "exact" in instance.models else instance.models[0]


def _load(path: str) -> Any:
    from allocbench.instances.instance_file import InstanceError, load_instance
    try:
        return load_instance(path)
    except InstanceError as exc:
        raise UsageError(str(exc)) from None


def _check_model(model: str, where: str) -> None:
    from allocbench.instances.instance_file import ALL_MODELS
    if model not in ALL_MODELS:
        from allocbench.solvers import did_you_mean
        raise UsageError(f"{where}: unknown model {model!r}{did_you_mean(model, ALL_MODELS)} "
                         f"(expected one of {', '.join(ALL_MODELS)})")


def _matrix_for(instance: Any, model: str, clearance: float | None) -> Any:
    from allocbench.instances.cost_matrix import cost_matrix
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
    from allocbench.core.family import get_family
    if result.proven:
        return float(result.cost)
    if data.costs.size > PROVE_MAX_PAIRS or not get_family(data.family).polynomial:
        return None
    from allocbench.api import solve
    reference = solve(data)
    return float(reference.cost) if reference.proven else None


def cmd_solve(args: argparse.Namespace) -> int:
    from allocbench.api import FAILED_STATUSES, solve
    from allocbench.core.family import get_family
    from allocbench.families import problem_data, unreachable_problem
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
        if family.solution_length is not None:  # routing: each UAV's tour, tasks in flying order
            tours, current = [], []
            for entry in result.assignment:
                if entry is None:
                    tours.append(current)
                    current = []
                else:
                    current.append(entry + offset)
            skipped = f"; skipped: [{' '.join(map(str, current))}]" if current else ""  # after the last separator
            print("tours (1-based tasks in flying order): "
                  + "; ".join(f"UAV {i + 1}: [{' '.join(map(str, tour))}]" for i, tour in enumerate(tours)) + skipped)
        elif family.per_task:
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
    from allocbench.core.family import get_family
    from allocbench.solvers import resolve_solver
    try:
        return resolve_solver(get_family(family).default_exact if name is None else name)
    except ValueError as exc:
        raise UsageError(str(exc)) from None


def _solver_failed(solver: str, exc: BaseException) -> int:
    from allocbench.core.failures import describe_failure
    print(f"allocbench: the run failed: {solver} raised {describe_failure(exc)}", file=sys.stderr)
    return EXIT_QUALITY


def _workers(requested: int) -> int:
    from allocbench.harness.workers import available_cpus
    cpus = available_cpus()
    if requested > cpus:
        print(f"allocbench: --workers {requested} capped at the {cpus} CPUs available", file=sys.stderr)
    return min(requested, cpus) if requested else 0


def _reference(name: str) -> str:
    """The canonical label of the --reference heuristic; an unknown or exact solver is a usage error."""
    from allocbench.solvers import resolve_solver
    try:
        spec = resolve_solver(name)
    except ValueError as exc:
        raise UsageError(f"--reference: {exc}") from None
    if spec.kind != "heuristic":
        raise UsageError(f"--reference: {spec.name} is an exact solver; the tests compare heuristics against a "
                         "heuristic (default paper-de)")
    return spec.name


def _run_time_limit(args: argparse.Namespace) -> float:
    """`run --time-limit`, else its suite's."""
    if args.time_limit is not None:
        return float(args.time_limit)
    from allocbench.studies.suites import get_suite
    return get_suite(args.suite).time_limit_s


def cmd_run(args: argparse.Namespace, argv: list[str]) -> int:
    from allocbench.harness.store import StoreError
    from allocbench.harness.sweep import (
        NoInstancesError,
        SchedulerError,
        SweepConfig,
        SweepInterrupted,
        interrupts_stop_the_sweep,
        run_sweep,
    )
    for model in args.models or []:
        _check_model(model, "--models")
    if args.solvers:
        from allocbench.solvers import resolve_solver
        for name in args.solvers:
            try:
                resolve_solver(name)
            except ValueError as exc:
                raise UsageError(f"--solvers: {exc}") from None
    reference = _reference(args.reference)
    _check_out(args.out)
    config = SweepConfig(instances=args.instances[0] if len(args.instances) == 1 else tuple(args.instances),
                         out=args.out, suite=args.suite, models=tuple(args.models) if args.models else None,
                         solvers=tuple(args.solvers) if args.solvers else None, runs=args.runs, seed=args.seed,
                         budget=args.budget, time_limit_s=_run_time_limit(args), milp_max_pairs=args.milp_max_pairs,
                         workers=_workers(args.workers), scheduler=args.scheduler, plots=not args.no_plots,
                         fresh=args.fresh, rerun_failed=args.rerun_failed, clearance=args.clearance,
                         reference=reference,
                         open_readings=(args.open_readings if args.open_readings is not None
                                        else not args.solvers and args.suite == "main"))
    progress = progress_for(args.quiet)
    try:
        with interrupts_stop_the_sweep():
            outcome = run_sweep(config, command="allocbench " + " ".join(shlex.quote(a) for a in argv),
                                progress=progress, say=say_for(args.quiet, progress))
    except SweepInterrupted as exc:
        getattr(progress, "close", lambda: None)()  # the bar is not drawn again after the message
        stored = f"{exc.stored} runs are stored in {exc.store}" if exc.store else "no run had started"
        partial = (f"; `allocbench report {shlex.quote(args.out)}` writes the report of those so far"
                   if exc.store and exc.stored else "")
        print(f"allocbench: interrupted ({exc}): {stored}; run the same command to resume{partial}", file=sys.stderr)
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
        runs = "1 run" if outcome.failed_runs == 1 else f"{outcome.failed_runs} runs"
        print(f"allocbench: {runs} failed (see Failures in {outcome.report}):", file=sys.stderr)
        for line in outcome.failures[:10]:
            print(f"allocbench:   {line}", file=sys.stderr)
        if len(outcome.failures) > 10:
            print(f"allocbench:   ... and {len(outcome.failures) - 10} more solver x cell pairs", file=sys.stderr)
    if outcome.errors:
        return EXIT_BAD_INPUT
    return EXIT_QUALITY if outcome.problems or outcome.failed_runs else 0


def cmd_generate(args: argparse.Namespace) -> int:
    from allocbench.instances.generate import write_layout
    if Path(args.out).exists() and not Path(args.out).is_dir():
        raise UsageError(f"--out: {args.out} is a file, not a folder")
    return _print_written(lambda: write_layout(
        args.layout, args.n_uavs, args.n_tasks, args.zones, args.seed, args.count, args.out, side=args.field,
        radius=(args.radius[0], args.radius[1]), problem=args.problem, tightness=args.tightness,
        objective=args.objective), "--out", args.out)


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
    from allocbench.instances.orlib import convert_gap_path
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


def cmd_convert_tsplib(args: argparse.Namespace) -> int:
    from allocbench.instances.tsplib import write_min_max_mtsp
    if not Path(args.file).is_file():
        raise UsageError(f"{args.file}: no such file")
    if Path(args.to).exists() and not Path(args.to).is_dir():
        raise UsageError(f"--to: {args.to} is a file, not a folder")
    return _print_written(lambda: [write_min_max_mtsp(args.file, args.salesmen, args.to, args.depot)], "--to", args.to)


def cmd_solvers(args: argparse.Namespace) -> int:
    from allocbench.solvers import SOLVERS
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


def cmd_check(args: argparse.Namespace) -> int:
    from allocbench.harness.quality import check_baseline, write_baseline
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
    from allocbench.harness.store import StoreError
    from allocbench.harness.sweep import SweepInterrupted, interrupts_stop_the_sweep
    from allocbench.scaling import run_scaling
    _check_out(args.out)
    try:
        with interrupts_stop_the_sweep():
            report = run_scaling(sizes=args.sizes, per_size=args.per_size, runs=args.runs, solvers=args.solvers,
                                 seed=args.seed, out=args.out, budget=args.budget, workers=_workers(args.workers),
                                 time_limit_s=args.time_limit, zones=args.zones,
                                 command="allocbench " + " ".join(shlex.quote(a) for a in argv),
                                 progress=progress_for(args.quiet, "allocbench scaling"), say=say_for(args.quiet))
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
        return {"solve": cmd_solve, "matrix": cmd_matrix, "generate": cmd_generate, "convert-gap": cmd_convert_gap,
                "convert-tsplib": cmd_convert_tsplib,
                "check": cmd_check, "report": cmd_report,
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
