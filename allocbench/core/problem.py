"""The problem a solver sees: its family, read-only data, and an `evaluate` that the harness counts.

As in COCO and IOHprofiler, the problem (not the solver) counts evaluations: every call of
:meth:`Problem.evaluate` or :meth:`Problem.evaluate_many` costs one evaluation per assignment, the
harness keeps the best-so-far history itself, and a solver that asks for more than its budget is
stopped by :class:`BudgetExhausted` after the last evaluation the budget allows. A solver that reads
``costs`` directly (a greedy rule, a delta-evaluating local search) declares how it charges that
work through :meth:`Problem.charge`; reading ``costs`` is itself recorded, so the report can mark
runs whose solver looked at the matrix outside the counted interface.
"""

from __future__ import annotations

import contextlib
import math
import mmap
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from allocbench.core.family import CAPACITY_RTOL, DEFAULT_FAMILY, Evaluator, ProblemData, entries, get_family

__all__ = ["CAPACITY_RTOL", "DEFAULT_BUDGET", "BudgetExhausted", "EvaluationLog", "Problem", "TimeLimitReached",
           "as_assignment", "as_task_array", "private_copy"]

DEFAULT_BUDGET = 20_000  # Np 100 x G 200, as in the paper
_RTOL = 1e-9  # fractional charges are summed in floating point: compare within this share of the budget
_PLAIN_PAGES_BYTES = 1 << 24  # from 16 MiB (n = 1449 square) the private copy is mapped


def private_copy(values: ArrayLike) -> NDArray[np.float64]:
    """A writeable float64 copy of ``values`` that nothing else holds.

    A large one goes in an anonymous memory map instead of numpy's allocator. numpy advises the
    kernel to back large arrays with huge pages, and assembling those can stall the first touch of
    a fresh 200 MB array right after a large solve has freed memory; a mapped copy does not wait
    for them, and LSA runs on it as fast as on the caller's matrix. ``python
    benchmarks/bench_private_copy.py`` measures both (benchmarks/README.md, the certificate
    section)."""
    source = np.asarray(values, dtype=float)
    if source.nbytes < _PLAIN_PAGES_BYTES:
        # from nested lists numpy has just built a new array; anything else may share its memory
        return source if isinstance(values, (list, tuple)) else np.array(source)
    # MAP_POPULATE (Linux) maps every page at once instead of faulting them in one by one: half the time
    pages = mmap.mmap(-1, source.nbytes, flags=mmap.MAP_PRIVATE | getattr(mmap, "MAP_POPULATE", 0))
    copy = np.frombuffer(pages, dtype=np.float64).reshape(source.shape)
    copy[...] = source
    return copy


class BudgetExhausted(Exception):
    """Raised by the problem when a solver asks for evaluations beyond its budget (a clean stop)."""


class TimeLimitReached(BudgetExhausted):
    """Raised by the problem when the run's wall-time limit has passed (a clean stop)."""


@dataclass
class EvaluationLog:
    """What the harness records of one run: evaluations used, the best so far and its history."""

    budget: float
    deadline: float | None = None          # time.perf_counter() value, or None
    used: float = 0.0
    best_cost: float = math.inf            # the best feasible cost seen
    best_value: float = math.inf           # the best penalised value seen (feasible or not)
    best_tasks: NDArray[np.int64] | None = None
    best_total: float = math.inf           # bottleneck: the total of the best, its tie-breaker
    nfe_to_best: float = 0.0
    history: list[tuple[int, float, float]] = field(default_factory=list)  # (evaluations, best, seconds)
    started: float = field(default_factory=time.perf_counter)
    read_costs: bool = False

    @property
    def tolerance(self) -> float:
        return _RTOL * max(1.0, self.budget)

    @property
    def nfe(self) -> int:
        return int(math.ceil(self.used - self.tolerance)) if self.used > 0 else 0


