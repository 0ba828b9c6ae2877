"""paper-de's generations, compiled (numba): the numpy loop of
:func:`allocbench.solvers.heuristics.paper_de.run_paper_de` statement for statement (the same mutant, the same
stable rank repair, the same trials from the same random draws), with each generation's trials
evaluated by the harness's compiled counted evaluation (:func:`allocbench.core.counted_kernel.count_batch`).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from allocbench.core.counted_kernel import count_batch

_INSERTION = 24  # rows up to this long are sorted by insertion, longer ones by merging
_COUNTED = 16  # stable tie-break: rows up to this long are ranked by counting (no branches to mispredict)


@njit(cache=True)
def _before(mutant, keys, a, b):  # pragma: no cover - compiled
    """Whether dimension a sorts strictly before b: by value, then (random ties) by key."""
    if mutant[a] != mutant[b]:
        return mutant[a] < mutant[b]
    return keys.shape[0] > 0 and keys[a] < keys[b]


@njit(cache=True)
def _stable_order(mutant, keys, order, buffer):  # pragma: no cover - compiled
    """``order`` = the dimensions sorted by (value, key), equal ones in dimension order: numpy's
    stable argsort, or lexsort((keys, mutant)) when ``keys`` is not empty."""
    size = mutant.shape[0]
    for d in range(size):
        order[d] = d
    if size <= _INSERTION and keys.shape[0] == 0:
        for d in range(1, size):  # the common case, written out: about twice as fast
            item = order[d]
            value = mutant[item]
            k = d
            while k > 0 and value < mutant[order[k - 1]]:
                order[k] = order[k - 1]
                k -= 1
            order[k] = item
        return
    if size <= _INSERTION:
        for d in range(1, size):
            item = order[d]
            k = d
            while k > 0 and _before(mutant, keys, item, order[k - 1]):
                order[k] = order[k - 1]
                k -= 1
            order[k] = item
        return
    width = 1
    source, target = order, buffer
    in_order = True
    while width < size:
        for lo in range(0, size, 2 * width):
            mid, hi = min(lo + width, size), min(lo + 2 * width, size)
            a, b, out = lo, mid, lo
            while a < mid and b < hi:
                if _before(mutant, keys, source[b], source[a]):  # a wins ties: stable
                    target[out] = source[b]
                    b += 1
                else:
                    target[out] = source[a]
                    a += 1
                out += 1
            while a < mid:
                target[out] = source[a]
                a += 1
                out += 1
            while b < hi:
                target[out] = source[b]
                b += 1
                out += 1
        source, target = target, source
        in_order = not in_order
        width *= 2
    if not in_order:
        order[:] = source


@njit(cache=True)
def _donors(draws, step, g, t):  # pragma: no cover - compiled
    """Target t's donors in generation g: paper_de.step_over of the raw draws, or, with ``step``
    False, the donors themselves."""
    r1, r2, r3 = draws[0, g, t], draws[1, g, t], draws[2, g, t]
    if not step:
        return r1, r2, r3
    r1 += r1 >= t
    lo, hi = min(t, r1), max(t, r1)
    r2 += r2 >= lo
    r2 += r2 >= hi
    first, last = min(lo, r2), max(hi, r2)
    middle = t + r1 + r2 - first - last
    r3 += r3 >= first
    r3 += r3 >= middle
    r3 += r3 >= last
    return r1, r2, r3


@njit(cache=True)
def de_generations(counter, population, fitness, draws, step, take_block, keys_block, scale,
                   n_uavs, n_tasks, best_perm, best_cost):  # pragma: no cover - compiled
    """Run ``len(take_block)`` generations in place on ``population`` and ``fitness``; the best
    trial goes to ``best_perm`` and ``best_cost[0]``. ``draws`` (3, generations, Np) are
    :func:`allocbench.solvers.heuristics.paper_de.donor_draws` (``step`` True) or the donors themselves.
    Returns False when the counter stopped the run (the budget, the time limit): the trials of that
    generation are then not selected, as in the numpy loop, where ``evaluate_many`` raises."""
    n_pop, size = population.shape
    trial = np.empty((n_pop, size), dtype=np.int64)
    tasks = np.empty((n_pop, n_uavs), dtype=np.int64)
    values = np.empty(n_pop)
    mutant = np.empty(size)
    order = np.empty(size, dtype=np.int64)
    buffer = np.empty(size, dtype=np.int64)
    no_keys = np.empty(0)
    for g in range(take_block.shape[0]):
        for t in range(n_pop):
            if take_block[g, t]:
                r1, r2, r3 = _donors(draws, step, g, t)
                for d in range(size):
                    mutant[d] = population[r3, d] + scale * (population[r1, d] - population[r2, d])
                if keys_block.shape[0] == 0 and size <= _COUNTED:
                    # the stable rank of each dimension, counted without branches: the dimensions
                    # with a smaller value, and the equal ones before it
                    for d in range(size):
                        value = mutant[d]
                        rank = 0
                        for e in range(size):
                            rank += (mutant[e] < value) | ((mutant[e] == value) & (e < d))
                        trial[t, d] = rank
                else:
                    if keys_block.shape[0] > 0:
                        _stable_order(mutant, keys_block[g, t], order, buffer)
                    else:
                        _stable_order(mutant, no_keys, order, buffer)
                    for rank in range(size):
                        trial[t, order[rank]] = rank
            else:
                trial[t] = population[t]
            for i in range(n_uavs):
                task = trial[t, i]
                tasks[t, i] = task if task < n_tasks else -1
        if count_batch(counter, tasks, values) < n_pop:
            return False
        leader = 0
        for t in range(n_pop):
            if values[t] < fitness[t]:
                population[t] = trial[t]
                fitness[t] = values[t]
            if values[t] < values[leader]:
                leader = t
        if values[leader] < best_cost[0]:
            best_cost[0] = values[leader]
            best_perm[:] = trial[leader]
    return True
