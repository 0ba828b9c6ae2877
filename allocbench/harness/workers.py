"""Supervised worker processes: each run executes in a child that is replaced when it dies or overruns.

A solver may crash its process (``os._exit``, a segfault), exit, or hang; the parent notices through
the process sentinel or the run's deadline, records the run as failed and starts a fresh worker, so
the sweep always reaches its end. Workers are forked after every matrix is built, so each child
reads the parent's matrices, copy-on-write; only the run's spec crosses the pipe.

A run's deadline starts when its worker says it is ready: ``prepare(spec, matrix)`` (compiling or
loading the solver's numba kernels) runs first, under its own, longer deadline, so a slow first
compile is never charged to a run, and a worker killed while preparing says so.
"""

from __future__ import annotations

import contextlib
import ctypes
import multiprocessing
import os
import signal
import sys
import time
from collections import deque
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from multiprocessing.connection import Connection, wait
from typing import Any

import numpy as np
from numpy.typing import NDArray

PREPARE_LIMIT_S = 1800.0  # a compile this slow is a broken machine, not a busy one
_POLL_S = 0.2


def _die_with_parent() -> None:
    """Linux: SIGKILL this process when its parent dies, so a killed sweep leaves no orphans."""
    try:
        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        libc.prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):  # pragma: no cover - not Linux
        pass


def _fresh_highs_scheduler() -> None:
    """HiGHS keeps one global task scheduler per process. A fork of a process that has solved with
    highspy inherits it without its threads, and the child's first HiGHS solve waits for them forever:
    start the child's own (the parent's process, such as a script that called solve before run_sweep,
    is left as it is)."""
    highspy = sys.modules.get("highspy")
    if highspy is not None:
        with contextlib.suppress(Exception):  # an older highspy without the call: nothing to reset
            highspy.Highs.resetGlobalScheduler(False)


def _worker_main(conn: Connection, execute: Callable[[Any, NDArray[np.float64]], dict[str, Any]],
                 prepare: Callable[[Any, Any], None] | None, matrices: dict[str, Any]) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)   # the parent decides what an interrupt means
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    _die_with_parent()
    _fresh_highs_scheduler()
    with contextlib.suppress(OSError):
        os.setpgrp()  # its own group: what a solver spawns is killed with the worker
    # a worker writes nothing to stdout; a process a solver spawns must not hold the sweep's stdout open
    with contextlib.suppress(OSError):
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, 1)
        os.close(devnull)
    while True:
        try:
            spec = conn.recv()
        except (EOFError, OSError):
            return
        if spec is None:
            return
        matrix = matrices[spec.matrix_hash]  # the parent's, inherited by the fork
        if prepare is not None:
            try:
                prepare(spec, matrix)
            except Exception:  # noqa: BLE001 - the run itself records whatever goes wrong
                pass
            conn.send(_READY)
        conn.send(execute(spec, matrix))


_READY = "ready"  # a worker's word that its run starts now


@dataclass
class _Worker:
    process: Any
    conn: Connection
    spec: Any = None
    deadline: float | None = None
    started: float = 0.0
    preparing: bool = False


def describe_exit(code: int | None) -> str:
    """'exited with code 7' or 'was killed by signal SIGSEGV' for a child's exit code."""
    if code is None:
        return "stopped"
    if code < 0:
        try:
            name = signal.Signals(-code).name
        except ValueError:
            name = str(-code)
        return f"was killed by signal {name}"
    return f"exited with code {code}"


