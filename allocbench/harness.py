"""The harness: plan (instance x model x solver x repetition) runs, derive their seeds, execute them
in supervised local processes or on a Dask cluster, and keep every finished run in the store."""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import signal
import sys
import threading
import time
import zlib
from collections import Counter
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .api import FAILED_STATUSES
from .failures import describe_failure
from .families import problem_data, unreachable_problem  # noqa: F401 - unreachable_problem: its old home
from .family import DEFAULT_FAMILY, get_family
from .identity import code_identity, git_state
from .instance import Instance, InstanceError, load_instance
from .progress import TimeLeft, stderr_progress  # noqa: F401 - stderr_progress: its home of earlier releases
from .solvers import DEFAULT_BUDGET, SOLVERS, registered, resolve_solver
from .solvers.paper_de import CONSTRAINT_HANDLINGS, OPEN_READINGS
from .store import ResultStore, StoreError


@dataclass(frozen=True)
class RunSpec:
    """One picklable unit of work. Its matrix travels separately, once per worker (``matrix_key``)."""

    run_key: str
    instance: str
    instance_hash: str
    matrix_key: str
    path: str
    model: str
    solver: str
    kind: str
    repetition: int
    seed: int
    budget: int
    time_limit_s: float | None
    code_id: str
    params: dict[str, Any] = field(default_factory=dict, compare=False)
    problem: str = DEFAULT_FAMILY


@dataclass
class Plan:
    """What a sweep will do: runs to execute, rows recorded without running, and input errors."""

    specs: list[RunSpec] = field(default_factory=list)
    skipped: list[dict[str, Any]] = field(default_factory=list)
    errors: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    instances: dict[str, Instance] = field(default_factory=dict)
    matrices: dict[tuple[str, str], NDArray[np.float64]] = field(default_factory=dict)
    by_hash: dict[str, Any] = field(default_factory=dict)  # what a worker solves: a matrix, or ProblemData
    data: dict[tuple[str, str], Any] = field(default_factory=dict)  # (instance, model) -> ProblemData
    files: int = 0


def _name_key(text: str) -> int:
    return zlib.crc32(text.encode("utf-8"))


def derive_seed(root_seed: int, instance: str, model: str, solver: str, repetition: int) -> int:
    """The run's seed from (root seed, instance, model, solver, repetition), independent of scheduling.

    ``numpy.random.SeedSequence(root, spawn_key=...)`` keyed by stable hashes of the names, so
    adding an instance or a solver never changes the seeds of the others.
    """
    sequence = np.random.SeedSequence(root_seed, spawn_key=(_name_key(instance), _name_key(model),
                                                             _name_key(solver), repetition))
    return int(sequence.generate_state(1, dtype=np.uint32)[0])


def run_key(instance_hash: str, matrix_hash: str, model: str, solver: str, repetition: int, seed: int,
            budget: int, time_limit_s: float | None, params: dict[str, Any] | None = None) -> str:
    """The store key of a run: the data and settings that determine its result. The code that makes
    it is stored beside the key (``code_id``) and must match too before a stored run is reused."""
    text = json.dumps([instance_hash, matrix_hash, model, solver, repetition, seed, budget, time_limit_s,
                       params or {}], sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:24]


def data_hash(data: Any) -> str:
    """Content hash of what a run solves: the matrix alone for the default family, lap (as before
    families), else the family and every array."""
    if data.family == DEFAULT_FAMILY:
        return matrix_hash(data.costs)
    parts = [data.family, matrix_hash(data.costs)]
    parts += [matrix_hash(np.atleast_2d(a)) for a in (data.weights, data.capacities) if a is not None]
    return hashlib.sha256("/".join(parts).encode()).hexdigest()[:16]


def matrix_hash(costs: NDArray[np.float64]) -> str:
    """Content hash of a cost matrix (shape and every bit of every entry)."""
    data = np.ascontiguousarray(costs, dtype=np.float64)
    return hashlib.sha256(repr(data.shape).encode() + data.tobytes()).hexdigest()[:16]


OUTPUT_MARKER = b'"allocbench_output"'


def is_output_file(path: Path) -> bool:
    """allocbench's own JSON outputs (provenance, baselines) carry a marker in their first bytes."""
    try:
        with path.open("rb") as handle:
            return OUTPUT_MARKER in handle.read(256)
    except OSError:
        return False