class Problem:
    """One instance of a problem family as a solver sees it.

    The family (:class:`allocbench.Family`, by its registered name) says what an assignment is and
    how it scores; the built-in ones are

    * ``"lap"``: each UAV at most one task, each task at most one UAV, and ``min(n_uavs, n_tasks)``
      pairs served; minimise the total cost. An assignment is a sequence of length ``n_uavs``
      holding the 0-based task of each UAV, or ``-1`` (``None``) for a UAV left idle.
    * ``"bottleneck"``: the same assignments; :meth:`evaluate` returns the longest single flight
      (the largest cost used), and the harness breaks ties in it by the least total.
    * ``"gap"``: every task flown by exactly one UAV, a UAV may fly several; task j on UAV i costs
      ``costs[i, j]`` and uses ``weights[i, j]`` of UAV i's ``capacities[i]``. An assignment is a
      sequence of length ``n_tasks`` holding the 0-based UAV of each task. :meth:`evaluate` returns
      the total cost of a feasible one; an assignment that overloads a UAV scores
      ``penalty * (1 + overload / sum(capacities))`` on top of its cost, so every infeasible
      assignment is worse than every feasible one, and less overload is better.

    Parameters
    ----------
    costs : array_like
        ``n_uavs x n_tasks``, ``inf`` for a forbidden pair. The solver gets a read-only view.
    budget : int
        Evaluations the solver may spend.
    time_limit_s : float, optional
        Wall time the run may take; past it the next evaluation stops the solver.
    family : str
        A registered family's name (default ``"lap"``).
    params : dict, optional
        The solver's parameters for this run.
    weights, capacities : array_like, optional
        ``gap``: ``n_uavs x n_tasks`` weights (``inf`` where forbidden) and ``n_uavs`` capacities.
        :meth:`from_data` builds a problem from a :class:`allocbench.ProblemData`.
    extra : optional
        A family's own frozen data (``routing``: its
        :class:`allocbench.families.routing_tours.RoutingData`); reading it is recorded like ``costs``.
    """

    def __init__(self, costs: ArrayLike, budget: int = DEFAULT_BUDGET, time_limit_s: float | None = None,
                 family: str = DEFAULT_FAMILY, params: dict[str, Any] | None = None, weights: ArrayLike | None = None,
                 capacities: ArrayLike | None = None, extra: Any = None) -> None:
        matrix = private_copy(costs)  # nothing a solver does reaches the caller
        if matrix.ndim != 2:
            raise ValueError(f"costs must be a 2-D matrix, got shape {matrix.shape}")
        matrix.setflags(write=False)
        spec = get_family(family)
        if (weights is None) != (capacities is None):
            raise ValueError("give both weights and capacities, or neither")
        load: NDArray[np.float64] | None = None
        budgets: NDArray[np.float64] | None = None
        if weights is not None:
            load = np.array(weights, dtype=float)
            budgets = np.array(capacities, dtype=float).ravel()
            if load.shape != matrix.shape or budgets.shape != (matrix.shape[0],):
                raise ValueError(f"{family}: weights must be {matrix.shape} and capacities ({matrix.shape[0]},), got "
                                 f"{load.shape} and {budgets.shape}")
            load.setflags(write=False)
            budgets.setflags(write=False)
        if spec.arrays and load is None:
            raise ValueError(f"a {family} problem needs {' and '.join(spec.arrays)}")
        self._family = spec
        self._costs = matrix
        self._data = ProblemData(family, matrix, load if spec.arrays else None, budgets if spec.arrays else None,
                                 extra)
        self._evaluator: Evaluator | None = None  # built on the first evaluation
        self.family = family
        self.budget = int(budget)
        self.time_limit_s = time_limit_s
        self.params = dict(params or {})
        deadline = None if time_limit_s is None else time.perf_counter() + float(time_limit_s)
        self._log = EvaluationLog(budget=float(self.budget), deadline=deadline)

    @classmethod
    def from_data(cls, data: ProblemData, budget: int = DEFAULT_BUDGET, time_limit_s: float | None = None,
                  params: dict[str, Any] | None = None) -> Problem:
        """The counted problem of a :class:`allocbench.ProblemData`."""
        return cls(data.costs, budget=budget, time_limit_s=time_limit_s, family=data.family,
                   params=dict(params or {}), weights=data.weights, capacities=data.capacities, extra=data.extra)

    def __repr__(self) -> str:
        return (f"Problem(family={self.family!r}, shape={self._costs.shape}, budget={self.budget}, "
                f"time_limit_s={self.time_limit_s})")

    def _scorer(self) -> Evaluator:
        """The family's evaluation tables, built on the first evaluation: an exact solver that only
        reads ``costs`` never pays for them (three passes over the matrix)."""
        if self._evaluator is None:
            self._evaluator = self._family.evaluator(self._data, self._costs)
        return self._evaluator

    # -- data --------------------------------------------------------------------------------
    @property
    def log(self) -> EvaluationLog:
        """What the harness records of this run (read it; the harness, not the solver, writes it)."""
        return self._log

    @property
    def costs(self) -> NDArray[np.float64]:
        """The cost matrix (read-only). Reading it is recorded: direct reads are not counted work."""
        self._log.read_costs = True
        view = self._costs.view()
        view.setflags(write=False)
        return view

    @property
    def n_uavs(self) -> int:
        return int(self._costs.shape[0])

    @property
    def n_tasks(self) -> int:
        return int(self._costs.shape[1])

    @property
    def n_pairs(self) -> int:
        """Pairs a complete assignment serves: n_tasks for a family with an entry per task (gap),
        else min(n_uavs, n_tasks)."""
        return self.n_tasks if self._family.per_task else min(self.n_uavs, self.n_tasks)

    @property
    def length(self) -> int:
        """Entries of an assignment: one per task (gap) or one per UAV (lap, bottleneck)."""
        return entries(self._family, self.n_uavs, self.n_tasks)

    @property
    def weights(self) -> NDArray[np.float64]:
        """gap: the range task j uses on UAV i (read-only; reading is recorded like ``costs``)."""
        if self._data.weights is None:
            raise AttributeError(f"a {self.family} problem has no weights")
        self._log.read_costs = True
        return self._data.weights

    @property
    def capacities(self) -> NDArray[np.float64]:
        """gap: each UAV's capacity (its range), read-only."""
        if self._data.capacities is None:
            raise AttributeError(f"a {self.family} problem has no capacities")
        return self._data.capacities

    @property
    def extra(self) -> Any:
        """A family's own data (routing: every leg, the limits); reading it is recorded like ``costs``."""
        if self._data.extra is None:
            raise AttributeError(f"a {self.family} problem has no data beyond its arrays")
        self._log.read_costs = True
        return self._data.extra

    @property
    def penalty(self) -> float:
        """What :meth:`evaluate` charges for each forbidden pair: more than any feasible total."""
        return self._scorer().penalty

    # -- counting ----------------------------------------------------------------------------
    @property
    def evaluations(self) -> float:
        """Evaluations used so far (fractional where a solver charges part of one)."""
        return self._log.used

    @property
    def remaining(self) -> float:
        """Evaluations left in the budget."""
        return max(0.0, self._log.budget - self._log.used)

    def _check_clock(self) -> None:
        log = self._log
        if log.deadline is not None and time.perf_counter() > log.deadline:
            raise TimeLimitReached(f"stopped by the time limit of {self.time_limit_s:g} s")

    def _exhausted(self) -> BudgetExhausted:
        return BudgetExhausted(f"stopped at the budget of {self.budget} evaluations")

    def _feasible(self, value: float) -> bool:
        """Whether a value is that of a feasible assignment. A feasible total is at most
        served x max(|cost|, 1) = (penalty - 1) / 2; a forbidden pair or an overload adds at least
        ``penalty`` while the other entries take away at most that much less one, so every
        infeasible value lies above it."""
        return value <= (self._scorer().penalty - 1.0) / 2.0

    def evaluate_many(self, assignments: ArrayLike) -> NDArray[np.float64]:
        """Values of a batch of assignments (rows); each row is one counted evaluation.

        A forbidden pair costs :attr:`penalty`, so every infeasible row is worse than every feasible
        one (for gap, overloading a UAV too, see the class notes). When the batch is larger than
        what remains of the budget, the rows the budget allows are evaluated and recorded, then
        :class:`BudgetExhausted` is raised.
        """
        tasks = np.asarray(assignments)
        if tasks.ndim == 1:
            tasks = tasks[None, :]
        if tasks.ndim != 2 or tasks.shape[1] != self.length or not np.issubdtype(tasks.dtype, np.integer):
            raise ValueError(f"assignments must be integers of shape (k, {self.length}), got "
                             f"{tasks.dtype} {tasks.shape}")
        self._check_clock()
        log = self._log
        room = int(math.floor(log.budget - log.used + log.tolerance))
        if room <= 0:
            raise self._exhausted()
        batch = tasks[:room]
        scorer = self._scorer()
        scorer.validate(batch)
        values, totals = scorer.score(batch)
        start = log.used
        log.used += len(batch)
        # every best-so-far improvement within the batch, in evaluation order (an IOHprofiler trace):
        # only entries at or below the running minimum of what came before them can improve
        before = np.minimum.accumulate(np.concatenate(([log.best_value], values[:-1])))
        candidates = values <= before if self._family.ties_by_total else values < before
        for k in np.flatnonzero(candidates):
            if self._better(float(values[k]), float(totals[k])):
                self._record(batch[k], float(values[k]), start + k + 1, float(totals[k]))
        if len(batch) < len(tasks):
            raise self._exhausted()
        return values

    def evaluate(self, assignment: ArrayLike) -> float:
        """Value of one assignment (one counted evaluation); for lap and bottleneck ``None`` or -1
        marks an idle UAV."""
        return float(self.evaluate_many(self.as_tasks(assignment)[None, :])[0])

    @contextlib.contextmanager
    def compiled_counter(self, max_evaluations: int, max_charged: int = 0) -> Iterator[tuple[NDArray[Any], ...]]:
        """The counted evaluation for a compiled (numba) solver loop, lap and bottleneck.

        Yields the arrays :func:`allocbench.core.counted_kernel.count_batch` evaluates through, made
        from this run's log; on leaving, what they counted and recorded is written back to the log
        and the run stops as :meth:`evaluate_many` would stop it (:class:`BudgetExhausted`,
        :class:`TimeLimitReached`, or ValueError for a row that is not an assignment). At most
        ``max_evaluations`` rows may be evaluated, and ``max_charged`` assignments logged by
        :func:`allocbench.core.counted_kernel.charge`, through one counter (they size the history)."""
        scorer = self._scorer()
        if scorer.kernel_tables is None:
            raise ValueError("the compiled counter serves lap and bottleneck problems")
        lookup, peak = scorer.kernel_tables
        from allocbench.core import counted_kernel as ck
        log = self._log
        capacity = max(0, min(int(max_evaluations), int(math.floor(log.budget - log.used + log.tolerance))))
        state = np.zeros(ck.STATE_SIZE)
        slots = {ck.USED: log.used, ck.BUDGET: log.budget, ck.TOLERANCE: log.tolerance, ck.BEST_VALUE: log.best_value,
                 ck.BEST_TOTAL: log.best_total, ck.BEST_COST: log.best_cost, ck.NFE_TO_BEST: log.nfe_to_best,
                 ck.FEASIBLE_LIMIT: (scorer.penalty - 1.0) / 2.0,
                 ck.DEADLINE: math.inf if log.deadline is None else log.deadline, ck.STARTED: log.started,
                 ck.BOTTLENECK: float(peak), ck.N_PAIRS: self.n_pairs,
                 ck.CAPACITY: int(max_evaluations), ck.LOG_CAPACITY: int(max_charged)}
        for slot, value in slots.items():
            state[slot] = value
        best_tasks = np.full(self.n_uavs, -1, dtype=np.int64)
        history = np.empty((capacity + max(0, int(max_charged)), 3))
        counter = (lookup, state, np.zeros(self.n_tasks), best_tasks, history)
        try:
            yield counter
        finally:
            log.used, log.best_value, log.best_total = float(state[ck.USED]), float(state[ck.BEST_VALUE]), \
                float(state[ck.BEST_TOTAL])
            log.best_cost, log.nfe_to_best = float(state[ck.BEST_COST]), float(state[ck.NFE_TO_BEST])
            if state[ck.BEST_CHANGED]:
                log.best_tasks = best_tasks.copy()
            log.history.extend((int(e), float(v), float(t)) for e, v, t in history[:int(state[ck.N_HISTORY])])
        status = int(state[ck.STATUS])
        if status == ck.EXHAUSTED:
            raise self._exhausted()
        if status == ck.TIME_UP:
            raise TimeLimitReached(f"stopped by the time limit of {self.time_limit_s:g} s")
        if status == ck.INVALID_RANGE:
            raise ValueError(f"assignment holds task {int(state[ck.ERROR_VALUE])}, outside 0..{self.n_tasks - 1} "
                             "(or -1 for idle)")
        if status == ck.INVALID_TWICE:
            raise ValueError("an assignment gives one task to two UAVs")
        if status == ck.INVALID_SERVED:
            raise ValueError(f"an assignment serves {int(state[ck.ERROR_VALUE])} pairs, expected {self.n_pairs}")
        if status == ck.OVER_CAPACITY:
            raise RuntimeError(f"a compiled solver evaluated more than the {max_evaluations} rows (or logged more "
                               f"than the {max_charged} assignments) it declared")

    def as_tasks(self, assignment: ArrayLike) -> NDArray[np.int64]:
        """An assignment of this family as an int64 array (ValueError if malformed)."""
        return as_task_array(assignment, self.length, allow_idle=not self._family.per_task)

    def charge(self, evaluations: float, assignment: ArrayLike | None = None) -> None:
        """Declared accounting: charge ``evaluations`` (may be fractional) for work a solver did by
        reading ``costs`` directly, and optionally log the ``assignment`` that work found (the
        harness scores it itself; nothing the solver claims about its cost is used)."""
        if not (evaluations >= 0 and math.isfinite(evaluations)):
            raise ValueError(f"charge must be a finite number >= 0, got {evaluations}")
        self._check_clock()
        log = self._log
        if log.used + evaluations > log.budget + log.tolerance:
            raise self._exhausted()
        log.used += evaluations
        if assignment is not None:
            tasks = self.as_tasks(assignment)
            scorer = self._scorer()
            scorer.validate(tasks[None, :])
            values, totals = scorer.score(tasks[None, :])
            if self._better(float(values[0]), float(totals[0])):
                self._record(tasks, float(values[0]), log.used, float(totals[0]))

    def _better(self, value: float, total: float) -> bool:
        """A new best: a lower value, or (bottleneck) the same cost with a lower total."""
        log = self._log
        if _improves(value, log.best_value):
            return True
        return (self._family.ties_by_total and not _improves(log.best_value, value)
                and _improves(total, log.best_total))

    def _record(self, tasks: NDArray[np.int64], value: float, at: float, total: float) -> None:
        log = self._log
        log.best_value, log.best_tasks, log.best_total = value, tasks.copy(), total
        if self._feasible(value):
            log.best_cost, log.nfe_to_best = value, at
            log.history.append((int(math.ceil(at - log.tolerance)), value, time.perf_counter() - log.started))


