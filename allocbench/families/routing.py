"""The ``routing`` family: each UAV flies an ordered tour of tasks from its base through the no-fly zones,
within its range or time limit; minimise the summed tour lengths (``total``) or the longest tour time
(``makespan``), or maximise the prize collected where a task may be skipped (``prize``, recorded under
the family ``routing-prize``, a maximisation). The model, the encoding and the independent check are in
:mod:`allocbench.families.routing_tours`; this module is the family the core calls."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

import allocbench.families.routing_generate as routing_generate
import allocbench.families.routing_instance as routing_instance
from allocbench.core.family import CAPACITY_RTOL, Checked, Family, FieldGenerator, ProblemData, Verdict
from allocbench.families.routing_tours import OBJECTIVES, SEPARATOR, RoutingData, check_tours

__all__ = ["FAMILY", "PRIZE_FAMILY", "RUN_OBJECTIVES", "routing_data"]

RUN_OBJECTIVES = OBJECTIVES  # the objectives a routing instance may name
PRIZE = "routing-prize"  # the family a prize problem's data and records name: its cost is maximised


def _frozen(values: Any) -> NDArray[np.float64] | None:
    if values is None:
        return None
    array = np.array(values, dtype=float)
    array.setflags(write=False)
    return array


def routing_data(legs: Any, n_uavs: int, objective: str = "total", open: bool = False, speeds: Any = None,
                 services: Any = None, ranges: Any = None, time_limits: Any = None,
                 prizes: Any = None) -> ProblemData:
    """The routing data of a square leg matrix over ``n_uavs`` bases then the tasks, validated
    (ValueError naming the argument). ``costs`` is its base-to-task block; objective ``prize`` (which
    needs ``prizes`` and a range or time limit) makes data of the family ``routing-prize``."""
    matrix = np.array(legs, dtype=float)
    if matrix.ndim != 2 or matrix.shape[0] != matrix.shape[1]:
        raise ValueError(f"legs must be a square matrix over the bases then the tasks, got shape {matrix.shape}")
    if not 1 <= int(n_uavs) < matrix.shape[0]:
        raise ValueError(f"n_uavs must be between 1 and {matrix.shape[0] - 1} (at least one task), got {n_uavs}")
    if np.isnan(matrix).any() or (matrix < 0).any():
        raise ValueError("legs must be numbers >= 0 (inf for a leg that cannot be flown)")
    if objective not in RUN_OBJECTIVES:
        raise ValueError(f"objective must be one of {', '.join(RUN_OBJECTIVES)}, got {objective!r}")
    if (prizes is not None) != (objective == "prize"):
        raise ValueError("prizes go with objective 'prize' and only with it")
    if objective == "prize" and ranges is None and time_limits is None:
        raise ValueError("objective 'prize' needs ranges or time_limits (without a limit every task is collected)")
    n, m = int(n_uavs), matrix.shape[0] - int(n_uavs)
    arrays: dict[str, NDArray[np.float64] | None] = {}
    for name, values, size, low in (("speeds", speeds, n, 0.0), ("services", services, m, None),
                                    ("ranges", ranges, n, 0.0), ("time_limits", time_limits, n, 0.0),
                                    ("prizes", prizes, m, None)):
        array = _frozen(values)
        if array is not None:
            array = array.ravel()
            if array.shape != (size,) or not np.isfinite(array).all():
                raise ValueError(f"{name} need {size} finite numbers, got {array.size}")
            if (array <= 0).any() if low is not None else (array < 0).any():
                raise ValueError(f"{name} must be {'> 0' if low is not None else '>= 0'}")
        arrays[name] = array
    matrix.setflags(write=False)
    extra = RoutingData(legs=matrix, n_uavs=n, objective=objective, open=bool(open), **arrays)
    costs = np.array(matrix[:n, n:])
    costs.setflags(write=False)
    return ProblemData(PRIZE if objective == "prize" else "routing", costs, extra=extra)


def from_arrays(costs: Any, weights: Any = None, capacities: Any = None) -> ProblemData:
    """routing's data comes with its legs: a bare cost matrix is not enough."""
    if isinstance(costs, ProblemData) and costs.family in ("routing", PRIZE) and costs.extra is not None:
        return costs
    raise ValueError("problem 'routing' needs every leg between bases and tasks: give the ProblemData of "
                     "allocbench.problem_data(instance, model) or "
                     "allocbench.families.routing.routing_data(legs, n_uavs)")