def find_instance_files(directory: str | Path) -> list[Path]:
    """Every ``*.json`` instance below ``directory`` (recursively), in a stable order.

    Output folders below it (those holding a ``store.sqlite``) and allocbench's own JSON outputs are
    passed over, so ``--out`` inside ``--instances`` never feeds a report back in as an instance.
    """
    root = Path(directory)
    if root.is_file():
        return [root]
    if not root.is_dir():
        raise FileNotFoundError(f"{root}: no such directory")
    outputs = {p.parent for p in root.rglob("store.sqlite") if p.parent != root}
    return sorted(p for p in root.rglob("*.json") if p.is_file() and not is_output_file(p)
                  and not any(parent in outputs for parent in p.parents))


def file_hash(path: str | Path) -> str:
    """Short content hash of an instance file (an edited file is a new instance to the store)."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()[:16]


PAPER_DE_VARIANTS = OPEN_READINGS  # the name of earlier releases


def plan_runs(files: Iterable[Path], solvers: list[str], runs: int, root_seed: int,
              models: list[str] | None = None, budget: int = DEFAULT_BUDGET,
              time_limit_s: float | None = None, milp_max_pairs: int | None = None,
              clearance: float | None = None, reference_solvers: Iterable[str] = (),
              constrained_solvers: Iterable[str] = ()) -> Plan:
    """Load instances, build their matrices once per model, and list the runs to do.

    ``reference_solvers`` run only on instances with published reference figures (the paper's);
    ``constrained_solvers`` only on problems with capacities (a constraint handling has no
    meaning elsewhere).
    """
    plan = Plan()
    specs = [resolve_solver(name) for name in solvers]
    extra = [resolve_solver(name) for name in reference_solvers]
    constrained = [resolve_solver(name) for name in constrained_solvers]
    identities = {spec.name: code_identity(spec) for spec in specs + extra + constrained}
    for path in files:
        plan.files += 1
        try:
            instance = load_instance(path)
        except InstanceError as exc:
            plan.errors.append(str(exc))
            continue
        if instance.name in plan.instances:
            plan.errors.append(f"{path}: name: instance name {instance.name!r} is already used by "
                               f"{plan.instances[instance.name].path}")
            continue
        plan.instances[instance.name] = instance
        digest = file_hash(path)
        wanted = [m for m in instance.models if models is None or m in models]
        if models is not None and not wanted:
            plan.notes.append(f"{instance.name}: none of its models {list(instance.models)} was requested")
        for model in wanted:
            try:
                data = problem_data(instance, model, clearance=clearance)
            except ValueError as exc:  # e.g. a point within the clearance of a zone
                plan.errors.append(str(exc))
                continue
            costs = data.costs
            problem = unreachable_problem(instance, model, costs)
            if problem:
                plan.errors.append(problem)
                continue
            costs.setflags(write=False)
            plan.matrices[(instance.name, model)] = costs
            plan.data[(instance.name, model)] = data
            key = data_hash(data)
            plan.by_hash[key] = data
            pairs = costs.shape[0] * costs.shape[1]
            chosen = (specs + (extra if instance.paper_references else [])
                      + (constrained if data.capacities is not None else []))
            for spec in chosen:
                # a skipped pair still has the seed and budget its first run would have had, and spent
                # nothing: its integer columns are filled, so results.csv reads back as integers
                unrun = dict(seed=derive_seed(root_seed, instance.name, model, spec.name, 0),
                             budget=spec.budget or budget, nfe=0, nfe_to_best=0)
                if not spec.supports(data.family):
                    plan.skipped.append(dict(instance=instance.name, model=model, solver=spec.name, kind=spec.kind,
                                             repetition=0, status="skipped", problem=data.family, **unrun,
                                             message=f"{spec.name} does not solve problem {data.family} (it solves: "
                                                     f"{', '.join(spec.families)})"))
                    continue
                limit = spec.max_pairs_in_run if milp_max_pairs is None else milp_max_pairs
                if spec.max_pairs_in_run is not None and limit is not None and pairs > limit:
                    plan.skipped.append(dict(instance=instance.name, model=model, solver=spec.name,
                                             kind=spec.kind, repetition=0, status="skipped", problem=data.family,
                                             **unrun,
                                             message=f"{costs.shape[0]} x {costs.shape[1]} exceeds the "
                                                     f"{limit}-pair limit for this solver in run"))
                    continue
                own_budget = spec.budget or budget
                for rep in range(runs if spec.kind == "heuristic" and not spec.deterministic else 1):
                    seed = derive_seed(root_seed, instance.name, model, spec.name, rep)
                    plan.specs.append(RunSpec(
                        run_key=run_key(digest, key, model, spec.name, rep, seed, own_budget, time_limit_s,
                                        spec.params),
                        instance=instance.name, instance_hash=digest, matrix_key=key, path=str(path), model=model,
                        solver=spec.name, kind=spec.kind, repetition=rep, seed=seed, budget=own_budget,
                        time_limit_s=time_limit_s, code_id=identities[spec.name], params=dict(spec.params),
                        problem=data.family))
    return plan


def _n_tasks(data: Any) -> int:
    """Tasks of what a worker solves: a cost matrix (lap) or ProblemData."""
    return int(np.shape(getattr(data, "costs", data))[1])


def prepare_run(spec: RunSpec, data: Any) -> None:
    """Compile or load the numba kernels (and the lazy imports) a run will need, before its clock,
    its time limit and its kill deadline start (:func:`allocbench.warmup.prepare`); a user's
    callable is never called behind its back."""
    from .api import solve
    from .warmup import prepare
    prepare(registered(spec.solver), spec.problem, solve, _n_tasks(data))


def prepare_in_parent(specs: list[RunSpec], data: dict[str, Any]) -> None:
    """Prepare the compiled solvers (and, for large lap runs, the certificate) once in the parent,
    before the workers are forked from it: they inherit the compiled kernels, so a cold cache is
    compiled once, not once per worker."""
    from .certificate import COMPILED_FROM
    seen: set[tuple[str, str, bool]] = set()
    for spec in specs:
        large = get_family(spec.problem).warm_certificate and _n_tasks(data[spec.matrix_key]) >= COMPILED_FROM
        solver = registered(spec.solver)
        key = (spec.solver, spec.problem, large)
        if key in seen or not (large or (solver is not None and solver.compiled)):
            continue
        seen.add(key)
        prepare_run(spec, data[spec.matrix_key])


def _base_record(spec: RunSpec) -> dict[str, Any]:
    commit, dirty = git_state()
    from . import __version__
    return dict(run_key=spec.run_key, instance=spec.instance, instance_hash=spec.instance_hash,
                matrix_hash=spec.matrix_key, path=spec.path, model=spec.model, solver=spec.solver, kind=spec.kind,
                repetition=spec.repetition, seed=spec.seed, budget=spec.budget, time_limit_s=spec.time_limit_s,
                code_id=spec.code_id, params=spec.params, version=__version__, commit_id=commit, dirty=dirty,
                problem=spec.problem)


def failed_record(spec: RunSpec, status: str, message: str, seconds: float) -> dict[str, Any]:
    """The record of a run that produced no result (the worker died, was killed, or raised)."""
    return {**_base_record(spec), **dict(
        cost=float("inf"), assignment=[], status=status, proven=False, nfe=0, nfe_to_best=0, seconds=seconds,
        message=message, history=[], read_costs=False, certificate_s=0.0,
        finished_utc=datetime.now(timezone.utc).isoformat(timespec="seconds"))}


def execute(spec: RunSpec, costs: Any) -> dict[str, Any]:
    """Run one unit and flatten it to a record; an exception becomes a failed run, recorded as data."""
    from .api import solve
    start = time.perf_counter()
    try:
        result = solve(costs, solver=spec.solver, seed=spec.seed, budget=spec.budget,
                       time_limit_s=spec.time_limit_s)
    except (SystemExit, KeyboardInterrupt) as exc:  # a solver must not end the sweep
        what = f"called sys.exit({exc.code!r})" if isinstance(exc, SystemExit) else "raised KeyboardInterrupt"
        return failed_record(spec, "crashed", f"the solver {what}", time.perf_counter() - start)
    except Exception as exc:  # noqa: BLE001 - failures are data: the sweep goes on
        return failed_record(spec, "error", describe_failure(exc), time.perf_counter() - start)
    message = result.message
    return {**_base_record(spec), **dict(
        cost=float(result.cost), assignment=list(result.assignment), status=result.status,
        proven=bool(result.proven), nfe=int(result.nfe), nfe_to_best=int(result.nfe_to_best),
        seconds=float(result.wall_time_s), message=message, history=[list(point) for point in result.history],
        read_costs=bool(result.read_costs), certificate_s=float(result.certificate_s),
        total=float(result.total), lower_bound=float(result.lower_bound),
        finished_utc=datetime.now(timezone.utc).isoformat(timespec="seconds"))}


def _accepts(spec: RunSpec, record: Any) -> bool:
    """Only this run's record is a record: anything else a solver sends down the pipe is not."""
    return isinstance(record, dict) and record.get("run_key") == spec.run_key


@contextlib.contextmanager
def _children_allowed() -> Iterator[None]:
    """A Dask worker is a daemonic process, which multiprocessing forbids to start children; ours are
    killed with it anyway (PR_SET_PDEATHSIG, and the pool kills them when the run ends)."""
    import multiprocessing
    config = multiprocessing.current_process()._config  # noqa: SLF001 - the only switch multiprocessing has
    daemon = config.get("daemon")
    config["daemon"] = False
    try:
        yield
    finally:
        if daemon is not None:
            config["daemon"] = daemon


def execute_supervised(spec: RunSpec, data: Any) -> dict[str, Any]:
    """One run on a Dask worker, in a child process of its own, as a local worker runs it: a solver
    that kills its process, hangs past its deadline or poisons its interpreter fails this run only,
    and the Dask worker (with the matrix scattered to it) lives on for the next."""
    from .workers import WorkerPool
    git_state()
    prepare_run(spec, data)  # compiled here once per Dask worker: every child inherits the kernels
    with _children_allowed():
        pool = WorkerPool(1, {spec.matrix_key: data}, execute, failed_record, kill_after, prepare_run,
                          accepts=_accepts)
        return list(pool.map([spec]))[0]


def kill_after(spec: RunSpec) -> float | None:
    """Seconds after which a run that has not stopped by itself is killed (None: no limit).

    Solvers are told the limit (MILPs stop, heuristics are stopped at their next evaluation), so
    this only catches a run that ignores it; the slack covers model building and imports."""
    return None if spec.time_limit_s is None else 1.5 * spec.time_limit_s + 5.0


class SchedulerError(RuntimeError):
    """The Dask scheduler cannot be used (not installed, not reachable, or lost)."""


DASK_CONNECT_S = 10.0
DASK_NO_WORKER_NOTICE_S = 20.0


def _dask_client(scheduler: str) -> Any:
    """Connect now, so a bad address is one clear line before any run starts.

    The connection is made in a daemon thread with a hard deadline: a TCP service that accepts but
    never speaks Dask would otherwise hold ``Client`` forever, whatever its own timeout says.
    """
    try:
        from distributed import Client
    except ImportError:
        raise SchedulerError("--scheduler needs dask.distributed: pip install 'allocbench[dask]'") from None
    outcome: dict[str, Any] = {}

    def connect() -> None:
        try:
            outcome["client"] = Client(scheduler, timeout=f"{DASK_CONNECT_S:g}s")
        except Exception as exc:  # noqa: BLE001 - any failure to connect is one line for the user
            outcome["error"] = exc
    thread = threading.Thread(target=connect, daemon=True)
    thread.start()
    thread.join(DASK_CONNECT_S + 5.0)
    if "error" in outcome:
        exc = outcome["error"]
        detail = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise SchedulerError(f"--scheduler: cannot connect to {scheduler}: {detail}") from None
    if "client" not in outcome:
        raise SchedulerError(f"--scheduler: no Dask scheduler answered at {scheduler} within "
                             f"{DASK_CONNECT_S + 5:g} s (is it a Dask scheduler?)")
    client = outcome["client"]
    waited = 0.0
    while not client.scheduler_info().get("workers"):
        try:
            client.wait_for_workers(1, timeout=DASK_NO_WORKER_NOTICE_S)
        except (TimeoutError, OSError):
            waited += DASK_NO_WORKER_NOTICE_S
            print(f"allocbench: the Dask scheduler at {scheduler} has no worker after {waited:.0f} s; still "
                  f"waiting (start one with: dask worker {scheduler})", file=sys.stderr, flush=True)
    return client


def _dask_results(specs: list[RunSpec], matrices: dict[str, NDArray[np.float64]],
                  client: Any, scheduler: str) -> Iterator[dict[str, Any]]:
    """Each matrix is scattered once; a run whose worker died is a failed run, but a lost scheduler
    ends the sweep (its cancelled runs are not failures and are not stored)."""
    import logging
    from concurrent.futures import CancelledError

    from distributed import as_completed
    lost = SchedulerError(f"--scheduler: lost the connection to {scheduler}; the finished runs are kept, run "
                          "the same command to resume")
    # distributed's own "lost the connection" tracebacks would repeat our one line, once per task
    names = ["distributed"] + [n for n in logging.root.manager.loggerDict if n.startswith("distributed.")]
    levels = {name: logging.getLogger(name).level for name in names}
    for name in names:
        logging.getLogger(name).setLevel(logging.CRITICAL + 1)
    try:
        with client:
            needed = sorted({spec.matrix_key for spec in specs})
            shared = {key: client.scatter(matrices[key], broadcast=False, hash=False) for key in needed}
            futures = {client.submit(execute_supervised, spec, shared[spec.matrix_key], pure=False): spec
                       for spec in specs}
            for future in as_completed(futures):
                spec = futures[future]
                if future.status == "cancelled" or client.status not in ("running", "connecting"):
                    raise lost
                try:
                    record = future.result()
                except CancelledError:
                    raise lost from None
                except OSError as exc:
                    raise SchedulerError(f"{lost} ({type(exc).__name__})") from None
                except Exception as exc:  # noqa: BLE001 - the worker running this spec died
                    record = failed_record(spec, "crashed", f"the Dask task failed: {type(exc).__name__}: {exc}", 0.0)
                yield record
    finally:
        for name, level in levels.items():
            logging.getLogger(name).setLevel(level)


class SweepInterrupted(Exception):
    """SIGINT or SIGTERM during a sweep; ``stored`` runs are kept in ``store``."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum
        self.stored: int | None = None
        self.store: Path | None = None

    @property
    def exit_code(self) -> int:
        return 128 + self.signum


@contextlib.contextmanager
def interrupts_stop_the_sweep() -> Iterator[None]:
    """The first SIGINT or SIGTERM raises SweepInterrupted (work stops, finished runs stay); a
    second one exits at once."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    watched = (signal.SIGINT, signal.SIGTERM)
    previous = {sig: signal.getsignal(sig) for sig in watched}

    def first(signum: int, frame: Any) -> None:
        for sig in watched:
            signal.signal(sig, lambda again, _frame: os._exit(128 + again))
        raise SweepInterrupted(signum)
    for sig in watched:
        signal.signal(sig, first)
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


@contextlib.contextmanager
def _signals_deferred() -> Iterator[None]:
    """Hold SIGINT/SIGTERM while a run is written, so a stored run is whole or absent."""
    watched = {signal.SIGINT, signal.SIGTERM}
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    signal.pthread_sigmask(signal.SIG_BLOCK, watched)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_UNBLOCK, watched)


