"""What the two uncounted routing references (PyVRP, OR-Tools routing) share: the wall time a run
gives them, and the prizes in integer units that outweigh any tours' length."""

from __future__ import annotations

import numpy as np

from allocbench.core.problem import Problem
from allocbench.families.routing_tours import RoutingData

UNITS = 10 ** 6  # the longest leg in integer units


def wall_seconds(problem: Problem, solver: str, default: float) -> float:
    """The run's ``seconds`` parameter (ValueError naming the solver unless > 0), or the run's time
    limit where that is shorter."""
    seconds = float(problem.params.get("seconds", default))
    if not seconds > 0:
        raise ValueError(f"solver {solver}: parameter seconds must be > 0, got {seconds}")
    if problem.time_limit_s is not None:
        seconds = min(seconds, float(problem.time_limit_s))
    return seconds


def prize_units(data: RoutingData, points: int) -> np.ndarray:
    """Each task's prize in integer units so large that one unit of prize outweighs any tours' length
    (both references minimise length plus the prizes they leave, so that they collect first and then
    fly least): ``points`` + 1 times the longest leg's units per smallest positive prize, capped
    against overflow."""
    prizes = np.asarray(data.prizes, dtype=float)
    positive = prizes[prizes > 0]
    if not positive.size:
        return np.zeros(len(prizes), dtype=np.int64)
    factor = min((points + 1) * UNITS / float(positive.min()), 1e15 / float(prizes.sum()))
    return np.rint(prizes * factor).astype(np.int64)
