"""The paper's permutation differential evolution (Wang et al., Algorithm 1), faithfully and vectorised.

Notes
-----
* Coding: an individual is a permutation, gene i = task of UAV i (Section IV.A(1)).
* Mutation: DE/rand/1, v' = x_r3 + F (x_r1 - x_r2), with r1, r2, r3 distinct and different from
  the target i (Eq. 5), then the rank repair: gene i of v is the rank of v'_i in ascending order
  (Section IV.A(2)).

The paper leaves three choices open; each is a parameter with the faithful reading as default:

* ``tie_break``: ``stable`` (ties in the repair keep dimension order) or ``random`` (ties are
  broken uniformly at random);
* ``donors``: ``exclude-target`` (r1, r2, r3 differ from the target, as standard DE) or
  ``include-target`` (they are distinct from each other, and may equal the target);
* ``generations``: ``auto`` (as many as the budget allows after the initial population, so
  generation 0 counts toward G: 199 after it at 20,000 evaluations) or a number. The other reading,
  200 generations after generation 0, needs ``budget=20100``.
* Crossover: the whole mutant replaces the target with probability CR, else the target is kept
  (the paper's second Eq. 8); the trial is evaluated either way, as Algorithm 1 counts Np
  evaluations per generation.
* Selection: greedy and strict, the trial survives only if f(u) < f(x) (Eq. 7).
* Budget: the initial population costs Np evaluations and each generation Np more, so the default
  20,000 evaluations with Np = 100 run 199 generations after the initial one.

The donor triple is drawn exactly uniformly in O(Np) (draw ranks among the remaining indices and
step over the excluded ones), the draws for many generations come in one call, and the repair's
second argsort is a scatter, so a generation is a handful of array operations with no Python
loop over individuals. Where numba is available the generations run compiled instead
(:mod:`allocbench.solvers.heuristics.paper_de_kernel`), with the same draws and the same trials, each
generation counted by the harness's compiled evaluation (:mod:`allocbench.core.counted_kernel`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from allocbench.core.problem import Problem
from allocbench.solvers.base import register
from allocbench.solvers.heuristics.donors import any_distinct_donors, distinct_donors, donor_draws, step_over  # noqa: F401 - DE/rand/1
from allocbench.solvers.heuristics.encoding import permutations, rank_repair  # noqa: F401 - rank_repair: its old home


@dataclass(frozen=True)
class DEConfig:
    """The paper's DE parameters (Section V.A): Np = 100, F = 0.5, CR = 0.9, and its open choices."""

    population: int = 100
    scale_factor: float = 0.5
    crossover: float = 0.9
    tie_break: str = "stable"
    donors: str = "exclude-target"
    generations: int | None = None  # None: as many as the budget allows after the initial population

    @classmethod
    def from_params(cls, params: dict[str, Any]) -> DEConfig:
        generations = params.get("generations", "auto")
        config = cls(population=int(params.get("population", 100)), scale_factor=float(params.get("F", 0.5)),
                     crossover=float(params.get("CR", 0.9)), tie_break=str(params.get("tie_break", "stable")),
                     donors=str(params.get("donors", "exclude-target")),
                     generations=None if generations == "auto" else int(generations))
        if config.population < 4:
            raise ValueError(f"solver paper-de: parameter population must be at least 4, got {config.population}")
        if not 0 <= config.crossover <= 1:
            raise ValueError(f"solver paper-de: parameter CR must be in [0, 1], got {config.crossover}")
        if config.generations is not None and config.generations < 0:
            raise ValueError(f"solver paper-de: parameter generations must be >= 0, got {config.generations}")
        return config


# The paper leaves these choices of its DE open. A sweep that asks for them (`run --open-readings`,
# on in the main job) runs each beside the faithful default on the instances that carry published
# figures, so the report can show which reading matters.
OPEN_READINGS = ("paper-de[tie_break=random]", "paper-de[donors=include-target]", "paper-de[budget=20100]")
# gap: the other constraint handling, run beside the penalised default at the same counted budget
CONSTRAINT_HANDLINGS = ("paper-de[constraints=repair]",)

_GENERATION_BLOCK = 512  # random draws are made for this many generations at a time
_KEYS_PER_BLOCK = 1 << 22  # random tie-break: at most this many drawn keys (32 MB) per block


def _compiled_generations() -> Any:
    """The compiled generation loop, or None where numba cannot be imported (the numpy loop then
    runs the same generations)."""
    from allocbench.core.compiled import kernel
    return kernel("allocbench.solvers.heuristics.paper_de_kernel", "de_generations")


