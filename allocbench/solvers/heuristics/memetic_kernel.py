"""memetic-de's generations, compiled (numba): the numpy loop of
:func:`allocbench.solvers.heuristics.memetic_de.run_memetic_de` statement for statement (the same trials from
the same draws, the same polish, charges, selection and adaptation), with the trials evaluated, the
polish charged and each new best scored by the harness's compiled counted evaluation
(:mod:`allocbench.core.counted_kernel`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from allocbench.core.counted_kernel import _block_sum, _pairwise_sum, charge, count_batch
from allocbench.solvers.heuristics.memetic_de import _TINY_F
from allocbench.solvers.heuristics.paper_de_kernel import _stable_order
from allocbench.solvers.heuristics.two_exchange_kernel import two_exchange_batch


@njit(cache=True)
def _truncated_cauchy(mu_f, u):  # pragma: no cover - compiled
    """memetic_de.truncated_cauchy (the same libm calls)."""
    lower = 0.5 + math.atan(-mu_f / 0.1) / math.pi
    f = mu_f + 0.1 * math.tan(math.pi * (lower + (1.0 - u) * (1.0 - lower) - 0.5))
    return min(f, 1.0) if f > 0.0 else _TINY_F


@njit(cache=True)
def memetic_generations(counter, costs, keys, fit, u_block, z_block, n_top, rate, mu, entries, best_perm,
                        n_uavs, n_tasks, first, step):  # pragma: no cover - compiled
    """Run the generations of one block of draws in place (``keys``, ``fit``; ``mu`` = [mu_F,
    mu_CR, best cost]; ``entries`` = [entries used, entry limit]; ``best_perm``). Returns True
    when the run is over: the budget, or the counter stopped it."""
    n, size = keys.shape
    trials = np.empty((n, size))
    trial_keys = np.empty((n, size))
    f = np.empty(n)
    cr = np.empty(n)
    perms = np.empty((n, size), dtype=np.int64)
    tasks = np.empty((n, n_uavs), dtype=np.int64)
    row = np.empty(n_uavs, dtype=np.int64)
    values = np.empty(n)
    start = np.empty(n)
    picked = np.empty(size)
    order = np.empty(size, dtype=np.int64)
    buffer = np.empty(size, dtype=np.int64)
    no_keys = np.empty(0)
    no_tasks = np.empty(0, dtype=np.int64)
    for g in range(u_block.shape[0]):
        if entries[0] + size > entries[1]:
            return True
        u, z = u_block[g], z_block[g]
        ranked = np.argsort(fit, kind="mergesort")  # stable, as np.argsort(kind="stable")
        for i in range(n):  # memetic_de._variation
            fi = _truncated_cauchy(mu[0], u[i, 0])
            f[i] = fi
            cr[i] = min(max(mu[1] + 0.1 * z[i], 0.0), 1.0)
            pb = ranked[min(int(u[i, 1] * n_top), n_top - 1)]
            r1 = min(int(u[i, 2] * (n - 1)), n - 2)
            if r1 >= i:
                r1 += 1
            r2 = min(int(u[i, 3] * (n - 2)), n - 3)
            if r2 >= min(i, r1):
                r2 += 1
            if r2 >= max(i, r1):
                r2 += 1
            jrand = min(int(u[i, 4] * size), size - 1)
            for d in range(size):
                if u[i, 5 + d] < cr[i] or d == jrand:
                    trials[i, d] = keys[i, d] + fi * (keys[pb, d] - keys[i, d]) + fi * (keys[r1, d] - keys[r2, d])
                else:
                    trials[i, d] = keys[i, d]
        count = min(n, (entries[1] - entries[0]) // size)  # memetic_de.run_memetic_de's polish
        if count == 0:
            return True
        for t in range(count):
            _stable_order(trials[t], no_keys, order, buffer)
            for rank in range(size):
                perms[t, order[rank]] = rank
            for i in range(n_uavs):
                tasks[t, i] = perms[t, i] if perms[t, i] < n_tasks else -1
        if count_batch(counter, tasks[:count], values) < count:
            return True
        entries[0] += count * size
        for t in range(count):
            for d in range(size):
                picked[d] = costs[d, perms[t, d]]
            start[t] = 0.0 + (_block_sum(picked, 0, size) if size <= 128 else _pairwise_sum(picked, 0, size))
        if size >= 2:
            polished, spent = two_exchange_batch(costs, perms[:count], start[:count], 1e-12, entries[0], entries[1],
                                                 first, step)
        else:
            polished, spent = start[:count].copy(), np.zeros(count, dtype=np.int64)
        for t in range(count):
            if spent[t]:
                entries[0] += spent[t]
                if not charge(counter, spent[t] / size, no_tasks):
                    return True
            if polished[t] < mu[2] - 1e-12 * max(1.0, abs(polished[t])):
                mu[2] = polished[t]
                best_perm[:] = perms[t]
                for i in range(n_uavs):
                    row[i] = perms[t, i] if perms[t, i] < n_tasks else -1
                if not charge(counter, 0.0, row):
                    return True
            in_order = np.sort(trials[t])  # Lamarckian write-back: keys whose ranks spell the polished perm
            for d in range(size):
                trial_keys[t, d] = in_order[perms[t, d]]
        total = square = total_cr = 0.0
        successes = 0
        for t in range(count):
            if polished[t] <= fit[t]:
                if polished[t] < fit[t]:
                    total += f[t]
                    square += f[t] * f[t]
                    total_cr += cr[t]
                    successes += 1
                keys[t] = trial_keys[t]
                fit[t] = polished[t]
        if successes:
            mu[0] = (1 - rate) * mu[0] + rate * (square / total)
            mu[1] = (1 - rate) * mu[1] + rate * (total_cr / successes)
    return False