def from_instance(instance: Any, legs: NDArray[np.float64], model: str) -> ProblemData:
    """The routing data of an instance from its legs under ``model``; ValueError ``FILE: field: ...``
    for a task no UAV can fly within its limits there."""
    extra = instance.extra
    objective = extra.get("objective", "total")
    data = routing_data(legs, len(instance.uavs), objective, extra.get("open", False), extra.get("speeds"),
                        instance.services, instance.ranges, extra.get("time_limits"), extra.get("prizes"))
    tours: RoutingData = data.extra
    n = tours.n_uavs
    out = legs[:n, n:]
    back = np.zeros_like(out) if tours.open else legs[n:, :n].T
    length = out + back
    fits = np.isfinite(length)
    if tours.ranges is not None:
        fits &= length <= tours.ranges[:, None] * (1 + CAPACITY_RTOL)
    if tours.time_limits is not None:
        speeds = np.ones(n) if tours.speeds is None else tours.speeds
        services = np.zeros(tours.n_tasks) if tours.services is None else tours.services
        fits &= length / speeds[:, None] + services[None, :] <= tours.time_limits[:, None] * (1 + CAPACITY_RTOL)
    dead = np.flatnonzero(~fits.any(axis=0))
    if len(dead):
        j = int(dead[0])
        trip = "one way" if tours.open else "and back"
        raise ValueError(f"{instance.path}: tasks[{j}]: no UAV can fly this task {trip} "
                         f"within its limits under model {model!r} (shortest {float(np.min(length[:, j])):.6g})")
    return data


def check(data: ProblemData, entries: Sequence[Any]) -> Checked:
    """Every task once, every leg flyable, every limit held; lengths and times recomputed from the legs
    (:func:`allocbench.families.routing_tours.check_tours`, no solver code)."""
    return check_tours(data.extra, entries)