def run_paper_de(problem: Problem, rng: np.random.Generator, config: DEConfig = DEConfig(),
                 compiled: bool | None = None) -> tuple[int | None, ...]:
    """Run Algorithm 1 until the evaluation budget is spent; every fitness is counted by the
    harness (``problem.evaluate_many``, or its compiled form inside the compiled loop). Returns the
    best assignment found.

    ``compiled``: None runs the compiled loop where numba is available, False the numpy loop, True
    insists on the compiled one. Both draw the same random numbers in the same order, make the same
    trials and get the same values bit for bit (tested), so they make the same run."""
    codec = permutations(problem)
    n_pop, size = config.population, codec.size
    if problem.budget < n_pop:
        raise ValueError(f"budget {problem.budget} is smaller than the population {n_pop}")
    step = None if compiled is False else _compiled_generations()
    if compiled and step is None:
        raise RuntimeError("the compiled paper-de loop needs numba, which cannot be imported")
    population = np.argsort(rng.random((n_pop, size)), axis=1)
    fitness = codec.evaluate(problem, population)
    best = int(np.argmin(fitness))
    best_cost, best_perm = np.array([fitness[best]]), population[best].copy()
    generations = (problem.budget - n_pop) // n_pop if config.generations is None else config.generations
    random_ties = config.tie_break == "random"
    block_size = max(1, min(_GENERATION_BLOCK, _KEYS_PER_BLOCK // (n_pop * size))) if random_ties else _GENERATION_BLOCK
    for block in range(0, generations, block_size):
        count = min(block_size, generations - block)
        include = config.donors == "include-target"
        draws = any_distinct_donors(rng, n_pop, count).transpose(2, 0, 1) if include else donor_draws(rng, n_pop, count)
        take_block = rng.random((count, n_pop)) < config.crossover
        keys_block = rng.random((count, n_pop, size)) if random_ties else np.empty((0, 1, 1))
        if step is not None:  # the compiled loop steps over the excluded indices itself
            with problem.compiled_counter(count * n_pop) as counter:
                step(counter, population, fitness, np.ascontiguousarray(draws), not include, take_block, keys_block,
                     config.scale_factor, codec.n_uavs, codec.n_tasks, best_perm, best_cost)
            continue
        donors_block = draws.transpose(1, 2, 0) if include else step_over(draws)
        for g in range(count):
            picked = population[donors_block[g]]  # (Np, 3, size)
            mutant = picked[:, 2] + config.scale_factor * (picked[:, 0] - picked[:, 1])
            keys = keys_block[g] if random_ties else None
            trial = np.where(take_block[g][:, None], rank_repair(mutant, keys=keys), population)
            trial_fitness = codec.evaluate(problem, trial)
            better = trial_fitness < fitness
            population[better] = trial[better]
            fitness[better] = trial_fitness[better]
            leader = int(np.argmin(trial_fitness))
            if trial_fitness[leader] < best_cost[0]:
                best_cost[0], best_perm = trial_fitness[leader], trial[leader].copy()
    return codec.assignment(best_perm)


@register("paper-de", "heuristic",
          "the paper's permutation DE: DE/rand/1 + rank repair, whole-vector crossover, greedy selection",
          params={"population": 100, "F": 0.5, "CR": 0.9, "tie_break": "stable", "donors": "exclude-target",
                  "generations": "auto", "constraints": "penalty"},
          choices={"tie_break": ("stable", "random"), "donors": ("exclude-target", "include-target"),
                   "generations": ("auto", int), "constraints": ("penalty", "repair")},
          families=("lap", "gap", "bottleneck", "routing", "routing-prize"), compiled=True,
          accounting="every trial is scored by the counted evaluate; gap with constraints=repair also pays "
                     "for what the repair reads (entries / n_tasks evaluations); routing: a giant tour's split "
                     "and its score are one evaluation")
def paper_de(problem: Problem, rng: np.random.Generator) -> Any:
    """The paper's DE with its parameters (Np = 100, F = 0.5, CR = 0.9, faithful open choices).

    lap and bottleneck: permutations with the rank repair (the bottleneck value is the fitness).
    gap: integer task -> UAV vectors (:func:`allocbench.solvers.heuristics.gap_heuristics.run_gap_de`) with
    the same DE/rand/1, crossover and selection; ``constraints`` is ``penalty`` (the counted,
    penalised evaluate) or ``repair`` (tasks moved off overloaded UAVs before evaluating; the
    repair reads the weights, which the run records). ``tie_break`` has no meaning there.
    routing: giant tours (gene p the task flown p-th) with the same DE/rand/1, rank repair, crossover
    and selection, each trial split into the UAVs' tours under their limits
    (:func:`allocbench.solvers.heuristics.routing_heuristics.run_routing_de`)."""
    config = DEConfig.from_params(problem.params)
    if problem.family in ("routing", "routing-prize"):
        from allocbench.solvers.heuristics.routing_heuristics import run_routing_de
        return run_routing_de(problem, rng, config.population, config.scale_factor, config.crossover,
                              config.generations)
    if problem.family == "gap":
        from allocbench.solvers.heuristics.gap_heuristics import run_gap_de
        if problem.budget < config.population:
            raise ValueError(f"budget {problem.budget} is smaller than the population {config.population}")
        return run_gap_de(problem, rng, config.population, config.scale_factor, config.crossover, config.donors,
                          config.generations, str(problem.params.get("constraints", "penalty")))
    return run_paper_de(problem, rng, config)
