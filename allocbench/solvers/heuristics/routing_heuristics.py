"""Heuristics for routing on giant tours: an order of the tasks, split into the UAVs' tours under their
limits (:mod:`.routing_split_loop`; for ``prize`` its greedy decoder, which also skips what does not
fit), then scored by the counted evaluate (for ``prize`` the negated prize, so lower is better here too).

* :func:`run_routing_de`: the paper's DE carried to routing as the literature carries a permutation
  DE: an individual is a giant tour (gene p the task flown p-th), DE/rand/1 on those permutations
  with the paper's rank repair, whole-vector crossover with probability CR, strict greedy
  selection; every trial split and counted.
* :func:`run_memetic_routing`: the same DE with a counted local search on tours
  (:mod:`.routing_descent`: relocate, exchange and 2-opt within a tour over each task's nearest
  points; for ``prize`` also inserting skipped tasks and swapping them in). For ``total`` and
  ``makespan`` each generation descends the DE's best giant tour once, and from then on kicks it
  (a double bridge: A B C D flown as A C B D) and descends the kick, keeping it when it is better: an
  iterated local search on the leader, the memetic scheme of the min-max multiple TSP literature
  (Wang et al. 2017). For ``prize`` it keeps the best tours found and each generation removes a
  share of their tasks at random and descends (ruin and recreate), or descends the DE's leader when
  that beats them. The descents are charged their leg reads (``n + m`` reads an evaluation).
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
from allocbench.solvers.heuristics.routing_descent import TourSearch
from allocbench.solvers.heuristics.routing_split import nearest_order

_BATCH = 100  # random search splits and evaluates this many orders at a time


class GiantTours:
    """Splits giant tours of one routing problem into encoded solutions (compiled where numba is)."""

    def __init__(self, problem: Problem) -> None:
        data: RoutingData = problem.extra
        n, m = data.n_uavs, data.n_tasks
        self.n_uavs, self.n_tasks = n, m
        # writable copies: numba types a read-only array apart, so the problem's own (frozen) arrays would
        # compile the kernels again inside a run, after the warm-up
        self._legs = np.array(data.legs, dtype=float)
        self._open = bool(data.open)
        fields = data.filled()
        self._speeds, self._services, self._ranges, self._limits = (fields.speeds, fields.services, fields.ranges,
                                                                     fields.time_limits)
        self._makespan = data.objective == "makespan"
        self.prize = self._prize = data.objective == "prize"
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
    polished = np.zeros(population, dtype=bool)  # members that are a descent's result
    search = TourSearch(problem, tours.split) if local_search else None
    incumbent: tuple[NDArray[np.int64], NDArray[np.int64], float] | None = None  # prize: the best tours
    count = (problem.budget - population) // population if generations is None else generations
    for _ in range(count):
        picked = members[step_over(donor_draws(rng, population))]
        mutant = picked[:, 2] + scale_factor * (picked[:, 0] - picked[:, 1])
        take = rng.random(population) < crossover
        trial = np.where(take[:, None], rank_repair(mutant), members)
        trial_fitness = tours.evaluate(problem, trial)
        better = trial_fitness < fitness
        members[better], fitness[better] = trial[better], trial_fitness[better]
        polished[better] = False
        if search is None:
            continue
        leader = int(np.argmin(fitness))
        if tours.prize:
            incumbent = _prize_step(problem, search, tours, members[leader], float(fitness[leader]), incumbent, rng)
            continue
        if polished[leader]:
            improved = search.improve(problem, _double_bridge(members[leader], rng), rng, members[leader])
        else:
            improved = search.improve(problem, members[leader], rng)
        value = float(tours.evaluate(problem, improved[None, :])[0])
        if value < fitness[leader] or (value <= fitness[leader] and not polished[leader]):
            members[leader], fitness[leader] = improved, value
        polished[leader] = True


_RUIN_SHARE = 0.3  # prize: the share of the visited tasks a kick removes (of 0.05, 0.15 and 0.3 tried on the
# committed domain instances, 0.3 did best on 5 x 30 and no worse elsewhere)


def _prize_step(problem: Problem, search: TourSearch, tours: GiantTours, leader: NDArray[np.int64], value: float,
                incumbent: tuple[NDArray[np.int64], NDArray[np.int64], float] | None,
                rng: np.random.Generator) -> tuple[NDArray[np.int64], NDArray[np.int64], float]:
    """One step of the prize search on tours: the DE's leader descended when it beats the best tours
    so far, else those tours kicked (some tasks removed) and descended; kept when not worse (counted)."""
    if incumbent is None or value < incumbent[2]:
        route, size = search.tours(tours.split(leader)[0])
        search.descend(problem, route, size, rng)
    else:
        route, size, active = search.ruin(incumbent[0], incumbent[1], rng, _RUIN_SHARE)
        search.descend(problem, route, size, rng, active)
    found = float(problem.evaluate_many(search.encoded(route, size)[None, :])[0])
    if incumbent is None or found <= incumbent[2]:
        return route, size, found
    return incumbent


def _double_bridge(order: NDArray[np.int64], rng: np.random.Generator) -> NDArray[np.int64]:
    """The giant tour A B C D cut at three random places, flown as A C B D (a kick out of a local optimum)."""
    if len(order) < 4:
        return order[::-1].copy()
    a, b, c = np.sort(rng.choice(np.arange(1, len(order)), size=3, replace=False))
    return np.concatenate([order[:a], order[b:c], order[a:b], order[c:]])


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
    return tuple(int(j) for j in tours.split(np.array([nearest_order(problem.extra)]))[0])
