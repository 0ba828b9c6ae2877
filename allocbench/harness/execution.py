"""Executing planned runs: in supervised local processes or on a Dask cluster, each flattened to a
record (a failure too), signals deferred, and every finished run kept in the store."""

from __future__ import annotations

import contextlib
import math
import os
import signal
import sys
import threading
import time
from collections import Counter
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field, replace
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from allocbench.api import FAILED_STATUSES
from allocbench.core.failures import describe_failure
from allocbench.core.family import get_family
from allocbench.harness.identity import git_state
from allocbench.harness.planning import RunSpec, _n_tasks
from allocbench.harness.progress import TimeLeft, stderr_progress  # noqa: F401 - stderr_progress: its home of earlier releases
from allocbench.harness.store import ResultStore
from allocbench.solvers import registered, resolve_solver


def prepare_run(spec: RunSpec, data: Any) -> None:
    """Compile or load the numba kernels (and the lazy imports) a run will need, before its clock,
    its time limit and its kill deadline start (:func:`allocbench.solvers.warmup.prepare`); a user's
    callable is never called behind its back."""
    from allocbench.api import solve
    from allocbench.solvers.warmup import prepare
    prepare(registered(spec.solver), spec.problem, solve, _n_tasks(data))


def prepare_in_parent(specs: list[RunSpec], data: dict[str, Any]) -> int:
    """Prepare the compiled solvers (and, for large lap runs, the certificate) once in the parent,
    before the workers are forked from it: they inherit the compiled kernels, so a cold cache is
    compiled once, not once per worker. Only the kernels of the runs to do: the number of (solver,
    family) pairs prepared is returned."""
    from allocbench.certify.certificate import COMPILED_FROM
    seen: set[tuple[str, str, bool]] = set()
    for spec in specs:
        large = get_family(spec.problem).warm_certificate and _n_tasks(data[spec.matrix_hash]) >= COMPILED_FROM
        solver = registered(spec.solver)
        key = (spec.solver, spec.problem, large)
        if key in seen or not (large or (solver is not None and solver.compiled)):
            continue
        seen.add(key)
        prepare_run(spec, data[spec.matrix_hash])
    return len(seen)


def _planned(spec: RunSpec) -> RunSpec:
    """The plan's half of a run's record, with the code it ran under (version, commit)."""
    commit, dirty = git_state()
    from allocbench import __version__
    return replace(spec, version=__version__, commit_id=commit, dirty=dirty)


def _finished() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


def failed_record(spec: RunSpec, status: str, message: str, seconds: float) -> dict[str, Any]:
    """The record of a run that produced no result (the worker died, was killed, or raised)."""
    return replace(_planned(spec), status=status, message=message, seconds=seconds,
                   finished_utc=_finished()).as_dict()


def execute(spec: RunSpec, costs: Any) -> dict[str, Any]:
    """Run one unit and flatten it to a record; an exception becomes a failed run, recorded as data."""
    from allocbench.api import solve
    start = time.perf_counter()
    try:
        result = solve(costs, solver=spec.solver, seed=spec.seed, budget=spec.budget,
                       time_limit_s=spec.time_limit_s)
    except (SystemExit, KeyboardInterrupt) as exc:  # a solver must not end the sweep
        what = f"called sys.exit({exc.code!r})" if isinstance(exc, SystemExit) else "raised KeyboardInterrupt"
        return failed_record(spec, "crashed", f"the solver {what}", time.perf_counter() - start)
    except Exception as exc:  # noqa: BLE001 - failures are data: the sweep goes on
        return failed_record(spec, "error", describe_failure(exc), time.perf_counter() - start)
    return replace(
        _planned(spec), cost=float(result.cost), assignment=list(result.assignment), status=result.status,
        proven=bool(result.proven), nfe=int(result.nfe), nfe_to_best=int(result.nfe_to_best),
        seconds=float(result.wall_time_s), message=result.message, history=[list(p) for p in result.history],
        read_costs=bool(result.read_costs), certificate_s=float(result.certificate_s),
        total=float(result.total), lower_bound=float(result.lower_bound), finished_utc=_finished()).as_dict()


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
    from allocbench.harness.workers import WorkerPool
    with _ONE_RUN_AT_A_TIME:
        git_state()
        prepare_run(spec, data)  # compiled here once per Dask worker: every child inherits the kernels
        with _children_allowed():
            pool = WorkerPool(1, {spec.matrix_hash: data}, execute, failed_record, kill_after, prepare_run,
                              accepts=_accepts)
            return list(pool.map([spec]))[0]


