"""memetic-de: random-key DE with JADE-style adaptive F and CR, plus 2-exchange local search.

Notes
-----
* Coding: an individual is a vector of random keys in [0, 1); it decodes to the permutation of
  their ranks (UAV i takes task rank(key_i)), so every key vector is feasible.
* Variation: DE/current-to-pbest/1 with binomial crossover; each trial draws its own
  F ~ Cauchy(mu_F, 0.1) conditioned on F > 0 (JADE resamples while <= 0; here the same
  distribution by inverse transform, one uniform per trial), capped at 1, and CR ~ N(mu_CR, 0.1) clipped to
  [0, 1]; successful values move mu_F (Lehmer mean) and mu_CR (arithmetic mean) with rate 0.1 [1]_.
* Local search: best-improvement 2-exchange on the decoded permutation until no swap of two
  UAVs' tasks lowers the cost; the improved permutation is written back into the keys
  (Lamarckian). A swap's change is Delta = c[i, p_j] + c[j, p_i] - c[i, p_i] - c[j, p_j], O(1).
* Budget: a full evaluation reads ``size`` cost entries and counts 1; a swap delta reads 4 and
  counts 4 / size of an evaluation. The solver keeps an exact tally of entries read and never
  exceeds ``budget * size`` of them; ``nfe`` is that tally divided by ``size``, rounded up. The
  first full neighbourhood of a local search costs size (size - 1) / 2 deltas, each later step
  2 (size - 2) + 1 (only the rows of the two swapped UAVs change).

References
----------
.. [1] J. Zhang and A. C. Sanderson, "JADE: adaptive differential evolution with optional
   external archive", IEEE Trans. Evol. Comput. 13(5) (2009), 945-958.
.. [2] P. Moscato, "On evolution, search, optimization, genetic algorithms and martial arts:
   towards memetic algorithms", Caltech Concurrent Computation Program report 826 (1989).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from allocbench.core.problem import Problem
from allocbench.solvers.base import register
from allocbench.solvers.heuristics.encoding import padded_costs, permutations
from allocbench.solvers.heuristics.paper_de import rank_repair


@dataclass(frozen=True)
class MemeticConfig:
    """memetic-de's parameters: population, p-best share, JADE adaptation rate and start means."""

    population: int = 20
    p_best: float = 0.2
    adapt_rate: float = 0.1
    mu_f: float = 0.5
    mu_cr: float = 0.5


