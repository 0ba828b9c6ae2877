"""The harness: plan (instance x model x solver x repetition) runs, derive their seeds, execute them
in supervised local processes or on a Dask cluster, and keep every finished run in the store."""

from __future__ import annotations

import contextlib
import os
import sys
import time
from collections import Counter
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from allocbench.families import unreachable_problem  # noqa: F401 - its old home
from allocbench.harness.execution import (  # noqa: F401 - public
    SchedulerError,
    SweepInterrupted,
    _dask_client,
    execute,
    execute_all,
    interrupts_stop_the_sweep,  # noqa: F401 - public
)
from allocbench.harness.planning import Plan, RunSpec, find_instance_files, plan_runs  # noqa: F401 - RunSpec: public
from allocbench.harness.progress import TimeLeft, stderr_progress  # noqa: F401 - stderr_progress: its home of earlier releases
from allocbench.harness.store import ResultStore, StoreError
from allocbench.solvers import DEFAULT_BUDGET, SOLVERS, registered, resolve_solver
from allocbench.solvers.heuristics.paper_de import CONSTRAINT_HANDLINGS
from allocbench.studies import default_studies


def default_workers() -> int:
    """One worker process per CPU this process may use."""
    from allocbench.harness.workers import available_cpus
    return available_cpus()


def default_solvers() -> list[str]:
    """Every registered solver but the adapters of other libraries' optimizers (run when named:
    their evaluations cost 0.05 to 4 ms each, see benchmarks/README.md); `run` limits the MILP ones
    by size."""
    return [name for name, spec in SOLVERS.items() if not spec.requires]


def unavailable_solvers(solvers: list[str]) -> dict[str, str]:
    """An error line for each solver whose libraries are not installed (it gets no runs)."""
    from allocbench.solvers.libraries.common import LIBRARIES_EXTRA
    lines = {}
    for name in solvers:
        spec = registered(name)
        if spec is not None and (missing := spec.missing()):
            lines[name] = (f"--solvers: {spec.name} needs {', '.join(missing)}, which is not installed "
                           f"({LIBRARIES_EXTRA})")
    return lines


@dataclass(frozen=True)
class SweepConfig:
    """A sweep's configuration; the CLI only maps flags onto it. ``instances`` is a folder (or a
    tuple of folders and files); ``suite`` chooses the solvers when ``solvers`` is not given
    (:mod:`allocbench.studies.suites`)."""

    instances: str | tuple[str, ...]
    out: str = "reports/latest"
    models: tuple[str, ...] | None = None
    solvers: tuple[str, ...] | None = None
    runs: int = 30
    seed: int = 0
    budget: int = DEFAULT_BUDGET
    time_limit_s: float | None = 30.0
    milp_max_pairs: int | None = None
    workers: int = 0  # 0: one per CPU
    scheduler: str | None = None
    plots: bool = True
    fresh: bool = False
    rerun_failed: bool = False
    clearance: float | None = None  # None: each instance's own clearance field
    open_readings: bool = False  # with paper-de: its open readings on the instances with published figures
    reference: str = "paper-de"  # the solver every heuristic is tested against (tests.csv)
    suite: str = "main"

    def as_meta(self) -> dict[str, Any]:
        """The configuration as JSON values (kept in the store, so `allocbench report` can re-plan)."""
        from dataclasses import asdict
        return {key: list(value) if isinstance(value, tuple) else value for key, value in asdict(self).items()}

    @classmethod
    def from_meta(cls, meta: dict[str, Any], out: str) -> SweepConfig:
        """The configuration :meth:`as_meta` kept, for the output folder ``out`` (it may have moved)."""
        from dataclasses import fields
        known = {f.name for f in fields(cls)}
        values = {key: tuple(value) if isinstance(value, list) else value for key, value in meta.items()
                  if key in known}
        return cls(**{**values, "out": out})


@dataclass
class SweepOutcome:
    """What a sweep did: where its report is, how many runs it executed, and what went wrong."""

    report: Path
    executed: int
    total: int
    errors: list[str]
    problems: list[str]
    failures: list[str] = field(default_factory=list)
    failed_runs: int = 0
    kept: int = 0
    set_aside: list[str] = field(default_factory=list)
    phase_s: dict[str, float] = field(default_factory=dict)  # wall time of plan, execute, analyse, render
    unproven: list[str] = field(default_factory=list)  # gap cells beyond the engines: bounds only


class NoInstancesError(ValueError):
    """The --instances folder holds no instance file."""