# A Dask worker with several threads ran several of these at once, and one run in about six then hung
# to its deadline (a child forked while another thread prepared or supervised its own). Its runs go one
# at a time instead; a worker's parallelism is its number of processes (dask worker --nworkers N).
_ONE_RUN_AT_A_TIME = threading.Lock()


def kill_after(spec: RunSpec) -> float | None:
    """Seconds after which a run that has not stopped by itself is killed (None: no limit).

    Solvers are told the limit (MILPs stop, heuristics are stopped at their next evaluation), so
    this only catches a run that ignores it; the slack covers model building and imports."""
    return None if spec.time_limit_s is None else 1.5 * spec.time_limit_s + 5.0


class SchedulerError(RuntimeError):
    """The Dask scheduler cannot be used (not installed, not reachable, or lost)."""


DASK_CONNECT_S = 10.0  # the default wait for a scheduler's answer; ALLOCBENCH_DASK_CONNECT_S sets another
DASK_NO_WORKER_NOTICE_S = 20.0


def _dask_connect_s() -> float:
    """How long to wait for a Dask scheduler to answer: ``ALLOCBENCH_DASK_CONNECT_S`` or 10 s."""
    text = os.environ.get("ALLOCBENCH_DASK_CONNECT_S", "").strip()
    if not text:
        return DASK_CONNECT_S
    try:
        seconds = float(text)
    except ValueError:
        seconds = math.nan
    if not (seconds > 0 and math.isfinite(seconds)):
        raise SchedulerError(f"ALLOCBENCH_DASK_CONNECT_S must be a positive number of seconds, got {text!r}")
    return seconds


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
    wait_s = _dask_connect_s()

    def connect() -> None:
        try:
            outcome["client"] = Client(scheduler, timeout=f"{wait_s:g}s")
        except Exception as exc:  # noqa: BLE001 - any failure to connect is one line for the user
            outcome["error"] = exc
    thread = threading.Thread(target=connect, daemon=True)
    thread.start()
    thread.join(wait_s + 5.0)
    if "error" in outcome:
        exc = outcome["error"]
        detail = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise SchedulerError(f"--scheduler: cannot connect to {scheduler}: {detail}") from None
    if "client" not in outcome:
        raise SchedulerError(f"--scheduler: no Dask scheduler answered at {scheduler} within "
                             f"{wait_s + 5:g} s (is it a Dask scheduler?)")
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
            needed = sorted({spec.matrix_hash for spec in specs})
            shared = {key: client.scatter(matrices[key], broadcast=False, hash=False) for key in needed}
            futures = {client.submit(execute_supervised, spec, shared[spec.matrix_hash], pure=False): spec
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
                rerun_failed: bool = False, say: Callable[[str], None] | None = None) -> Execution:
    """Run every spec the store cannot supply, the longest expected first; each record is saved the
    moment it arrives. ``progress(done, total, (seconds_left, 0))`` hears of each
    (:meth:`TimeLeft.remaining`); ``say`` of the compiled kernels prepared before the first run."""
    pending, outcome = split_pending(specs, store.index(), fresh, rerun_failed)
    clock = TimeLeft(pending, matrices, workers if not scheduler else 1, history=store.history())
    pending = clock.order(pending)
    by_key = {spec.run_key: spec for spec in pending}
    if scheduler:
        results = _dask_results(pending, matrices, _dask_client(scheduler), scheduler)
    else:
        from allocbench.harness.workers import WorkerPool
        started = time.perf_counter()
        prepared = prepare_in_parent(pending, matrices)
        if prepared and say is not None:
            say(f"prepared the compiled kernels of {prepared} solver x family pairs in "
                f"{time.perf_counter() - started:.1f} s (before any run; counted in none)")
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
                clock.finished(spec, float(record.get("seconds") or 0.0) + float(record.get("certificate_s") or 0.0),
                               float(record.get("nfe") or 0.0))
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
    from allocbench.api import solve
    from allocbench.solvers.warmup import prepare
    prepare(resolve_solver("random-search"), family, solve, say=lambda text: None)


def _builtin(label: str) -> bool:
    """Whether a run's solver is allocbench's own (a user's callable gets a fresh process per run)."""
    spec = registered(label)
    return spec is not None and spec.builtin