class EntryBudget:
    """Counts cost-matrix entries read, in units where a full evaluation reads ``size`` entries.

    With a ``problem``, every spend is charged to the harness's count (``problem.charge``), so the
    harness, not this tally, decides the run's evaluations; the exact integer tally only lets the
    solver stop before it would be stopped.
    """

    def __init__(self, budget_evals: int, size: int, problem: Problem | None = None) -> None:
        self.size = size
        self.limit = budget_evals * size
        self.used = 0
        self.problem = problem

    def can(self, entries: int) -> bool:
        return self.used + entries <= self.limit

    def spend(self, entries: int) -> None:
        self.used += entries
        if self.problem is not None:
            self.problem.charge(entries / self.size)

    @property
    def nfe(self) -> int:
        return -(-self.used // self.size)


def two_exchange(costs: NDArray[np.float64], perm: NDArray[np.int64], budget: EntryBudget | None = None,
                 tol: float = 1e-12) -> tuple[NDArray[np.int64], float, bool]:
    """Best-improvement 2-exchange from ``perm`` until no swap improves (or the budget runs out).

    Returns the permutation, its cost and whether it is a 2-exchange local optimum. Runs the
    compiled loop of :mod:`allocbench.solvers.heuristics.two_exchange_kernel` (the same swaps, the same
    values), charging its swaps in one call, or :func:`two_exchange_numpy` where numba is missing.
    """
    from allocbench.core.compiled import kernel
    two_exchange_steps = kernel("allocbench.solvers.heuristics.two_exchange_kernel", "two_exchange_steps")
    if two_exchange_steps is None:
        return two_exchange_numpy(costs, perm, budget, tol)
    size = len(perm)
    perm = np.array(perm, dtype=np.int64)
    cost = float(costs[np.arange(size), perm].sum())
    if size < 2:
        return perm, cost, True
    first = size * (size - 1) // 2 * 4
    if budget is not None:
        if not budget.can(first):
            return perm, cost, False
        budget.spend(first)
    step = (2 * (size - 2) + 1) * 4
    used, limit = (budget.used, budget.limit) if budget is not None else (0, np.iinfo(np.int64).max)
    cost, local, swaps = two_exchange_steps(np.ascontiguousarray(costs, dtype=np.float64), perm, cost,
                                            tol * max(1.0, abs(cost)), used, limit, step)
    if budget is not None and swaps:
        budget.spend(swaps * step)
    return perm, float(cost), bool(local)


def two_exchange_numpy(costs: NDArray[np.float64], perm: NDArray[np.int64], budget: EntryBudget | None = None,
                       tol: float = 1e-12) -> tuple[NDArray[np.int64], float, bool]:
    """:func:`two_exchange` in numpy, the reference the compiled loop is tested against."""
    size = len(perm)
    perm = perm.copy()
    if size < 2:
        return perm, float(costs[np.arange(size), perm].sum()), True
    first = size * (size - 1) // 2 * 4
    if budget is not None:
        if not budget.can(first):
            return perm, float(costs[np.arange(size), perm].sum()), False
        budget.spend(first)
    assigned = costs[:, perm]                 # assigned[a, b] = c[a, perm[b]]
    own = np.diag(assigned).copy()
    delta = assigned + assigned.T - own[:, None] - own[None, :]
    np.fill_diagonal(delta, np.inf)
    cost = float(own.sum())
    step = (2 * (size - 2) + 1) * 4
    scale = tol * max(1.0, abs(cost))
    while True:
        flat = int(np.argmin(delta))
        i, j = divmod(flat, size)
        if delta[i, j] >= -scale:
            return perm, cost, True
        if budget is not None:
            if not budget.can(step):
                return perm, cost, False
            budget.spend(step)
        cost += float(delta[i, j])
        perm[i], perm[j] = perm[j], perm[i]
        assigned[:, i] = costs[:, perm[i]]
        assigned[:, j] = costs[:, perm[j]]
        own[i], own[j] = assigned[i, i], assigned[j, j]
        for k in (i, j):
            row = assigned[k, :] + assigned[:, k] - own[k] - own
            delta[k, :] = row
            delta[:, k] = row
        np.fill_diagonal(delta, np.inf)


def _ranks(keys: NDArray[np.float64]) -> NDArray[np.int64]:
    order = np.argsort(keys, kind="stable")
    ranks = np.empty_like(order)
    ranks[order] = np.arange(len(keys))
    return ranks


def _keys_for(perm: NDArray[np.int64], keys: NDArray[np.float64]) -> NDArray[np.float64]:
    """Reorder ``keys`` so that their ranks spell ``perm`` (Lamarckian write-back)."""
    return np.sort(keys)[perm]


_BLOCK = 32        # generations whose random numbers are drawn at once
_TINY_F = 1e-12    # an F drawn at the truncation point (probability ~1e-16): Cauchy's support is open


def truncated_cauchy(mu_f: float, u: float) -> float:
    """F ~ Cauchy(mu_F, 0.1) conditioned on F > 0, capped at 1, by inverse transform of one
    uniform ``u`` in [0, 1): the distribution JADE's redraw-while-<=-0 gives, from a fixed number
    of random numbers (so draws can be made ahead, and a compiled loop makes the same ones)."""
    lower = 0.5 + math.atan(-mu_f / 0.1) / math.pi  # the Cauchy CDF at 0
    f = mu_f + 0.1 * math.tan(math.pi * (lower + (1.0 - u) * (1.0 - lower) - 0.5))
    return min(f, 1.0) if f > 0.0 else _TINY_F


def _variation(keys: NDArray[np.float64], fit: NDArray[np.float64], mu_f: float, mu_cr: float,
               u: NDArray[np.float64], z: NDArray[np.float64], n_top: int) -> tuple[NDArray[np.float64], ...]:
    """One generation's trials, F and CR from its draws (``u``: n x (5 + size) uniforms, ``z``: n
    normals): DE/current-to-pbest/1 and binomial crossover, all from the population at its start."""
    n, size = keys.shape
    order = np.argsort(fit, kind="stable")
    f = np.array([truncated_cauchy(mu_f, float(x)) for x in u[:, 0]])
    cr = np.clip(mu_cr + 0.1 * z, 0.0, 1.0)
    pbest = order[np.minimum((u[:, 1] * n_top).astype(np.int64), n_top - 1)]
    index = np.arange(n)
    r1 = np.minimum((u[:, 2] * (n - 1)).astype(np.int64), n - 2)
    r1 += r1 >= index                      # r1 != i
    r2 = np.minimum((u[:, 3] * (n - 2)).astype(np.int64), n - 3)
    r2 += r2 >= np.minimum(index, r1)      # then past the smaller and the larger excluded index
    r2 += r2 >= np.maximum(index, r1)
    jrand = np.minimum((u[:, 4] * size).astype(np.int64), size - 1)
    mutant = keys + f[:, None] * (keys[pbest] - keys) + f[:, None] * (keys[r1] - keys[r2])
    cross = u[:, 5:] < cr[:, None]
    cross[index, jrand] = True
    return np.where(cross, mutant, keys), f, cr


def _adapted(mu: float, rate: float, values: NDArray[np.float64], lehmer: bool) -> float:
    """JADE's update of mu_F (Lehmer mean) or mu_CR (arithmetic mean), summed left to right."""
    total = square = 0.0
    for v in values:
        total += float(v)
        square += float(v) * float(v)
    return (1 - rate) * mu + rate * (square / total if lehmer else total / len(values))


def _compiled_generations() -> Any:
    from allocbench.core.compiled import kernel
    return kernel("allocbench.solvers.heuristics.memetic_kernel", "memetic_generations")


def run_memetic_de(problem: Problem, rng: np.random.Generator, config: MemeticConfig = MemeticConfig(),
                   compiled: bool | None = None) -> tuple[int | None, ...]:
    """Run memetic-de until the entry budget (budget x size cost entries) is spent, a generation
    at a time.

    A generation draws every trial's F, CR, donors and crossover at once from the population at
    its start (JADE's synchronous update [1]_), evaluates the decoded trials in one counted
    evaluation, polishes them, then charges each polish (4 / size of an evaluation per swap delta)
    and logs each new best in trial order, so the harness scores every best itself; then
    one-to-one selection. The random numbers come in blocks of generations, a fixed number per
    trial (F by :func:`truncated_cauchy`).

    ``compiled``: None runs the generations compiled (:mod:`allocbench.solvers.heuristics.memetic_kernel`,
    counted by the harness's compiled evaluation) where numba is available, False the numpy loop
    below; the two make the same run from the same seed (tested). :func:`run_memetic_de_steady`,
    the per-trial loop the generations replaced, is kept as a reference.
    """
    from allocbench.core.compiled import kernel
    # None where numba is missing or switched off: the numpy 2-exchange, one trial at a time
    two_exchange_batch = kernel("allocbench.solvers.heuristics.two_exchange_kernel", "two_exchange_batch")
    step_block = None if compiled is False else _compiled_generations()
    if compiled and step_block is None:
        raise RuntimeError("the compiled memetic-de loop needs numba, which cannot be imported")
    codec = permutations(problem)
    costs = padded_costs(problem)
    size = codec.size
    budget = EntryBudget(problem.budget, size, problem)
    best: list = [math.inf, np.arange(size)]  # the best cost polished so far and its permutation
    first, step = size * (size - 1) // 2 * 4, (2 * (size - 2) + 1) * 4

    def polish(keys: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]] | None:
        count = min(len(keys), (budget.limit - budget.used) // size)
        if count == 0:
            return None
        keys = keys[:count]
        perms = rank_repair(keys)  # each row's keys decode to the permutation of their ranks
        codec.evaluate(problem, perms)  # the decoded trials: one counted evaluation each
        budget.used += count * size     # already charged by evaluate
        start = costs[np.arange(size)[None, :], perms].sum(axis=1)
        if size >= 2 and two_exchange_batch is not None:
            polished, spent = two_exchange_batch(costs, perms, start, 1e-12, budget.used, budget.limit, first, step)
        else:
            polished, spent = start.copy(), np.zeros(count, dtype=np.int64)
        for t in range(count):
            if size >= 2 and two_exchange_batch is None:
                perms[t], polished[t], _ = two_exchange_numpy(costs, perms[t], budget)
            elif spent[t]:
                budget.spend(int(spent[t]))
            if polished[t] < best[0] - 1e-12 * max(1.0, abs(polished[t])):
                best[0], best[1] = float(polished[t]), perms[t].copy()
                problem.charge(0.0, codec.tasks(perms[t]))  # log a new best (the harness scores it itself)
        return np.take_along_axis(np.sort(keys, axis=1), perms, axis=1), polished

    found = polish(rng.random((config.population, size)))
    if found is None:
        return codec.assignment(np.arange(size))
    keys, fit = found
    keys, fit = np.ascontiguousarray(keys), np.ascontiguousarray(fit)
    n = len(keys)
    n_top = max(1, int(round(config.p_best * n)))
    mu = np.array([config.mu_f, config.mu_cr, best[0]])
    ended = False
    while not ended and n >= 4 and budget.can(size):
        u_block = rng.random((_BLOCK, n, 5 + size))
        z_block = rng.standard_normal((_BLOCK, n))
        if step_block is not None:
            entries = np.array([budget.used, budget.limit], dtype=np.int64)
            mu[2] = best[0]
            best_perm = best[1].copy()
            with problem.compiled_counter(_BLOCK * n, _BLOCK * n) as counter:
                ended = step_block(counter, costs, keys, fit, u_block, z_block, n_top, config.adapt_rate, mu, entries,
                                   best_perm, codec.n_uavs, codec.n_tasks, first, step)
            budget.used = int(entries[0])
            best[0], best[1] = float(mu[2]), best_perm
            continue
        for u, z in zip(u_block, z_block):
            if not budget.can(size):
                ended = True
                break
            trials, f, cr = _variation(keys, fit, float(mu[0]), float(mu[1]), u, z, n_top)
            found = polish(trials)
            if found is None:
                ended = True
                break
            trial_keys, trial_fit = found
            k = len(trial_fit)
            better, success = trial_fit <= fit[:k], trial_fit < fit[:k]
            keys[:k][better], fit[:k][better] = trial_keys[better], trial_fit[better]
            if success.any():
                mu[0] = _adapted(float(mu[0]), config.adapt_rate, f[:k][success], lehmer=True)
                mu[1] = _adapted(float(mu[1]), config.adapt_rate, cr[:k][success], lehmer=False)
    return codec.assignment(best[1])


def run_memetic_de_steady(problem: Problem, rng: np.random.Generator,
                          config: MemeticConfig = MemeticConfig()) -> tuple[int | None, ...]:
    """The per-trial memetic-de that :func:`run_memetic_de` replaced (steady state: each trial is
    built from the population as the previous trials left it), kept as the reference.

    Each decoded trial is one counted ``problem.evaluate``; the swap deltas of its local search
    read the matrix directly and are charged through ``problem.charge`` (4 / size each), with the
    polished permutation logged so the harness scores it itself.
    """
    codec = permutations(problem)
    costs = padded_costs(problem)
    size = codec.size
    budget = EntryBudget(problem.budget, size, problem)
    n_pop = config.population
    best_cost, best_perm = math.inf, np.arange(size)

    def improve(keys: NDArray[np.float64]) -> tuple[NDArray[np.float64], float] | None:
        nonlocal best_cost, best_perm
        if not budget.can(size):
            return None
        start = _ranks(keys)
        codec.evaluate(problem, start[None])  # the decoded start: one counted evaluation
        budget.used += size  # already charged by evaluate
        perm, cost, _ = two_exchange(costs, start, budget)
        if cost < best_cost - 1e-12 * max(1.0, abs(cost)):
            best_cost, best_perm = cost, perm.copy()
            problem.charge(0.0, codec.tasks(perm))  # log a new best (the harness scores it itself)
        return _keys_for(perm, keys), cost

    population, fitness = [], []
    for _ in range(n_pop):
        found = improve(rng.random(size))
        if found is None:
            break
        population.append(found[0])
        fitness.append(found[1])
    keys = np.array(population)
    fit = np.array(fitness)
    mu_f, mu_cr = config.mu_f, config.mu_cr
    while len(keys) >= 4 and budget.can(size):
        order = np.argsort(fit)
        top = order[: max(1, int(round(config.p_best * len(keys))))]
        good_f, good_cr = [], []
        for i in range(len(keys)):
            f = 0.0
            while f <= 0.0:
                f = mu_f + 0.1 * math.tan(math.pi * (rng.random() - 0.5))
            f = min(f, 1.0)
            cr = float(np.clip(rng.normal(mu_cr, 0.1), 0.0, 1.0))
            pbest = keys[rng.choice(top)]
            r1, r2 = rng.choice(np.delete(np.arange(len(keys)), i), size=2, replace=False)
            mutant = keys[i] + f * (pbest - keys[i]) + f * (keys[r1] - keys[r2])
            cross = rng.random(size) < cr
            cross[rng.integers(size)] = True
            trial = np.where(cross, mutant, keys[i])
            found = improve(trial)
            if found is None:
                break
            if found[1] <= fit[i]:
                if found[1] < fit[i]:
                    good_f.append(f)
                    good_cr.append(cr)
                keys[i], fit[i] = found
        if good_f:
            weights = np.array(good_f)
            mu_f = (1 - config.adapt_rate) * mu_f + config.adapt_rate * float((weights ** 2).sum() / weights.sum())
            mu_cr = (1 - config.adapt_rate) * mu_cr + config.adapt_rate * float(np.mean(good_cr))
        if not budget.can(size):
            break
    return codec.assignment(best_perm)


@register("memetic-de", "heuristic",
          "random-key DE (current-to-pbest/1, JADE-adaptive F and CR) + 2-exchange local search",
          params={"population": 20, "p_best": 0.2},
          reads_costs=True, families=("lap", "routing", "routing-prize"),
          accounting="full evaluations counted by the harness; each swap delta of its local search reads "
                     "4 matrix entries directly and is charged 4/n of an evaluation (declared); routing: the "
                     "paper's DE on giant tours with an iterated local search on tours whose every leg read is "
                     "charged (n + m reads an evaluation; its neighbour lists read every leg once)",
          compiled=True)
def memetic_de(problem: Problem, rng: np.random.Generator) -> tuple[int | None, ...]:
    """A strong permutation DE: every trial is polished to a 2-exchange local optimum. routing: the
    DE on giant tours with an iterated local search on its best tours each generation (relocate,
    exchange, 2-opt; for prize also insertions;
    :func:`allocbench.solvers.heuristics.routing_heuristics.run_memetic_routing`)."""
    if problem.family in ("routing", "routing-prize"):
        from allocbench.solvers.heuristics.routing_heuristics import run_memetic_routing
        return run_memetic_routing(problem, rng, int(problem.params.get("population", 20)))
    config = MemeticConfig(population=int(problem.params.get("population", 20)),
                           p_best=float(problem.params.get("p_best", 0.2)))
    if config.population < 4 or not 0 < config.p_best <= 1:
        raise ValueError(f"solver memetic-de: needs population >= 4 and 0 < p_best <= 1, got {config}")
    return run_memetic_de(problem, rng, config)
