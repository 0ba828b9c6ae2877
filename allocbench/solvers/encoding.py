"""Permutation encoding shared by the heuristics: square padding, forbidden-pair penalty, decoding."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .base import AssignmentProblem, SolveResult, assignment_cost


@dataclass(frozen=True)
class SquareProblem:
    """A square, finite version of a problem that permutations of range(size) can search.

    Rectangular problems are padded with zero-cost dummy rows or columns (a UAV matched to a dummy
    task stays idle). Forbidden pairs cost ``penalty`` each, which exceeds any feasible total, so
    a heuristic prefers every feasible assignment to any infeasible one.
    """

    costs: NDArray[np.float64]  # (size, size), finite
    n_uavs: int
    n_tasks: int
    penalty: float

    @property
    def size(self) -> int:
        return int(self.costs.shape[0])

    def fitness(self, perms: NDArray[np.int64]) -> NDArray[np.float64]:
        """Costs of a batch of permutations (rows): the paper's lookup into the distance matrix."""
        return self.costs[np.arange(self.size), perms].sum(axis=-1)

    def assignment(self, perm: NDArray[np.int64]) -> tuple[int | None, ...]:
        """perm[i] = task of (possibly dummy) UAV i -> assignment of the real UAVs."""
        return tuple(int(j) if j < self.n_tasks else None for j in perm[: self.n_uavs])


def square(problem: AssignmentProblem) -> SquareProblem:
    """Pad ``problem`` to a square, finite matrix for permutation search (see SquareProblem)."""
    costs = problem.costs
    n_uavs, n_tasks = costs.shape
    size = max(n_uavs, n_tasks)
    finite = np.isfinite(costs)
    largest = float(np.abs(costs[finite]).max()) if finite.any() else 1.0
    penalty = 1.0 + 2.0 * min(n_uavs, n_tasks) * max(largest, 1.0)
    padded = np.zeros((size, size))
    padded[:n_uavs, :n_tasks] = np.where(finite, costs, penalty)
    return SquareProblem(padded, n_uavs, n_tasks, penalty)


def heuristic_result(problem: AssignmentProblem, sq: SquareProblem, perm: NDArray[np.int64], nfe: int,
                     nfe_to_best: int, history: list[tuple[int, float]], message: str = "") -> SolveResult:
    """Package a heuristic's best permutation, re-scored exactly on the original costs."""
    assignment = sq.assignment(perm)
    cost = assignment_cost(problem.costs, assignment)
    status = "feasible" if np.isfinite(cost) else "infeasible"
    return SolveResult(assignment=assignment, cost=cost, status=status, nfe=int(nfe),
                       nfe_to_best=int(nfe_to_best), history=tuple((int(e), float(c)) for e, c in history),
                       message=message)