def _improves(value: float, best: float) -> bool:
    """A new best only by more than 1e-12 relative: equal-cost assignments differ in the last ulps."""
    return value < best - 1e-12 * max(1.0, abs(value))


def as_task_array(assignment: Any, n_uavs: int, allow_idle: bool = True) -> NDArray[np.int64]:
    """An assignment (task of each UAV, None or -1 for idle; for gap, the UAV of each task, ``n_uavs``
    entries then meaning one per task) as an int64 array; ValueError if malformed."""
    if isinstance(assignment, np.ndarray) and assignment.ndim == 1 and np.issubdtype(assignment.dtype, np.integer):
        if len(assignment) != n_uavs:
            raise ValueError(f"an assignment needs one entry per {'UAV' if allow_idle else 'task'} ({n_uavs}), "
                             f"got {len(assignment)}")
        return assignment.astype(np.int64, copy=False)
    try:
        items = list(assignment)
    except TypeError:
        raise ValueError(f"an assignment must be a sequence of task indices, got {type(assignment).__name__}") from None
    if len(items) != n_uavs:
        raise ValueError(f"an assignment needs one entry per {'UAV' if allow_idle else 'task'} ({n_uavs}), "
                         f"got {len(items)}")
    out = np.empty(n_uavs, dtype=np.int64)
    for i, j in enumerate(items):
        if j is None and not allow_idle:
            raise ValueError(f"assignment[{i}] is None: every task must be flown by a UAV")
        if j is None:
            out[i] = -1
        elif isinstance(j, (bool, np.bool_)) or not isinstance(j, (int, np.integer)):
            raise ValueError(f"assignment[{i}] must be a task index or None, got {j!r}")
        else:
            out[i] = int(j)
    return out


def as_assignment(tasks: NDArray[np.int64]) -> tuple[int | None, ...]:
    """int array with -1 for idle -> tuple with None for idle."""
    return tuple(None if j < 0 else int(j) for j in tasks)
