"""The numba kernels a run uses: compiled (or loaded from numba's cache) before any clock starts.

A kernel's first compile can take minutes on a busy machine. Counted against a run it would stop
the run early (``time_limit`` after a few evaluations) or get it killed, so a result would depend on
the state of the cache and the speed of the machine. :func:`prepare` therefore solves a small
problem of the run's family with the run's solver once per process, before the run's problem (and
its deadline) exists; a compile is said on stderr with its duration. Where a kernel cannot be
compiled, every compiled path is switched off in this process (:mod:`allocbench.core.compiled`) and the
numpy paths run instead (they make the same runs, bit for bit: tested per kernel); a warning says so.
"""

from __future__ import annotations

import sys
import threading
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from allocbench.core.compiled import switch_off, switched_off
from allocbench.core.family import get_family

_READY: set[tuple[str, str]] = set()  # (solver label, family) pairs prepared in this process
_CERTIFICATE_READY: list[bool] = []
SAY_AFTER_S = 3.0  # a preparation still going after this long is said on stderr (a cache load takes ~1 s)


def _stderr(text: str) -> None:
    print(f"allocbench: {text}", file=sys.stderr, flush=True)


def _is_numba_error(exc: BaseException) -> bool:
    return any(cls.__module__.split(".")[0] == "numba" for cls in type(exc).__mro__)


def _cache_misses() -> int:
    """Kernels numba compiled (rather than loaded from its cache) in this process so far."""
    total = 0
    for name, module in list(sys.modules.items()):
        if not name.startswith("allocbench.") or module is None:
            continue
        for value in list(vars(module).values()):
            stats = getattr(value, "stats", None)
            if stats is not None and hasattr(value, "py_func"):
                total += sum(getattr(stats, "cache_misses", {}).values())
    return total


def _small_problem(family: str) -> dict[str, Any]:
    """A small feasible problem of ``family``, large enough that every compiled loop runs."""
    rng = np.random.default_rng(20261217)
    spec = get_family(family)
    if spec.sample is not None:
        return spec.sample(rng)
    return dict(costs=rng.uniform(1.0, 10.0, (6, 6)), problem=family)


_COMPILING = "compiling or loading its numba kernels"


def _timed(what: str, work: Callable[[], None], say: Callable[[str], None], doing: str = _COMPILING) -> None:
    """Run ``work``; say that it is happening once it takes longer than SAY_AFTER_S, and how long it
    took whenever numba compiled a kernel (a cache load that quick goes unsaid)."""
    misses = _cache_misses()
    said = threading.Event()

    def announce() -> None:
        said.set()
        say(f"preparing {what}: {doing} (once per process; not counted in any run's time) ...")
    timer = threading.Timer(SAY_AFTER_S, announce)
    timer.daemon = True
    start = time.perf_counter()
    timer.start()
    try:
        work()
    finally:
        timer.cancel()
    compiled = _cache_misses() - misses
    if said.is_set() or compiled:
        how = (f" (compiled {compiled} kernel{'s' * (compiled != 1)})" if compiled
               else " (loaded from numba's cache)" if doing == _COMPILING else "")
        say(f"{what} ready after {time.perf_counter() - start:.1f} s{how}")


def prepare(solver: Any, family: str, solve: Callable[..., Any], n_tasks: int = 0,
            say: Callable[[str], None] | None = None) -> None:
    """Compile (or load) what a run of ``solver`` on ``family`` will compile, before its clock starts.

    ``solver`` is a :class:`allocbench.solvers.SolverSpec`, or None for a user's callable, which is
    never called behind its back. ``solve`` is :func:`allocbench.api.solve` (given by its caller:
    the API calls this before every solve). Once per process and (solver, family); lap runs with
    at least :data:`allocbench.certify.certificate.COMPILED_FROM` tasks also prepare the certificate's kernel.
    """
    say = say or _stderr
    if getattr(solver, "builtin", False) and (solver.name, family) not in _READY:
        _READY.add((solver.name, family))
        requires = getattr(solver, "requires", ())
        _timed(f"{solver.name} for {family}", lambda: _warm_solve(solver, family, say, solve), say,
               f"importing {', '.join(requires)}" if requires else _COMPILING)
    from allocbench.certify.certificate import COMPILED_FROM
    if get_family(family).warm_certificate and n_tasks >= COMPILED_FROM and not _CERTIFICATE_READY:
        _CERTIFICATE_READY.append(True)
        _timed("the certificate", lambda: _warm_certificate(say), say)


def _warm_solve(solver: Any, family: str, say: Callable[[str], None], solve: Callable[..., Any]) -> None:
    import warnings
    for attempt in range(2):
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                # a solver that runs for a wall time (OR-Tools routing) is warmed for a moment, not its run's time
                name, params = (solver.name.split("[", 1)[0], {"seconds": 0.05}) if "seconds" in solver.params \
                    else (solver.name, None)
                solve(**_small_problem(family), solver=name, params=params, seed=0, budget=2_000)
            return
        except Exception as exc:  # noqa: BLE001 - the real run records whatever else goes wrong
            if attempt or not _is_numba_error(exc) or switched_off():
                return
            from allocbench.core.failures import first_line
            switch_off(f"numba could not compile {solver.name}'s kernels ({first_line(exc)})")
            say(f"warning: {switched_off()}; running the numpy paths in this process (the same runs, slower)")


def _warm_certificate(say: Callable[[str], None]) -> None:
    from scipy.optimize import linear_sum_assignment

    from allocbench.certify.certificate import potentials
    costs = np.random.default_rng(1).uniform(1.0, 10.0, (12, 12))  # an optimum whose search runs every kernel
    try:
        potentials(costs, tuple(int(j) for j in linear_sum_assignment(costs)[1]), compiled=True)
    except Exception as exc:  # noqa: BLE001 - numpy rounds find the same potentials
        if _is_numba_error(exc):
            switch_off(f"numba could not compile the certificate's kernel ({type(exc).__name__})")
            say(f"warning: {switched_off()}; running the numpy paths in this process (the same results, slower)")
