"""The move loop of gap-anneal in plain Python: numba compiles this same function
(:mod:`allocbench.solvers.heuristics.gap_anneal_kernel`), and it runs as it is where numba is missing, making
the same moves from the same random numbers."""

from __future__ import annotations

import math


def anneal_moves(costs, weights, capacities, usable, candidates, owner, loads, penalties, draws, temperatures,  # noqa: PLR0913
                 best_owner, best_cost, adapt_every, penalty_range):
    """Run one move per row of ``draws`` (4 uniforms: kind, first task, second task or UAV,
    acceptance) at the matching ``temperatures``; update ``owner``, ``loads``, ``penalties`` and
    ``best_owner`` in place. Returns the best feasible cost seen (``best_cost`` if none better).

    A shift moves a task to one of its ``candidates`` (a row per task: its cheapest usable UAVs, -1
    padded), a swap exchanges the UAVs of two tasks; a move onto an unusable pair, or of a task to
    the UAV it is on, is not made. The value of a state is its cost plus each UAV's penalty times its
    overload; a worse value is accepted with probability exp(-rise / T). Every ``adapt_every``
    moves each overloaded UAV's penalty rises by 10% and each other's falls by 1%, within
    ``penalty_range`` (low, high).
    """
    n_uavs, n_tasks = costs.shape
    cost = 0.0
    for j in range(n_tasks):
        cost += costs[owner[j], j]
    over = 0.0
    for i in range(n_uavs):
        over += max(loads[i] - capacities[i], 0.0)
    for k in range(draws.shape[0]):
        kind, first, second, chance = draws[k, 0], draws[k, 1], draws[k, 2], draws[k, 3]
        temperature = temperatures[k]
        j = int(first * n_tasks)
        a = owner[j]
        if kind < 0.5 or n_tasks < 2:
            i = candidates[j, int(second * candidates.shape[1])]
            if i == a or i < 0 or not usable[i, j]:
                continue
            d_cost = costs[i, j] - costs[a, j]
            new_a, new_i = loads[a] - weights[a, j], loads[i] + weights[i, j]
            d_over_a = max(new_a - capacities[a], 0.0) - max(loads[a] - capacities[a], 0.0)
            d_over_i = max(new_i - capacities[i], 0.0) - max(loads[i] - capacities[i], 0.0)
            rise = d_cost + penalties[a] * d_over_a + penalties[i] * d_over_i
            if rise <= 0.0 or (temperature > 0.0 and chance < math.exp(-rise / temperature)):
                owner[j] = i
                loads[a], loads[i] = new_a, new_i
                cost += d_cost
                over += d_over_a + d_over_i
        else:
            t = int(second * (n_tasks - 1))
            if t >= j:
                t += 1
            b = owner[t]
            if a == b or not usable[b, j] or not usable[a, t]:
                continue
            d_cost = costs[b, j] + costs[a, t] - costs[a, j] - costs[b, t]
            new_a = loads[a] - weights[a, j] + weights[a, t]
            new_b = loads[b] - weights[b, t] + weights[b, j]
            d_over_a = max(new_a - capacities[a], 0.0) - max(loads[a] - capacities[a], 0.0)
            d_over_b = max(new_b - capacities[b], 0.0) - max(loads[b] - capacities[b], 0.0)
            rise = d_cost + penalties[a] * d_over_a + penalties[b] * d_over_b
            if rise <= 0.0 or (temperature > 0.0 and chance < math.exp(-rise / temperature)):
                owner[j], owner[t] = b, a
                loads[a], loads[b] = new_a, new_b
                cost += d_cost
                over += d_over_a + d_over_b
        if over <= 1e-9 and cost < best_cost - 1e-9 * max(1.0, abs(cost)):
            # recompute from scratch: running sums drift, and a best is kept only if exactly feasible
            exact_cost = 0.0
            for q in range(n_tasks):
                exact_cost += costs[owner[q], q]
            for i in range(n_uavs):
                loads[i] = 0.0
            for q in range(n_tasks):
                loads[owner[q]] += weights[owner[q], q]
            feasible = True
            for i in range(n_uavs):
                if loads[i] > capacities[i]:
                    feasible = False
            cost = exact_cost
            over = 0.0
            for i in range(n_uavs):
                over += max(loads[i] - capacities[i], 0.0)
            if feasible and exact_cost < best_cost:
                best_cost = exact_cost
                for q in range(n_tasks):
                    best_owner[q] = owner[q]
        if (k + 1) % adapt_every == 0:
            for i in range(n_uavs):
                if loads[i] > capacities[i] + 1e-9:
                    penalties[i] = min(penalties[i] * 1.1, penalty_range[1])
                else:
                    penalties[i] = max(penalties[i] * 0.99, penalty_range[0])
    return best_cost
