"""What one solve returns: the frozen SolveResult every solver gives back and the harness checks."""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class SolveResult:
    """What one solve returns. ``assignment[i]`` is the 0-based task of UAV i, or None."""

    assignment: tuple[int | None, ...]
    cost: float
    status: str  # optimal | feasible | time_limit | infeasible | error | crashed | timeout | unavailable
    proven: bool = False
    nfe: int = 0
    nfe_to_best: int = 0
    wall_time_s: float = 0.0
    message: str = ""
    history: tuple[tuple[float, ...], ...] = ()  # best-so-far (evaluations, cost, seconds since the start)
    solver: str = ""
    seed: int | None = None
    read_costs: bool = False    # the solver read problem.costs outside the counted evaluate
    certificate_s: float = 0.0  # time spent computing and checking the dual certificate
    total: float = math.nan     # bottleneck: the total flight length beside the longest flight (cost)
    lower_bound: float = math.nan  # gap: the certified lower bound (LP relaxation), or an engine's proven bound
    family: str = "lap"
    # gap: multipliers u_j of the assignment rows a solver offers as evidence; the harness recomputes
    # their Lagrangian bound itself (allocbench.certify.family_evidence.knapsack_lagrangian_bound) and
    # trusts nothing else
    multipliers: tuple[float, ...] = ()
