"""A lower bound on routing's makespan from its farthest tasks: the makespan of a subset of the tasks.

Deleting tasks from a solution's tours (flying straight from the task before to the task after)
never lengthens a tour when the legs satisfy the triangle inequality, and never adds a service, so
every limit still holds and no tour's time grows: the least makespan over any subset S of the tasks
is at most the least over all of them, and any lower bound an engine proves on the subset problem
bounds the whole one. Shortest paths around zones satisfy the inequality; where the legs violate it
by at most ``v`` (rounding), each deleted task may add ``v`` to a tour, and the bound is lowered by
``(m - |S|) v / slowest speed``; where a shortcut cannot be flown at all, no bound is given.

The subsets are the ``SIZES`` tasks with the longest round trips from their nearest base, the ones
that pin the makespan down; each is solved by the engine handed in (CP-SAT without these bounds)
in the time left, and stopping at the first that the engine does not close, since larger ones are
harder still. Each subset holds the one before it, so the bound proven there, less the excess
allowance of the tasks added, is a floor the next solve may start from. Like the LP bound, a bound
proven on a subset is the engine's claim, not recomputed.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from allocbench.families.routing_tours import RoutingData

SIZES = (8, 12, 16, 24)
MAX_POINTS = 400  # the triangle inequality is checked in (n + m)^3 steps
UNLIMITED_SECONDS = 10.0  # what the subsets get when the solve itself has no time limit


@dataclasses.dataclass(frozen=True)
class SubsetBound:
    """The best bound proven on a subset of the tasks, and on which."""

    value: float
    tasks: int
    closed: bool  # the engine proved the subset problem optimal
    largest: int  # the most tasks of a subset tried, whether or not it gave the bound
    seconds: float  # spent on every subset tried

    def words(self) -> str:
        state = "its optimum" if self.closed else "the engine's bound on it"
        return (f"farthest-tasks bound {self.value:.10g} ({state} on {self.tasks} tasks; subsets of up to "
                f"{self.largest} tried in {self.seconds:.2f} s)")


def triangle_excess(legs: NDArray[np.float64]) -> float:
    """The most by which a leg exceeds a two-leg detour (0 for a metric; inf where a detour can be
    flown and the direct leg cannot)."""
    worst = 0.0
    for via in range(legs.shape[0]):
        detour = legs[:, via, None] + legs[None, via, :]
        with np.errstate(invalid="ignore"):
            excess = legs - detour
        flyable = np.isfinite(detour)
        if flyable.any():
            worst = max(worst, float(np.max(np.where(flyable, excess, -np.inf))))
    return worst


def subset_bound(data: RoutingData, time_limit_s: float | None,
                 solve: Callable[..., Any],
                 sizes: tuple[int, ...] = SIZES) -> SubsetBound | None:
    """The best makespan bound over the farthest-task subsets of ``sizes`` (module docstring);
    ``solve(sub, seconds, floor=...)`` answers a ``status`` and a ``bound`` on ``sub``'s makespan, given
    a proven lower bound ``floor`` on it (None: none yet). None where it does not apply or nothing was
    proven."""
    n, m = data.n_uavs, data.n_tasks
    if data.objective != "makespan" or m <= sizes[0] or n + m > MAX_POINTS:
        return None
    start = time.perf_counter()
    legs = np.asarray(data.legs, float)
    excess = triangle_excess(legs)
    if not math.isfinite(excess):
        return None
    fields = data.filled()
    back = np.zeros((m, n)) if data.open else legs[n:, :n]
    trips = ((legs[:n, n:] + back.T) / fields.speeds[:, None]).min(axis=0) + fields.services
    order = np.argsort(-trips, kind="stable")
    allowance = UNLIMITED_SECONDS if time_limit_s is None else time_limit_s
    best: SubsetBound | None = None
    largest = 0
    floor: float | None = None  # the last subset's proven bound
    slowest = float(fields.speeds.min())
    for size in sizes:
        left = allowance - (time.perf_counter() - start)
        if size >= m or left <= 0.05:
            break
        chosen = np.sort(order[:size])
        points = np.concatenate([np.arange(n), n + chosen])
        sub = dataclasses.replace(data, legs=legs[np.ix_(points, points)], prizes=None,
                                  services=None if data.services is None else fields.services[chosen])
        answer = solve(sub, left, floor=None if floor is None else floor - (size - largest) * excess / slowest)
        bound = float(answer.bound) - (m - size) * excess / slowest
        largest, floor = size, float(answer.bound) if math.isfinite(answer.bound) else None
        closed = answer.status == "optimal"
        if math.isfinite(bound) and (best is None or bound > best.value):
            best = SubsetBound(bound, size, closed, size, 0.0)
        if not closed:
            break
    return None if best is None else dataclasses.replace(best, largest=largest, seconds=time.perf_counter() - start)