@contextlib.contextmanager
def output_lock(out: Path) -> Iterator[None]:
    """One sweep at a time per output folder: a second one refuses at once."""
    import fcntl
    try:
        out.mkdir(parents=True, exist_ok=True)
        handle = (out / ".allocbench.lock").open("a+")
    except OSError as exc:
        raise StoreError(f"--out: cannot write into {out}: {exc.strerror or exc}") from None
    try:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.seek(0)
            holder = handle.read().strip() or "another process"
            raise StoreError(f"{out}: another allocbench run ({holder}) is using this output folder; wait for "
                             "it or choose another --out") from None
        handle.seek(0)
        handle.truncate()
        handle.write(f"pid {os.getpid()}")
        handle.flush()
        yield
    finally:
        handle.close()


def run_sweep(config: SweepConfig, command: str = "allocbench run",
              progress: Callable[[int, int, Any], None] | None = None,
              say: Callable[[str], None] | None = None) -> SweepOutcome:
    """Plan, execute (resuming from the store), analyse and render one sweep.

    Raises SweepInterrupted on SIGINT/SIGTERM (inside :func:`interrupts_stop_the_sweep`), at any
    phase, with the number of runs stored; NoInstancesError when there is nothing to run;
    StoreError for a damaged store or a busy output folder.
    """
    say = say or (lambda text: None)
    solvers = sweep_solvers(config)
    files = sweep_files(config)
    out = Path(config.out)
    store_path = out / "store.sqlite"
    with output_lock(out):
        try:
            return _sweep(config, command, solvers, files, progress, say)
        except SweepInterrupted as exc:
            exc.store = store_path
            try:
                with ResultStore(store_path) as store:
                    exc.stored = store.count()
            except StoreError:
                exc.stored = 0
            raise


def sweep_solvers(config: SweepConfig) -> list[str]:
    """The solvers asked for, else the suite's."""
    from allocbench.studies.suites import get_suite
    if config.solvers:
        return list(config.solvers)
    return get_suite(config.suite).solver_names(SOLVERS, default_solvers())


def sweep_files(config: SweepConfig) -> list[Path]:
    """Every instance file of the sweep's folders (and files), each once, in their order."""
    folders = (config.instances,) if isinstance(config.instances, str) else tuple(config.instances)
    files: list[Path] = []
    for folder in folders:
        try:
            found = find_instance_files(folder)
        except FileNotFoundError as exc:
            raise NoInstancesError(f"--instances: {exc}") from None
        if not found:
            raise NoInstancesError(f"--instances: {folder} holds no instance files (*.json)")
        files += [path for path in found if path not in files]
    return files


def plan_notes(config: SweepConfig, plan: Plan) -> list[str]:
    """What the sweep will do that a user might not expect, one line each: the open readings it adds,
    requested solvers skipped on a family they do not solve, and the reference of its tests (or why
    it has none)."""
    notes = []
    ran = {s.solver for s in plan.specs}
    for study in default_studies():
        added = sorted(ran & set(study.extra_solvers))
        if added and study.extra_note is not None:
            cells = len({(s.instance, s.model) for s in plan.specs if s.solver in study.extra_solvers})
            notes.append(study.extra_note(added, cells))
    handlings = sorted(ran & set(CONSTRAINT_HANDLINGS))
    if handlings:
        cells = len({(s.instance, s.model) for s in plan.specs if s.solver in CONSTRAINT_HANDLINGS})
        notes.append(f"also running {', '.join(handlings)} on the {cells} instance x models with capacities, beside "
                     "the penalised default at the same counted budget")
    if config.solvers:
        unfit = Counter(str(r["solver"]) for r in plan.skipped if "does not solve problem" in str(r["message"])
                        and r["solver"] in ran)
        for solver, cells in sorted(unfit.items()):
            notes.append(f"{solver} is skipped on {cells} instance x models of a family it does not solve (a callable "
                         "declares its families with a `families` attribute)")
    if config.reference in ran:
        notes.append(f"every heuristic is tested against {config.reference} (--reference)")
    else:
        notes.append(f"no statistical tests: the reference {config.reference} runs on no instance of this sweep "
                     "(choose one that does with --reference)")
    return notes


def unplanned_solvers(config: SweepConfig, solvers: list[str], plan: Plan) -> list[str]:
    """An error line for each solver the user asked for that runs on no instance of the sweep."""
    if not config.solvers:
        return []
    planned = {s.solver for s in plan.specs}
    lines = []
    for name in solvers:
        spec = resolve_solver(name)
        label = spec.name
        if label in planned:
            continue
        why = sorted({str(r["message"]) for r in plan.skipped if r["solver"] == label})
        lines.append(f"--solvers: {label} runs on no instance of this sweep"
                     + (f": {why[0]}" if why else "") + (f" (and {len(why) - 1} more reasons)" if len(why) > 1 else "")
                     + ("; a callable declares its families with a `families` attribute, e.g. "
                        "fn.families = ('lap', 'gap')" if not spec.builtin else ""))
    return lines


