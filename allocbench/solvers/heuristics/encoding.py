"""Permutation encoding shared by the heuristics: permutations of a square size, decoded to assignments."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from allocbench.core.problem import Problem, as_assignment


@dataclass(frozen=True)
class Permutations:
    """Permutations of ``range(size)``, ``size = max(n_uavs, n_tasks)``, as assignments of a problem.

    ``perm[i]`` is the task of (possibly dummy) UAV i; a task index ``>= n_tasks`` is a dummy task,
    so that UAV stays idle, and rows ``>= n_uavs`` are dummy UAVs. Every permutation therefore
    decodes to a complete assignment, and evaluating one costs exactly one counted evaluation.
    """

    n_uavs: int
    n_tasks: int

    @property
    def size(self) -> int:
        return max(self.n_uavs, self.n_tasks)

    def tasks(self, perms: NDArray[np.int64]) -> NDArray[np.int64]:
        """Batch of permutations (rows) -> task of each real UAV, -1 for idle."""
        head = perms[..., : self.n_uavs]
        return np.where(head < self.n_tasks, head, -1)

    def evaluate(self, problem: Problem, perms: NDArray[np.int64]) -> NDArray[np.float64]:
        """Counted costs of a batch of permutations (forbidden pairs cost ``problem.penalty``)."""
        return problem.evaluate_many(self.tasks(np.atleast_2d(perms)))

    def assignment(self, perm: NDArray[np.int64]) -> tuple[int | None, ...]:
        return as_assignment(self.tasks(perm))


def permutations(problem: Problem) -> Permutations:
    return Permutations(problem.n_uavs, problem.n_tasks)


def padded_costs(problem: Problem) -> NDArray[np.float64]:
    """The square, finite matrix a permutation indexes (zero-cost dummies, ``penalty`` for a
    forbidden pair). Reading it reads ``problem.costs``: only solvers that declare it may."""
    costs = problem.costs
    n_uavs, n_tasks = costs.shape
    size = max(n_uavs, n_tasks)
    padded = np.zeros((size, size))
    padded[:n_uavs, :n_tasks] = np.where(np.isfinite(costs), costs, problem.penalty)
    return padded


def rank_repair(mutant: NDArray[np.float64], rng: np.random.Generator | None = None,
                keys: NDArray[np.float64] | None = None) -> NDArray[np.int64]:
    """Ranks (0-based) of each row's values in ascending order: the paper's repair. Ties keep
    dimension order, or, given ``rng`` (or drawn ``keys`` of the same shape), are broken uniformly
    at random.

    >>> (rank_repair(np.array([[5, 1, 0.5, 4, 4.5]])) + 1).tolist()
    [[5, 2, 1, 3, 4]]
    """
    if keys is None and rng is not None:
        keys = rng.random(mutant.shape)
    if keys is None:
        order = np.argsort(mutant, axis=1, kind="stable")
    else:
        order = np.lexsort((keys, mutant), axis=1)
    ranks = np.empty_like(order)
    ranks[np.arange(len(mutant))[:, None], order] = np.arange(mutant.shape[1])
    return ranks