@dataclass
class Execution:
    """What executing a plan did: runs executed, runs kept from the store, and runs set aside."""

    executed: int = 0
    kept: int = 0
    set_aside: list[str] = field(default_factory=list)


def split_pending(specs: list[RunSpec], stored: dict[str, tuple[str, str]], fresh: bool = False,
                  rerun_failed: bool = False) -> tuple[list[RunSpec], Execution]:
    """Which specs must run: new ones, and stored ones made by other code, or failed (with
    ``rerun_failed``), or all of them (``fresh``). The rest are kept as stored."""
    pending, outcome = [], Execution()
    changed: Counter[str] = Counter()
    failed = fresh_count = 0
    for spec in specs:
        found = stored.get(spec.run_key)
        if found is None:
            pending.append(spec)
        elif fresh:
            fresh_count += 1
            pending.append(spec)
        elif found[0] != spec.code_id:
            changed[spec.solver] += 1
            pending.append(spec)
        elif rerun_failed and found[1] in FAILED_STATUSES:
            failed += 1
            pending.append(spec)
        else:
            outcome.kept += 1
    if fresh_count:
        outcome.set_aside.append(f"{fresh_count} stored runs ignored (--fresh)")
    for solver, count in sorted(changed.items()):
        outcome.set_aside.append(f"{count} stored runs of {solver} set aside: made by other code "
                                 "(allocbench version, solver source or parameters differ)")
    if failed:
        outcome.set_aside.append(f"{failed} failed runs rerun (--rerun-failed)")
    return pending, outcome