def _plan(config: SweepConfig, solvers: list[str], files: list[Path]) -> tuple[Plan, list[str], dict[str, str]]:
    """The sweep's plan (its input errors included), the solvers it plans, and those not installed."""
    from allocbench.studies.suites import get_suite
    unavailable = unavailable_solvers(solvers)
    solvers = [name for name in solvers if name not in unavailable]
    plan = plan_runs(files, solvers, config.runs, config.seed,
                     models=list(config.models) if config.models else None, budget=config.budget,
                     time_limit_s=config.time_limit_s, milp_max_pairs=config.milp_max_pairs,
                     clearance=config.clearance,
                     extra_runs=[(study.extra_solvers, study.covers) for study in default_studies()
                                 if study.adds_extra is not None and study.covers is not None
                                 and study.adds_extra(config, solvers)],
                     constrained_solvers=(CONSTRAINT_HANDLINGS if not config.solvers and "paper-de" in solvers
                                          else ()),
                     engines=None if config.solvers else get_suite(config.suite).engines,
                     engines_left_out=() if config.solvers else get_suite(config.suite).engines_left_out)
    plan.errors.extend(unplanned_solvers(config, solvers, plan))
    plan.errors.extend(unavailable.values())
    return plan, solvers, unavailable


def _scope(config: SweepConfig, planned: int, missing: int) -> dict[str, Any]:
    """The report's words on what the sweep holds: its suite (unless solvers were named) and the runs
    missing from it."""
    from allocbench.studies.suites import get_suite
    scope: dict[str, Any] = dict(planned=planned, missing=missing)
    if not config.solvers:
        suite = get_suite(config.suite)
        scope.update(suite=suite.name, summary=suite.summary, moved=list(suite.moved))
    return scope


def _sweep(config: SweepConfig, command: str, solvers: list[str], files: list[Path],
           progress: Callable[[int, int, Any], None] | None, say: Callable[[str], None]) -> SweepOutcome:
    out = Path(config.out)
    store_path = out / "store.sqlite"
    phase_s: dict[str, float] = {}
    clock = time.perf_counter()
    if config.scheduler:  # an unusable scheduler is one line before anything else is said or computed
        _dask_client(config.scheduler).close()
    if config.fresh:
        _set_damaged_store_aside(store_path)
    with ResultStore(store_path) as store:  # so is a damaged store
        store.index()
        opened = list(store.notes)  # what opening it did (a store without code identity set aside)
        store.set_meta(SWEEP_META, dict(config=config.as_meta(), command=command))  # for `allocbench report`
    plan, solvers, unavailable = _plan(config, solvers, files)
    for error in plan.errors:
        print(f"allocbench: error: {error}", file=sys.stderr, flush=True)
    for note in plan_notes(config, plan):
        say(note)
    phase_s["plan"], clock = time.perf_counter() - clock, time.perf_counter()
    with ResultStore(store_path) as store:
        execution = execute_all(plan.specs, store, plan.by_hash,
                                workers=config.workers or default_workers(), scheduler=config.scheduler,
                                progress=progress, fresh=config.fresh, rerun_failed=config.rerun_failed,
                                say=say)
        wanted = {spec.run_key: spec.code_id for spec in plan.specs}
        records = store.records(wanted)
        kept = {r["run_key"] for r in records}
        missing = [spec for spec in plan.specs if spec.run_key not in kept]
        if missing:  # deleted or altered under the sweep: the plan, not the store, says what a report holds
            print(f"allocbench: warning: {len(missing)} planned runs are missing from the store or failed its "
                  "checksum after the sweep ran (deleted or altered rows); running them again", file=sys.stderr)
            execute_all(missing, store, plan.by_hash, workers=config.workers or default_workers(),
                        scheduler=config.scheduler, fresh=True)
            records = store.records(wanted)
            kept = {r["run_key"] for r in records}
        lost = sum(spec.run_key not in kept for spec in plan.specs)
        execution.set_aside[:0] = list(dict.fromkeys(opened + store.notes))
    phase_s["execute"] = time.perf_counter() - clock
    tables, report = _render(config, command, solvers, plan, records, say, phase_s, missing=lost)
    lost_line = ([f"{lost} planned runs could not be kept in the store {store_path}; the report lacks them"]
                 if lost else [])
    return SweepOutcome(report=report, executed=execution.executed, total=len(plan.specs), errors=plan.errors,
                        problems=tables.problems + lost_line, failures=tables.failure_lines,
                        failed_runs=tables.failed_runs,
                        kept=execution.kept, set_aside=execution.set_aside, phase_s=phase_s,
                        unproven=tables.unproven)