class WorkerPool:
    """Run specs in ``workers`` supervised child processes; yields one record per spec.

    ``execute(spec, matrix)`` runs in the child. ``failed(spec, status, message, seconds)`` builds
    the record of a run whose worker died (status ``crashed``) or passed its deadline (``timeout``).
    ``kill_after(spec)`` gives the seconds after which a run is killed, or None for no limit; with
    ``prepare``, they count from the worker's word that its preparation is done. A worker that ran
    a spec for which ``isolate(spec)`` holds (a user's callable) is replaced after that run, so no
    later run inherits what it changed in its process; what a worker sends that ``accepts(spec,
    record)`` refuses is not a record: the run is failed and the worker replaced.
    """

    def __init__(self, workers: int, matrices: dict[str, NDArray[np.float64]],
                 execute: Callable[[Any, NDArray[np.float64]], dict[str, Any]],
                 failed: Callable[[Any, str, str, float], dict[str, Any]],
                 kill_after: Callable[[Any], float | None],
                 prepare: Callable[[Any, Any], None] | None = None,
                 isolate: Callable[[Any], bool] | None = None,
                 accepts: Callable[[Any, Any], bool] | None = None) -> None:
        self.size = max(1, workers)
        self.matrices = matrices
        self.execute = execute
        self.failed = failed
        self.kill_after = kill_after
        self.prepare = prepare
        self.isolate = isolate or (lambda spec: False)
        self.accepts = accepts or (lambda spec, record: True)
        self._context = multiprocessing.get_context("fork")  # children inherit registered solvers
        self._workers: list[_Worker] = []

    def _start(self) -> _Worker:
        parent, child = self._context.Pipe()
        process = self._context.Process(target=_worker_main, args=(child, self.execute, self.prepare, self.matrices),
                                        daemon=True)
        process.start()
        child.close()
        return _Worker(process, parent)

    def _assign(self, worker: _Worker, spec: Any) -> None:
        worker.spec, worker.started = spec, time.monotonic()
        worker.preparing = self.prepare is not None
        self._set_deadline(worker)
        worker.conn.send(spec)

    def _set_deadline(self, worker: _Worker) -> None:
        limit = PREPARE_LIMIT_S if worker.preparing else self.kill_after(worker.spec)
        worker.deadline = None if limit is None else worker.started + limit

    def _replace(self, worker: _Worker) -> None:
        self._kill(worker)
        self._workers[self._workers.index(worker)] = self._start()

    @staticmethod
    def _kill(worker: _Worker) -> None:
        pid = worker.process.pid
        if worker.process.is_alive():
            worker.process.kill()
        worker.process.join(timeout=5)
        if pid:
            with contextlib.suppress(OSError):
                os.killpg(pid, signal.SIGKILL)  # what its solver spawned (same group) goes with it
        worker.conn.close()

    def map(self, specs: list[Any]) -> Iterator[dict[str, Any]]:
        queue = deque(specs)
        try:
            self._workers = [self._start() for _ in range(min(self.size, len(queue)))]
            while True:
                for worker in list(self._workers):
                    if worker.spec is None and queue:
                        spec = queue.popleft()
                        try:
                            self._assign(worker, spec)
                        except OSError:  # it died between runs: a fresh worker takes the run
                            self._replace(worker)
                            queue.appendleft(spec)
                busy = [w for w in self._workers if w.spec is not None]
                if not busy:
                    return
                wait([w.conn for w in busy] + [w.process.sentinel for w in busy], timeout=_POLL_S)
                for worker in busy:
                    yield from self._collect(worker)
        finally:
            for worker in self._workers:
                self._kill(worker)
            self._workers = []

    def _collect(self, worker: _Worker) -> Iterator[dict[str, Any]]:
        spec = worker.spec
        try:
            while worker.conn.poll():
                record = worker.conn.recv()
                if worker.preparing and record == _READY:  # the run starts now: so does its deadline
                    worker.preparing, worker.started = False, time.monotonic()
                    self._set_deadline(worker)
                    continue
                if not self.accepts(spec, record):
                    self._replace(worker)
                    yield self.failed(spec, "crashed", "the worker sent something that is not this run's record "
                                                       f"({type(record).__name__}); the worker was replaced",
                                      time.monotonic() - worker.started)
                    return
                worker.spec = None
                if self.isolate(spec):
                    self._replace(worker)
                yield record
                return
        except (EOFError, OSError):
            pass
        elapsed = time.monotonic() - worker.started
        if not worker.process.is_alive():
            worker.process.join(timeout=1)
            message = f"the solver's worker process {describe_exit(worker.process.exitcode)}"
            self._replace(worker)
            yield self.failed(spec, "crashed", message, elapsed)
        elif worker.deadline is not None and time.monotonic() > worker.deadline:
            preparing = worker.preparing
            self._replace(worker)
            if preparing:
                yield self.failed(spec, "timeout", f"killed after {elapsed:.0f} s while preparing the solver "
                                                   "(compiling its kernels), before the run started", 0.0)
            else:
                yield self.failed(spec, "timeout", f"killed after {elapsed:.0f} s: the run (not a compile) passed "
                                                   "its time limit without stopping", elapsed)


def available_cpus() -> int:
    """CPUs this process may run on (the affinity mask, not the machine's count)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1