class TourEvaluator:
    """The counted evaluation of encoded solutions (rows of tours separated by -1), vectorised.

    The value of a feasible row is its objective (summed lengths, or the longest tour time, or for
    ``prize`` the *negated* collected prize, since a solver minimises what it evaluates); a row that
    misses a task (except under ``prize``, where the tasks after the last separator are skipped),
    flies a leg that cannot be flown or breaks a limit scores ``penalty * (1 + violation / scale)``
    on top, so every infeasible row is worse than every feasible one and less violation is better."""

    kernel_tables: tuple[NDArray[np.float64], bool] | None = None  # no compiled counter

    def __init__(self, data: ProblemData) -> None:
        tours: RoutingData = data.extra
        n, m = tours.n_uavs, tours.n_tasks
        self._n, self._m = n, m
        self._open, self._makespan = tours.open, tours.objective == "makespan"
        self._prizes = None if tours.prizes is None else np.asarray(tours.prizes, dtype=float)
        legs = np.asarray(tours.legs, dtype=float)
        finite = np.isfinite(legs)
        largest = float(legs[finite].max()) if finite.any() else 1.0
        self.speeds = np.ones(n) if tours.speeds is None else np.asarray(tours.speeds, dtype=float)
        self.services = np.zeros(m) if tours.services is None else np.asarray(tours.services, dtype=float)
        worst = (n + m) * max(largest, 1.0) * max(1.0, 1.0 / float(self.speeds.min())) + float(self.services.sum())
        if self._prizes is not None:  # feasible values lie in [-sum(prizes), 0]
            worst += float(self._prizes.sum())
        self.penalty = 1.0 + 2.0 * worst
        # one extra point, n + m, stands for "no point": the skipped tail and the base after the last UAV
        table = np.zeros((n + m + 1, n + m + 1))
        table[:n + m, :n + m] = np.where(finite, legs, 0.0)
        self._legs = table
        blocked = np.zeros_like(table)
        blocked[:n + m, :n + m] = ~finite
        self._blocked = blocked
        self._ranges, self._limits = tours.ranges, tours.time_limits
        self._template = np.concatenate([np.full(n, SEPARATOR), np.arange(m)])

    def validate(self, batch: NDArray[np.int64]) -> None:
        """Every row holds each task once and one separator per UAV."""
        if not (np.sort(batch, axis=1) == self._template).all():
            raise ValueError(f"a routing solution holds each of the {self._m} tasks once and -1 once after each of "
                             f"the {self._n} UAVs' tours")

    def score(self, batch: NDArray[np.int64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(value, total length) of each row of a validated batch, penalised by violations."""
        n, m = self._n, self._m
        k, size = batch.shape
        separator = batch == SEPARATOR
        tour = np.cumsum(separator, axis=1) - separator  # the UAV whose tour an entry belongs to (n: skipped)
        tasks = np.where(separator, 0, batch)
        arrive = np.where(separator, tour, n + tasks)      # a separator arrives back at its UAV's base
        depart = np.where(separator, tour + 1, n + tasks)  # ... and the next tour departs from the next base
        arrive = np.where(tour >= n, n + m, arrive)
        depart = np.where((tour >= n) | (separator & (tour + 1 >= n)), n + m, depart)
        before = np.concatenate([np.zeros((k, 1), dtype=np.int64), depart[:, :-1]], axis=1)
        legs = self._legs[before, arrive]
        blocked = self._blocked[before, arrive]
        if self._open:  # the flight home is not flown
            legs = np.where(separator, 0.0, legs)
            blocked = np.where(separator, 0.0, blocked)
        blocked = blocked.sum(axis=1)
        owner = np.minimum(tour, n)
        rows = np.arange(k)[:, None] * (n + 1)
        lengths = np.bincount((rows + owner).ravel(), weights=legs.ravel(), minlength=k * (n + 1)).reshape(k, n + 1)
        service = np.where(separator | (tour >= n), 0.0, self.services[tasks])
        served = np.bincount((rows + owner).ravel(), weights=service.ravel(), minlength=k * (n + 1)).reshape(k, n + 1)
        lengths, served = lengths[:, :n], served[:, :n]
        times = lengths / self.speeds + served
        totals = lengths.sum(axis=1)
        values = times.max(axis=1) if self._makespan else totals.copy()
        skipped = tour >= n  # the entries after the last separator
        if self._prizes is not None:
            values = -np.where(separator | skipped, 0.0, self._prizes[tasks]).sum(axis=1)
            violation = blocked
        else:
            violation = skipped.sum(axis=1).astype(float) + blocked
        if self._ranges is not None:
            violation += np.maximum(lengths - self._ranges * (1 + CAPACITY_RTOL), 0.0).sum(axis=1)
        if self._limits is not None:
            violation += np.maximum(times - self._limits * (1 + CAPACITY_RTOL), 0.0).sum(axis=1)
        bad = violation > 0
        if bad.any():
            values = values + np.where(bad, self.penalty * (1.0 + violation / max(1.0, self.penalty)), 0.0)
        return values, totals


def _collects_everything(data: ProblemData, cost: float) -> bool:
    """A prize solution that collects every prize: no solution collects more (the harness's own bound)."""
    prizes = data.extra.prizes
    return prizes is not None and math.isfinite(cost) and cost >= float(np.sum(prizes)) * (1 - 1e-12)


def certify(data: ProblemData, assignment: tuple[int | None, ...], cost: float, kind: str, status: str,
            multipliers: Sequence[float] = ()) -> Verdict:
    """Proven when an exact engine reports optimality at zero gap (held to agreement between the
    engines by the analysis), or, for ``prize``, by any solver whose tours collect every prize (the
    sum of the prizes bounds every solution); no other certificate of its own bounds a routing optimum."""
    if data.family == PRIZE and _collects_everything(data, cost):
        return Verdict(True, "feasible (checked independently); it collects every prize, which no solution exceeds")
    claimed = kind == "exact" and status == "optimal"
    return Verdict(claimed, "feasible (checked independently)" + ("; the engine reports optimality at zero gap"
                                                                    if claimed else ""))


def proof_holds(data: ProblemData, assignment: tuple[int | None, ...], cost: float, kind: str,
                status: str) -> bool:
    """An engine's zero-gap claim, held to agreement between engines by the analysis; for ``prize``
    also tours that collect every prize."""
    if data.family == PRIZE and _collects_everything(data, check_tours(data.extra, assignment).cost):
        return True
    return kind == "exact" and status == "optimal"


def sample(rng: np.random.Generator) -> dict[str, Any]:
    """A small routing problem on which routing solvers compile their kernels."""
    points = rng.uniform(0.0, 100.0, (9, 2))
    legs = np.hypot(points[:, None, 0] - points[None, :, 0], points[:, None, 1] - points[None, :, 1])
    return dict(costs=routing_data(legs, 2, "makespan"))


def prize_sample(rng: np.random.Generator) -> dict[str, Any]:
    """A small prize problem (open tours, a time limit), on which prize solvers compile their kernels."""
    points = rng.uniform(0.0, 100.0, (9, 2))
    legs = np.hypot(points[:, None, 0] - points[None, :, 0], points[:, None, 1] - points[None, :, 1])
    return dict(costs=routing_data(legs, 2, "prize", open=True, speeds=[1.0, 2.0], services=[1.0] * 7,
                                   time_limits=[120.0, 120.0], prizes=[float(k) for k in range(1, 8)]))


FAMILY = Family(
    name="routing", per_task=False, default_exact="cpsat", cost_words="tour objective", may_find_nothing=True,
    polynomial=False, bounded=True, proof_by_agreement=True, ties_by_total=True, legs=True, engine_bounds=True,
    bound_words="engines' lower bound (their claim, not recomputed)",
    solution_length=lambda n_uavs, n_tasks: n_tasks + n_uavs,
    shown=(("total", "total tour length"), ("lower_bound", "engine's bound")),
    instance_keys=routing_instance.KEYS, parse_instance=routing_instance.parse_instance, sample=sample,
    generate=FieldGenerator(routing_generate.check, routing_generate.fields),
    evidence="agreeing zero-gap engines checked independently (routing)",
    summary=("Each UAV flies an ordered tour of tasks from its base, task to task, and back to its base (or, with "
             "`open`, ends at its last task); a leg is the flight between two points under the distance model, so "
             "tours go around the zones. `total` minimises the summed tour lengths (a multi-depot VRP with "
             "distance limits); `makespan` the longest tour time (legs / speed + services; min-max multiple TSP), "
             "ties broken by the total. An optimum is **proven** only when an engine (CP-SAT's circuit "
             "constraints, the MTZ MILP through cvxpy/HiGHS and through OR-Tools/SCIP) reports optimality at zero "
             "gap, the independent check (every length, time and limit recomputed from the legs by code that "
             "shares nothing with the solvers) accepts it, and every engine that claims an optimum there agrees. "
             "No certificate of its own bounds a tour: where no engine closes an instance the report shows the "
             "best known value and the engines' bound (their claim, not recomputed), and heuristic gaps are *at "
             "most* figures. CP-SAT's bound is the largest of its own, the arc LP with subtour cuts (total and "
             "makespan) and, for makespan, the one it proves on the farthest tasks alone."),
    from_arrays=from_arrays, from_instance=from_instance, check=check,
    evaluator=lambda data, costs: TourEvaluator(data), certify=certify, proof_holds=proof_holds)

PRIZE_FAMILY = dataclasses.replace(
    FAMILY, name=PRIZE, qualifier="routing prize", cost_words="collected prize (maximised)", maximise=True,
    objective_of="routing", sample=prize_sample,
    bound_words="engines' upper bound (their claim, not recomputed)",
    evidence="agreeing zero-gap engines checked independently (routing, prize)",
    shown=(("total", "total tour length"), ("lower_bound", "engine's upper bound")),
    summary=("Routing's objective `prize` (team orienteering, the domain benchmark's model): a task may be skipped "
             "and each UAV's tour must hold its range or time limit; the collected prize is **maximised**, ties "
             "broken by the least total length. Its cost column is the collected prize itself: the best is the "
             "largest, a gap is (optimum - prize) / optimum, success is a prize within 1e-9 of a proven optimum, and "
             "the engines' bound is an *upper* bound (their claim, not recomputed). Proven as for routing: an "
             "engine's zero-gap optimum that the independent check accepts and every other closing engine "
             "matches; or, whoever found them, tours that the independent check accepts and that collect every "
             "prize (the sum of the prizes bounds every solution: the harness's own certificate)."))