def _render(config: SweepConfig, command: str, solvers: list[str], plan: Plan, records: list[dict[str, Any]],
            say: Callable[[str], None], phase_s: dict[str, float], missing: int = 0) -> tuple[Any, Path]:
    """Analyse the stored runs of a plan and write the output folder; the tables and report.md's path."""
    from allocbench.analysis.tables import analyse
    from allocbench.harness.identity import provenance
    from allocbench.report.outputs import write_outputs
    out = Path(config.out)
    clock = time.perf_counter()
    say(f"analysing {len(records)} runs ...")
    studies = default_studies()
    tables = analyse(records, plan.skipped, plan.instances, plan.matrices, plan.errors, plan.notes,
                     reference=config.reference, data=plan.data, studies=studies)
    phase_s["analyse"], clock = time.perf_counter() - clock, time.perf_counter()
    say(f"writing the report to {out} ...")
    milp_limit = config.milp_max_pairs
    if milp_limit is None:
        limits = [limit for s in solvers if s in SOLVERS and SOLVERS[s].kind == "exact"
                  and (limit := SOLVERS[s].max_pairs_in_run) is not None]
        milp_limit = min(limits) if limits else None
    instances = config.instances if isinstance(config.instances, str) else list(config.instances)
    cfg = dict(instances=instances, models=config.models, solvers=solvers, runs=config.runs,
               seed=config.seed, budget=config.budget, time_limit_s=config.time_limit_s,
               milp_max_pairs=milp_limit, workers=config.workers, scheduler=config.scheduler,
               clearance=config.clearance, reference=config.reference, open_readings=config.open_readings,
               suite=None if config.solvers else config.suite)
    prov = provenance(cfg)
    prov["scope"] = _scope(config, len(plan.specs), missing)
    report = write_outputs(out, tables, plan.instances, prov, command, plots=config.plots, say=say,
                           studies=studies)
    with ResultStore(out / "store.sqlite") as store:  # every sweep over this store leaves its provenance
        store.set_meta(f"sweep {prov['utc']}", prov)
    phase_s["render"] = time.perf_counter() - clock
    return tables, report


SWEEP_META = "sweep config"  # the store's meta key of the last sweep's configuration and command


class NoSweepError(ValueError):
    """An output folder that holds no store a report can be written from."""


@dataclass
class PartialReport:
    """What `allocbench report` wrote: the report, the runs it holds and those missing."""

    report: Path
    stored: int
    planned: int
    command: str
    problems: list[str] = field(default_factory=list)


def report_from_store(out: str | Path, say: Callable[[str], None] | None = None,
                      plots: bool = True) -> PartialReport:
    """Write OUT's report (report.md and the CSVs) from whatever its store holds, finished or not: the
    sweep is planned again from the configuration its store keeps, and the runs it lacks are counted
    at the report's top. Raises NoSweepError for a folder without such a store, StoreError for a
    damaged one."""
    say = say or (lambda text: None)
    folder = Path(out)
    store_path = folder / "store.sqlite"
    if not store_path.is_file():
        raise NoSweepError(f"OUT: {out}: holds no store.sqlite (not the output folder of allocbench run)")
    with ResultStore(store_path) as store:
        meta = store.meta(SWEEP_META)
    if not isinstance(meta, dict) or not isinstance(meta.get("config"), dict):
        raise NoSweepError(f"OUT: {out}: its store keeps no sweep configuration (written by an allocbench before "
                           "0.3); run its sweep's command again to write the report")
    from dataclasses import replace
    config = replace(SweepConfig.from_meta(meta["config"], str(folder)), plots=plots)
    command = str(meta.get("command") or "allocbench run")
    with output_lock(folder):
        plan, solvers, _ = _plan(config, sweep_solvers(config), sweep_files(config))
        with ResultStore(store_path) as store:
            records = store.records({spec.run_key: spec.code_id for spec in plan.specs})
        missing = len(plan.specs) - len(records)
        tables, report = _render(config, command, solvers, plan, records, say, {}, missing=missing)
    return PartialReport(report=report, stored=len(records), planned=len(plan.specs), command=command,
                         problems=list(tables.problems))


def _set_damaged_store_aside(path: Path) -> None:
    """With --fresh, a store that cannot be opened is renamed, not fatal."""
    if not path.exists():
        return
    try:
        ResultStore(path).close()
    except StoreError:
        stamp = datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%S")
        path.rename(path.with_name(f"{path.name}.damaged-{stamp}"))