def execute_all(specs: list[RunSpec], store: ResultStore, matrices: dict[str, NDArray[np.float64]],
                workers: int = 1, scheduler: str | None = None,
                progress: Callable[[int, int, tuple[float, int]], None] | None = None, fresh: bool = False,
                rerun_failed: bool = False) -> Execution:
    """Run every spec the store cannot supply; each record is saved the moment it arrives.
    ``progress(done, total, (seconds_left, untimed_runs))`` hears of each (:meth:`TimeLeft.remaining`)."""
    pending, outcome = split_pending(specs, store.index(), fresh, rerun_failed)
    clock = TimeLeft(pending, matrices, workers if not scheduler else 1)
    by_key = {spec.run_key: spec for spec in pending}
    if scheduler:
        results = _dask_results(pending, matrices, _dask_client(scheduler), scheduler)
    else:
        from .workers import WorkerPool
        prepare_in_parent(pending, matrices)
        git_state()  # asked once here: a worker forked later inherits the answer instead of running git
        users = {label for label in {spec.solver for spec in pending} if not _builtin(label)}
        for family in sorted({spec.problem for spec in pending if spec.solver in users}):
            _warm_finish(family)  # each user run gets a fresh fork: it inherits these imports instead of paying them
        results = WorkerPool(workers, matrices, execute, failed_record, kill_after, prepare_run,
                             isolate=lambda spec: spec.solver in users, accepts=_accepts).map(pending)
    try:
        for count, record in enumerate(results, 1):
            with _signals_deferred():
                store.add(record)
            outcome.executed = count
            spec = by_key.get(record.get("run_key", ""))
            if spec is not None:
                clock.finished(spec, float(record.get("seconds") or 0.0) + float(record.get("certificate_s") or 0.0))
            if progress:
                progress(count, len(pending), clock.remaining())
    finally:
        close = getattr(results, "close", None)
        if close:
            close()
    return outcome


