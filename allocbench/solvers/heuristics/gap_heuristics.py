"""Heuristics for the generalized assignment problem: the paper's DE on task -> UAV vectors, a tabu
search over shift and swap moves, Martello and Toth's regret greedy, and the baselines' gap forms.

An assignment is an integer vector, ``a[j]`` the UAV of task j. Everything a heuristic is scored by
goes through the counted :meth:`Problem.evaluate_many`; the ones that read the data directly
(repair, tabu moves, greedy ranking) declare how they charge that work.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from allocbench.core.problem import Problem
from allocbench.families import usable_pairs
from allocbench.solvers.base import register
from allocbench.solvers.heuristics.donors import any_distinct_donors, distinct_donors


def random_vectors(rng: np.random.Generator, count: int, problem: Problem) -> NDArray[np.int64]:
    """``count`` uniform task -> UAV vectors (blind to the data: forbidden pairs are penalised)."""
    return rng.integers(0, problem.n_uavs, (count, problem.n_tasks))


def _usable(problem: Problem) -> NDArray[np.bool_]:
    return usable_pairs(problem.costs, problem.weights, problem.capacities)


def _loads(problem: Problem, weights: NDArray[np.float64], vector: NDArray[np.int64]) -> NDArray[np.float64]:
    return np.bincount(vector, weights=weights[vector, np.arange(len(vector))], minlength=problem.n_uavs)


def repair(problem: Problem, costs: NDArray[np.float64], weights: NDArray[np.float64], usable: NDArray[np.bool_],
           vector: NDArray[np.int64]) -> NDArray[np.int64]:
    """Move tasks off overloaded UAVs, each time the move with the least cost increase per unit of
    weight freed onto a UAV that has room, until no UAV is overloaded or no such move is left.

    The data it reads is charged to the counted budget at the rate of an evaluation, which reads
    one (cost, weight) entry per task: ``entries / n_tasks`` evaluations (so repair and penalty
    are compared at an equal counted budget)."""
    vector = vector.copy()
    capacities = problem.capacities
    n_tasks = len(vector)
    tasks = np.arange(n_tasks)
    # a task on a forbidden pair goes to its cheapest usable UAV first
    bad = ~usable[vector, tasks]
    entries = n_tasks  # the loads: one weight per task
    if bad.any():
        cheapest = np.where(usable, costs, np.inf).argmin(axis=0)
        vector[bad] = cheapest[bad]
        entries += int(bad.sum()) * problem.n_uavs  # a column of costs per misplaced task
    loads = _loads(problem, np.where(usable, weights, 0.0), vector)
    problem.charge(entries / n_tasks)
    for _ in range(n_tasks):
        over = loads - capacities
        i = int(np.argmax(over))
        if over[i] <= 1e-9 * max(1.0, capacities[i]):
            break
        mine = np.flatnonzero(vector == i)
        room = capacities[:, None] - loads[:, None] - weights[:, mine] >= 0
        allowed = usable[:, mine] & room
        allowed[i] = False
        if not allowed.any():
            break
        problem.charge(2 * allowed.size / n_tasks)  # the costs and weights of i's tasks on every UAV
        rise = np.where(allowed, (costs[:, mine] - costs[i, mine]) / np.maximum(weights[i, mine], 1e-12), np.inf)
        k, t = np.unravel_index(int(np.argmin(rise)), rise.shape)
        j = mine[t]
        vector[j] = k
        loads[i] -= weights[i, j]
        loads[k] += weights[k, j]
    return vector


def run_gap_de(problem: Problem, rng: np.random.Generator, population: int, scale_factor: float,
               crossover: float, donors: str, generations: int | None, handling: str) -> NDArray[np.int64]:
    """The paper's DE carried to integer vectors (task -> UAV), as in the DE literature for
    assignment vectors: DE/rand/1 on the integer genes, rounded; a gene outside 0..n_uavs-1 is
    redrawn uniformly (DE's random reinitialisation of a bound violation); the paper's
    whole-vector crossover with probability CR; greedy strict selection. Constraints by
    ``handling``: ``penalty`` scores every vector with the counted, penalised evaluate;
    ``repair`` also moves tasks off overloaded UAVs (:func:`repair`) before evaluating."""
    n_uavs = problem.n_uavs
    fix = None
    if handling == "repair":
        costs, weights = problem.costs, problem.weights
        usable = _usable(problem)
        problem.charge(2 * problem.n_uavs)  # the usable pairs read every cost and weight once
        fix = lambda rows: np.array([repair(problem, costs, weights, usable, r) for r in rows])  # noqa: E731
    pop = random_vectors(rng, population, problem)
    if fix is not None:
        pop = fix(pop)
    fitness = problem.evaluate_many(pop)
    steps = (problem.budget - population) // population if generations is None else generations
    for _ in range(steps):
        picks = (any_distinct_donors(rng, population, 1) if donors == "include-target"
                 else distinct_donors(rng, population, 1))[0]
        genes = pop[picks]
        mutant = np.rint(genes[:, 2] + scale_factor * (genes[:, 0] - genes[:, 1])).astype(np.int64)
        outside = (mutant < 0) | (mutant >= n_uavs)
        if outside.any():
            mutant[outside] = rng.integers(0, n_uavs, int(outside.sum()))
        take = rng.random(population) < crossover
        trial = np.where(take[:, None], mutant, pop)
        if fix is not None:
            trial = fix(trial)
        trial_fitness = problem.evaluate_many(trial)
        better = trial_fitness < fitness
        pop[better], fitness[better] = trial[better], trial_fitness[better]
    return pop[int(np.argmin(fitness))]


def _regret_pass(costs: NDArray[np.float64], weights: NDArray[np.float64], capacities: NDArray[np.float64],
                 usable: NDArray[np.bool_], desirability: NDArray[np.float64],
                 complete: bool = False) -> NDArray[np.int64] | None:
    """Martello-Toth's MTHG construction: repeatedly place the task whose best UAV beats its
    second best by the most (the regret), then shift tasks to cheaper UAVs with room. When a task
    fits nowhere it returns None, or with ``complete`` the vector with the rest on their cheapest
    UAVs (infeasible)."""
    n_uavs, n_tasks = costs.shape
    owner = np.full(n_tasks, -1)
    loads = np.zeros(n_uavs)
    left = np.ones(n_tasks, dtype=bool)
    for _ in range(n_tasks):
        fits = usable & (loads[:, None] + weights <= capacities[:, None]) & left[None, :]
        if not fits[:, left].any(axis=0).all():
            if not complete:
                return None
            stuck = np.flatnonzero(left)  # no room anywhere: the cheapest usable UAV (infeasible, penalised)
            owner[stuck] = np.where(usable, costs, np.inf)[:, stuck].argmin(axis=0)
            return owner
        score = np.where(fits, desirability, np.inf)
        order = np.sort(score, axis=0)
        best, second = order[0], order[1] if n_uavs > 1 else np.full(n_tasks, np.inf)
        with np.errstate(invalid="ignore"):
            gap = np.where(np.isfinite(second), second - best, np.inf)
        regret = np.where(left & np.isfinite(best), gap, -np.inf)
        j = int(np.argmax(regret))
        i = int(np.argmin(score[:, j]))
        owner[j], loads[i], left[j] = i, loads[i] + weights[i, j], False
    improved = True
    while improved:
        improved = False
        for j in range(n_tasks):
            i = owner[j]
            room = usable[:, j] & (loads + weights[:, j] <= capacities)
            room[i] = False
            gain = np.where(room, costs[i, j] - costs[:, j], -np.inf)
            k = int(np.argmax(gain))
            if gain[k] > 1e-12 * max(1.0, abs(costs[i, j])):
                owner[j], loads[i], loads[k] = k, loads[i] - weights[i, j], loads[k] + weights[k, j]
                improved = True
    return owner


REGRET_CRITERIA = ("cost", "weight", "cost-per-weight", "best")


@register("regret-greedy", "heuristic",
          "Martello-Toth regret greedy (MTHG) with its shift improvement; deterministic",
          params={"criterion": "best"}, choices={"criterion": REGRET_CRITERIA}, deterministic=True,
          reads_costs=True, families=("gap",),
          accounting="reads costs and weights directly to rank (not counted); each criterion's result costs 1 "
                     "evaluation")
def regret_greedy(problem: Problem, rng: np.random.Generator) -> NDArray[np.int64] | None:
    """MTHG (Martello and Toth, *Knapsack Problems*, 1990, Section 7.4) with desirability c_ij,
    w_ij, or c_ij / w_ij (``criterion``), or all three keeping the best (``best``)."""
    costs, weights, capacities = problem.costs, problem.weights, problem.capacities
    usable = _usable(problem)
    chosen = problem.params.get("criterion", "best")
    with np.errstate(invalid="ignore", divide="ignore"):
        measures = {"cost": costs, "weight": weights, "cost-per-weight": costs / np.maximum(weights, 1e-12)}
    found = []
    for name in (measures if chosen == "best" else [chosen]):
        owner = _regret_pass(costs, weights, capacities, usable, np.where(usable, measures[name], np.inf),
                             complete=True)
        if owner is not None:
            found.append(owner)
    values = problem.evaluate_many(np.array(found))
    return found[int(np.argmin(values))]


def _over(load: NDArray[np.float64], capacity: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.maximum(load - capacity, 0.0)


@register("gap-tabu", "heuristic",
          "tabu search over shift and swap moves with an adaptive overload penalty (after Yagiura et al.)",
          params={"tenure": 0, "swaps": True}, reads_costs=True, families=("gap",),
          accounting="reads costs and weights to price moves; each move priced costs 1/n_tasks evaluation, "
                     "charged per iteration; every new best is scored by the harness")
def gap_tabu(problem: Problem, rng: np.random.Generator) -> NDArray[np.int64] | None:
    """Tabu search in the spirit of Yagiura, Ibaraki and Glover (INFORMS J. Computing 16(2), 2004):
    the objective cost + alpha * overload with alpha adapted (up by 10% after an infeasible step, down
    after a feasible one); each iteration takes the best non-tabu shift or swap move (a tabu move only
    if it gives a new best feasible solution); moving a task off a UAV forbids moving it back for
    ``tenure`` iterations (0: a random tenure in [n/4, n/2] tasks, redrawn per move). It starts from
    the regret greedy's solution when one exists, else from a random vector."""
    costs, weights, capacities = problem.costs, problem.weights, problem.capacities
    n_uavs, n_tasks = costs.shape
    usable = _usable(problem)
    price = np.where(usable, costs, np.inf)
    load_of = np.where(usable, weights, 0.0)
    tasks = np.arange(n_tasks)
    start = _regret_pass(costs, weights, capacities, usable, price)
    current = start if start is not None else np.where(usable, rng.random((n_uavs, n_tasks)), -1).argmax(axis=0)
    problem.charge(1.0, current)
    loads = _loads(problem, load_of, current)
    finite = price[np.isfinite(price)]
    spread = max(1.0, float(finite.max() - finite.min()) if finite.size else 1.0)
    alpha = spread / max(1e-12, float(np.median(load_of[usable])))
    tenure = int(problem.params.get("tenure", 0))
    use_swaps = bool(problem.params.get("swaps", True))
    tabu_until = np.zeros((n_uavs, n_tasks), dtype=np.int64)
    best_cost = float(price[current, tasks].sum()) if not _over(loads, capacities).any() else math.inf
    moves_per_iter = n_uavs * n_tasks + (n_tasks * (n_tasks - 1) // 2 if use_swaps else 0)
    step = 0
    while True:
        step += 1
        here = price[current, tasks]
        over_now = _over(loads, capacities)
        # shift task j to UAV i
        base = float(over_now.sum())
        new_to = _over(loads[:, None] + load_of, capacities[:, None]) - over_now[:, None]
        own = current
        new_from = _over(loads[own] - load_of[own, tasks], capacities[own]) - over_now[own]
        d_cost = price - here[None, :]
        d_over = new_to + new_from[None, :]
        d_over[own, tasks] = 0.0
        d_cost[own, tasks] = np.inf
        shift_value = d_cost + alpha * d_over
        tabu = tabu_until > step
        feasible_after = (base + d_over) <= 1e-9
        aspire = feasible_after & (here.sum() + d_cost < best_cost - 1e-9)
        shift_value = np.where(tabu & ~aspire, np.inf, shift_value)
        i_s, j_s = np.unravel_index(int(np.argmin(shift_value)), shift_value.shape)
        best_candidate = ("shift", float(shift_value[i_s, j_s]), int(i_s), int(j_s))
        if use_swaps and n_tasks > 1:
            a = current
            c_cross = price[a[None, :], tasks[:, None]]  # [j1, j2] = cost of task j1 on j2's UAV
            d_swap = c_cross + c_cross.T - here[:, None] - here[None, :]
            w_in = load_of[a[None, :], tasks[:, None]]  # [j1, j2] = weight of j1 on j2's UAV
            w_out = load_of[a, tasks]
            load_1 = loads[a][:, None] - w_out[:, None] + w_in.T   # UAV of j1 after: loses j1, gains j2
            load_2 = loads[a][None, :] - w_out[None, :] + w_in      # UAV of j2 after: loses j2, gains j1
            o1 = _over(load_1, capacities[a][:, None]) - over_now[a][:, None]
            o2 = _over(load_2, capacities[a][None, :]) - over_now[a][None, :]
            d_over_swap = o1 + o2
            value = d_swap + alpha * d_over_swap
            same = a[:, None] == a[None, :]
            value[same | np.tri(n_tasks, dtype=bool)] = np.inf
            swap_tabu = tabu[a[None, :], tasks[:, None]] | tabu[a[None, :], tasks[:, None]].T
            swap_aspire = ((base + d_over_swap) <= 1e-9) & (here.sum() + d_swap < best_cost - 1e-9)
            value = np.where(swap_tabu & ~swap_aspire, np.inf, value)
            j1, j2 = np.unravel_index(int(np.argmin(value)), value.shape)
            if value[j1, j2] < best_candidate[1]:
                best_candidate = ("swap", float(value[j1, j2]), int(j1), int(j2))
        if not math.isfinite(best_candidate[1]):
            tabu_until[:] = 0  # every move tabu: forget and go on
            problem.charge(moves_per_iter / n_tasks)
            continue
        length = tenure or int(rng.integers(max(1, n_tasks // 4), max(2, n_tasks // 2) + 1))
        if best_candidate[0] == "shift":
            _, _, i, j = best_candidate
            old = current[j]
            tabu_until[old, j] = step + length
            loads[old] -= load_of[old, j]
            loads[i] += load_of[i, j]
            current = current.copy()
            current[j] = i
        else:
            _, _, j1, j2 = best_candidate
            i1, i2 = current[j1], current[j2]
            tabu_until[i1, j1] = tabu_until[i2, j2] = step + length
            loads[i1] += load_of[i1, j2] - load_of[i1, j1]
            loads[i2] += load_of[i2, j1] - load_of[i2, j2]
            current = current.copy()
            current[j1], current[j2] = i2, i1
        infeasible = bool((_over(loads, capacities) > 1e-9 * np.maximum(1.0, capacities)).any())
        alpha = alpha * 1.1 if infeasible else alpha / 1.1
        cost = float(price[current, tasks].sum())
        if not infeasible and cost < best_cost - 1e-12 * max(1.0, abs(cost)):
            best_cost = cost
            problem.charge(moves_per_iter / n_tasks, current)
        else:
            problem.charge(moves_per_iter / n_tasks)
        if step % 64 == 0:
            loads = _loads(problem, load_of, current)  # no drift from the running sums
