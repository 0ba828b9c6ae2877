"""Heuristics for routing on giant tours: an order of the tasks, split into the UAVs' tours under their
limits (:mod:`.routing_split_loop`; for ``prize`` its greedy decoder, which also skips what does not
fit), then scored by the counted evaluate (for ``prize`` the negated prize, so lower is better here too).

* :func:`run_routing_de`: the paper's DE carried to routing as the literature carries a permutation
  DE: an individual is a giant tour (gene p the task flown p-th), DE/rand/1 on those permutations
  with the paper's rank repair, whole-vector crossover with probability CR, strict greedy
  selection; every trial split and counted.
* :func:`run_memetic_routing`: the same DE with a counted local search on its best giant tour each
  generation (relocate a task, exchange two, reverse a segment: 2-opt on the giant tour), first
  improvement, every neighbour split and counted as one evaluation.
* :func:`random_giant_tours`: uniform random orders, split; :func:`nearest_neighbour_order`: the
  greedy order of the nearest task next, split once.

Splitting reads the legs (recorded as reading the matrix); a giant tour's split and its score are one
counted evaluation, as a permutation and its rank repair are one in the paper's DE.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from allocbench.core.problem import Problem
from allocbench.families.routing_tours import RoutingData
from allocbench.solvers.heuristics.donors import donor_draws, step_over
from allocbench.solvers.heuristics.encoding import rank_repair

_BATCH = 100  # random search splits and evaluates this many orders at a time


class GiantTours:
    """Splits giant tours of one routing problem into encoded solutions (compiled where numba is)."""

    def __init__(self, problem: Problem) -> None:
        data: RoutingData = problem.extra
        n, m = data.n_uavs, data.n_tasks
        self.n_uavs, self.n_tasks = n, m
        self._legs = np.ascontiguousarray(data.legs, dtype=float)
        self._open = bool(data.open)
        self._speeds = np.ones(n) if data.speeds is None else np.asarray(data.speeds, dtype=float)
        self._services = np.zeros(m) if data.services is None else np.asarray(data.services, dtype=float)
        self._ranges = np.full(n, np.inf) if data.ranges is None else np.asarray(data.ranges, dtype=float)
        self._limits = np.full(n, np.inf) if data.time_limits is None else np.asarray(data.time_limits, dtype=float)
        self._makespan = data.objective == "makespan"
        self._prize = data.objective == "prize"
        from allocbench.core.compiled import kernel
        compiled = "allocbench.solvers.heuristics.routing_split_kernel"
        if self._prize:  # which tasks to skip is chosen too: the greedy prize decoder
            decoder, fits = kernel(compiled, "prize_split_batch"), kernel(compiled, "fits")
            if decoder is None or fits is None:
                from allocbench.solvers.heuristics.routing_split_loop import fits
                from allocbench.solvers.heuristics.routing_split_loop import prize_split_batch as decoder
            self._decode, self._fits = decoder, fits
        else:
            split = kernel(compiled, "split_batch")
            if split is None:
                from allocbench.solvers.heuristics.routing_split_loop import split_batch as split
            self._decode = split

    def split(self, orders: NDArray[np.int64]) -> NDArray[np.int64]:
        """The encoded solution of each giant tour (rows of ``orders``)."""
        orders = np.ascontiguousarray(np.atleast_2d(orders), dtype=np.int64)
        out = np.empty((len(orders), self.n_tasks + self.n_uavs), dtype=np.int64)
        if self._prize:
            self._decode(self._legs, self.n_uavs, orders, self._open, self._speeds, self._services, self._ranges,
                         self._limits, out, self._fits)
        else:
            self._decode(self._legs, self.n_uavs, orders, self._open, self._speeds, self._services, self._ranges,
                         self._limits, self._makespan, out)
        return out

    def evaluate(self, problem: Problem, orders: NDArray[np.int64]) -> NDArray[np.float64]:
        """Counted values of the split giant tours."""
        return problem.evaluate_many(self.split(orders))


def _de(problem: Problem, rng: np.random.Generator, population: int, scale_factor: float, crossover: float,
        generations: int | None, local_search: bool) -> None:
    tours = GiantTours(problem)
    size = tours.n_tasks
    if problem.budget < population:
        raise ValueError(f"budget {problem.budget} is smaller than the population {population}")
    members = np.argsort(rng.random((population, size)), axis=1)  # gene p: the task flown p-th
    fitness = tours.evaluate(problem, members)
    count = (problem.budget - population) // population if generations is None else generations
    for _ in range(count):
        picked = members[step_over(donor_draws(rng, population))]
        mutant = picked[:, 2] + scale_factor * (picked[:, 0] - picked[:, 1])
        take = rng.random(population) < crossover
        trial = np.where(take[:, None], rank_repair(mutant), members)
        trial_fitness = tours.evaluate(problem, trial)
        better = trial_fitness < fitness
        members[better], fitness[better] = trial[better], trial_fitness[better]
        if local_search:
            leader = int(np.argmin(fitness))
            members[leader], fitness[leader] = _improve(problem, tours, members[leader].copy(), float(fitness[leader]),
                                                        rng)


def _neighbours(order: NDArray[np.int64], rng: np.random.Generator, count: int) -> NDArray[np.int64]:
    """``count`` random relocate, exchange and reversal (2-opt) neighbours of a giant tour."""
    size = len(order)
    out = np.repeat(order[None, :], count, axis=0)
    moves = rng.integers(0, 3, count)
    picks = np.sort(rng.choice(size, size=(count, 2), replace=True), axis=1) if size > 1 else np.zeros((count, 2), int)
    for row, (move, (a, b)) in enumerate(zip(moves, picks)):
        if a == b:
            b = (a + 1) % size if size > 1 else a
            a, b = min(a, b), max(a, b)
        if move == 0:  # relocate the task at a to just after b
            out[row] = np.concatenate([order[:a], order[a + 1:b + 1], order[a:a + 1], order[b + 1:]])
        elif move == 1:  # exchange
            out[row, a], out[row, b] = order[b], order[a]
        else:  # reverse a..b
            out[row, a:b + 1] = order[a:b + 1][::-1]
    return out


def _improve(problem: Problem, tours: GiantTours, order: NDArray[np.int64], value: float,
             rng: np.random.Generator, rounds: int = 4, per_round: int = 25) -> tuple[NDArray[np.int64], float]:
    """A few rounds of random neighbours of ``order``, each counted; the best improving one is kept."""
    for _ in range(rounds):
        if problem.remaining < per_round:
            break
        candidates = _neighbours(order, rng, per_round)
        values = tours.evaluate(problem, candidates)
        best = int(np.argmin(values))
        if values[best] >= value:
            break
        order, value = candidates[best], float(values[best])
    return order, value


def run_routing_de(problem: Problem, rng: np.random.Generator, population: int, scale_factor: float,
                   crossover: float, generations: int | None) -> None:
    """The paper's DE on giant tours until the budget is spent (the harness keeps the best)."""
    _de(problem, rng, population, scale_factor, crossover, generations, local_search=False)


def run_memetic_routing(problem: Problem, rng: np.random.Generator, population: int) -> None:
    """The DE on giant tours (F 0.5, CR 0.9) with a counted local search on its best each generation."""
    _de(problem, rng, population, 0.5, 0.9, None, local_search=True)


def random_giant_tours(problem: Problem, rng: np.random.Generator) -> None:
    """Uniform random giant tours, split and counted, until the budget is spent."""
    tours = GiantTours(problem)
    while problem.remaining >= 1:
        k = int(min(_BATCH, problem.remaining))
        tours.evaluate(problem, np.argsort(rng.random((k, tours.n_tasks)), axis=1))


def nearest_neighbour_order(problem: Problem) -> Any:
    """The giant tour from UAV 0's base to the nearest task not yet flown, and so on; split once."""
    tours = GiantTours(problem)
    data: RoutingData = problem.extra
    n, m = data.n_uavs, data.n_tasks
    legs = np.asarray(data.legs)
    left, here, order = set(range(m)), 0, []
    while left:
        nearest = min(left, key=lambda j: (legs[here, n + j], j))
        order.append(nearest)
        left.remove(nearest)
        here = n + nearest
    return tuple(int(j) for j in tours.split(np.array([order]))[0])