def _warm_finish(family: str) -> None:
    """Import (once, in this process) what checking and certifying a result of ``family`` needs, by
    solving a small problem with a built-in heuristic: a worker forked afterwards does not import
    scipy.optimize again for each user run."""
    from .api import solve
    from .warmup import prepare
    prepare(resolve_solver("random-search"), family, solve, say=lambda text: None)


def _builtin(label: str) -> bool:
    """Whether a run's solver is allocbench's own (a user's callable gets a fresh process per run)."""
    spec = registered(label)
    return spec is not None and spec.builtin


def default_workers() -> int:
    """One worker process per CPU this process may use."""
    from .workers import available_cpus
    return available_cpus()


def default_solvers() -> list[str]:
    """Every registered solver but the adapters of other libraries' optimizers (run when named:
    their evaluations cost 0.05 to 4 ms each, see benchmarks/README.md); `run` limits the MILP ones
    by size."""
    return [name for name, spec in SOLVERS.items() if not spec.requires]


def unavailable_solvers(solvers: list[str]) -> dict[str, str]:
    """An error line for each solver whose libraries are not installed (it gets no runs)."""
    from .solvers.libraries import LIBRARIES_EXTRA
    lines = {}
    for name in solvers:
        spec = registered(name)
        if spec is not None and (missing := spec.missing()):
            lines[name] = (f"--solvers: {spec.name} needs {', '.join(missing)}, which is not installed "
                           f"({LIBRARIES_EXTRA})")
    return lines


