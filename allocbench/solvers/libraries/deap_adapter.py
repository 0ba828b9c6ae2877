"""A DEAP genetic algorithm as a counted allocbench solver (``deap-ga``), a third, independent GA.

The loop is DEAP's ``eaSimple`` (tournament selection, then ``varAnd``: crossover with probability
``cxpb``, mutation with probability ``mutpb``), with the operators of DEAP's own travelling-salesman
example for permutations (lap, bottleneck): ``cxOrdered`` (``crossover=ordered``) or
``cxPartialyMatched`` (``pmx``), and ``mutShuffleIndexes``; for gap's vectors (the UAV of each
task) ``cxTwoPoint`` and ``mutUniformInt``. As in ``eaSimple``, only the individuals that variation
changed are evaluated, so the generations go on until the counted budget is spent rather than for
a fixed number of them.

DEAP draws from Python's global :mod:`random`: the adapter seeds it from the run's seed and
restores its state afterwards, so a run is reproducible in a process that runs one solver at a
time (allocbench's workers do), not beside other threads drawing from :mod:`random`.

References
----------
F.-A. Fortin et al., "DEAP: Evolutionary Algorithms Made Easy", JMLR 13 (2012) 2171-2175.
"""

from __future__ import annotations

import random
from typing import Any

import numpy as np

import allocbench.solvers.libraries.common as common
from allocbench.core.problem import BudgetExhausted, Problem
from allocbench.solvers.base import register

_IDLE_GENERATIONS = 10_000  # generations in a row that changed no individual: variation is switched off


@register("deap-ga", "heuristic",
          "DEAP's eaSimple GA: tournament selection, cxOrdered/cxPartialyMatched and mutShuffleIndexes on "
          "permutations, cxTwoPoint and mutUniformInt for gap",
          params={"pop_size": 100, "cxpb": 0.7, "mutpb": 0.2, "indpb": 0.05, "tournsize": 3, "crossover": "ordered"},
          choices={"crossover": ("ordered", "pmx")}, families=("lap", "gap", "bottleneck"), requires=("deap",),
          accounting=common.accounting("deap", "each generation's changed individuals are one counted batch; encoding: "
                                "permutation (lap, bottleneck) or integer (gap)"))
def deap_ga(problem: Problem, rng: np.random.Generator) -> None:
    """Run DEAP's eaSimple generations until the counted budget is spent; the result is the best
    assignment the harness counted."""
    params = problem.params
    for key in ("cxpb", "mutpb", "indpb"):
        if not 0.0 <= float(params[key]) <= 1.0:
            raise ValueError(f"deap-ga: {key} must be a probability in [0, 1], got {params[key]}")
    if int(params["pop_size"]) < 2 or int(params["tournsize"]) < 1:
        raise ValueError("deap-ga: pop_size must be at least 2 and tournsize at least 1")
    encoding = common.encoding_for(problem, "auto", "permutation", "integer", ("permutation", "integer"))
    state = random.getstate()
    random.seed(common.seed_from(rng))
    try:
        _evolve(problem, encoding, params)
    except BudgetExhausted:
        raise  # the problem ended the run: a clean stop
    except Exception as exc:  # noqa: BLE001 - the library's failure is the run's, named
        raise common.library_failed("deap", exc) from exc
    finally:
        random.setstate(state)


def _evolve(problem: Problem, encoding: str, params: dict[str, Any]) -> None:
    from deap import algorithms, base, tools

    class Fitness(base.Fitness):
        weights = (-1.0,)

    class Individual(list):  # DEAP's creator.create("Individual", list, fitness=...), without a global class
        def __init__(self, genes: Any) -> None:
            super().__init__(genes)
            self.fitness = Fitness()

    size, toolbox = common.encoded_length(problem), base.Toolbox()
    if encoding == "permutation":
        toolbox.register("genes", random.sample, range(size), size)
        toolbox.register("mate", tools.cxOrdered if params["crossover"] == "ordered" else tools.cxPartialyMatched)
        toolbox.register("mutate", tools.mutShuffleIndexes, indpb=float(params["indpb"]))
    else:
        toolbox.register("genes", lambda: [random.randrange(problem.n_uavs) for _ in range(size)])
        toolbox.register("mate", tools.cxTwoPoint)
        toolbox.register("mutate", tools.mutUniformInt, low=0, up=problem.n_uavs - 1, indpb=float(params["indpb"]))
    toolbox.register("select", tools.selTournament, tournsize=int(params["tournsize"]))
    population = [Individual(toolbox.genes()) for _ in range(int(params["pop_size"]))]
    _evaluate(problem, encoding, population)
    idle = 0
    while idle < _IDLE_GENERATIONS:
        offspring = algorithms.varAnd(toolbox.select(population, len(population)), toolbox,
                                      float(params["cxpb"]), float(params["mutpb"]))
        idle = 0 if _evaluate(problem, encoding, offspring) else idle + 1
        population[:] = offspring


def _evaluate(problem: Problem, encoding: str, individuals: list[Any]) -> int:
    """Evaluate the individuals whose fitness is not valid as one counted batch; how many."""
    invalid = [ind for ind in individuals if not ind.fitness.valid]
    if invalid:
        values = common.evaluate_encoded(problem, encoding, np.array(invalid, dtype=np.int64))
        for ind, value in zip(invalid, values.tolist()):
            ind.fitness.values = (value,)
    return len(invalid)