@dataclass(frozen=True)
class SweepConfig:
    """A sweep's configuration; the CLI only maps flags onto it."""

    instances: str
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
    solvers = list(config.solvers) if config.solvers else default_solvers()
    try:
        files = find_instance_files(config.instances)
    except FileNotFoundError as exc:
        raise NoInstancesError(f"--instances: {exc}") from None
    if not files:
        raise NoInstancesError(f"--instances: {config.instances} holds no instance files (*.json)")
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


def plan_notes(config: SweepConfig, plan: Plan) -> list[str]:
    """What the sweep will do that a user might not expect, one line each: the open readings it adds,
    requested solvers skipped on a family they do not solve, and the reference of its tests (or why
    it has none)."""
    notes = []
    ran = {s.solver for s in plan.specs}
    readings = sorted(ran & set(OPEN_READINGS))
    if readings:
        cells = len({(s.instance, s.model) for s in plan.specs if s.solver in OPEN_READINGS})
        notes.append(f"also running paper-de's open readings ({', '.join(readings)}) on the {cells} instance x "
                     "models with published figures (--no-open-readings skips them)")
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


def _sweep(config: SweepConfig, command: str, solvers: list[str], files: list[Path],
           progress: Callable[[int, int, Any], None] | None, say: Callable[[str], None]) -> SweepOutcome:
    from .analysis import analyse
    from .identity import provenance
    from .outputs import write_outputs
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
    unavailable = unavailable_solvers(solvers)
    solvers = [name for name in solvers if name not in unavailable]
    plan = plan_runs(files, solvers, config.runs, config.seed,
                     models=list(config.models) if config.models else None, budget=config.budget,
                     time_limit_s=config.time_limit_s, milp_max_pairs=config.milp_max_pairs,
                     clearance=config.clearance,
                     reference_solvers=OPEN_READINGS if config.open_readings and "paper-de" in solvers else (),
                     constrained_solvers=(CONSTRAINT_HANDLINGS if not config.solvers and "paper-de" in solvers
                                          else ()))
    plan.errors.extend(unplanned_solvers(config, solvers, plan))
    plan.errors.extend(unavailable.values())
    for error in plan.errors:
        print(f"allocbench: error: {error}", file=sys.stderr, flush=True)
    for note in plan_notes(config, plan):
        say(note)
    phase_s["plan"], clock = time.perf_counter() - clock, time.perf_counter()
    with ResultStore(store_path) as store:
        execution = execute_all(plan.specs, store, plan.by_hash,
                                workers=config.workers or default_workers(), scheduler=config.scheduler,
                                progress=progress, fresh=config.fresh, rerun_failed=config.rerun_failed)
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
    phase_s["execute"], clock = time.perf_counter() - clock, time.perf_counter()
    say(f"analysing {len(records)} runs ...")
    tables = analyse(records, plan.skipped, plan.instances, plan.matrices, plan.errors, plan.notes,
                     reference=config.reference, data=plan.data)
    phase_s["analyse"], clock = time.perf_counter() - clock, time.perf_counter()
    say(f"writing the report to {out} ...")
    milp_limit = config.milp_max_pairs
    if milp_limit is None:
        limits = [limit for s in solvers if s in SOLVERS and SOLVERS[s].kind == "exact"
                  and (limit := SOLVERS[s].max_pairs_in_run) is not None]
        milp_limit = min(limits) if limits else None
    cfg = dict(instances=config.instances, models=config.models, solvers=solvers, runs=config.runs,
               seed=config.seed, budget=config.budget, time_limit_s=config.time_limit_s,
               milp_max_pairs=milp_limit, workers=config.workers, scheduler=config.scheduler,
               clearance=config.clearance, reference=config.reference, open_readings=config.open_readings)
    prov = provenance(cfg)
    report = write_outputs(out, tables, plan.instances, prov, command, plots=config.plots, say=say)
    with ResultStore(store_path) as store:  # every sweep over this store leaves its provenance
        store.set_meta(f"sweep {prov['utc']}", prov)
    phase_s["render"] = time.perf_counter() - clock
    lost_line = ([f"{lost} planned runs could not be kept in the store {store_path}; the report lacks them"]
                 if lost else [])
    return SweepOutcome(report=report, executed=execution.executed, total=len(plan.specs), errors=plan.errors,
                        problems=tables.problems + lost_line, failures=tables.failure_lines, failed_runs=tables.failed_runs,
                        kept=execution.kept, set_aside=execution.set_aside, phase_s=phase_s,
                        unproven=tables.unproven)


def _set_damaged_store_aside(path: Path) -> None:
    """With --fresh, a store that cannot be opened is renamed, not fatal."""
    if not path.exists():
        return
    try:
        ResultStore(path).close()
    except StoreError:
        stamp = datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%S")
        path.rename(path.with_name(f"{path.name}.damaged-{stamp}"))
