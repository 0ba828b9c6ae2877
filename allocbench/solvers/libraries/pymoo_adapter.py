"""pymoo's single-objective algorithms as counted allocbench solvers (``pymoo[algorithm=GA]``).

The GA is pymoo's own, with the operators its documentation gives for each search space: for
permutations (lap, bottleneck) random permutation sampling, order crossover (``crossover=order``)
or edge recombination (``crossover=edge``) and inversion mutation; for gap's integer vectors
(the UAV of each task) integer sampling with SBX and polynomial mutation followed by rounding
repair. Any other algorithm works on real vectors, decoded by random keys (lap, bottleneck) or by
flooring (gap); see :mod:`allocbench.solvers.libraries.common`.

References
----------
J. Blank and K. Deb, "pymoo: Multi-Objective Optimization in Python", IEEE Access 8 (2020).
"""

from __future__ import annotations

import importlib
import inspect
from typing import Any

import numpy as np

import allocbench.solvers.libraries.common as common
from allocbench.core.problem import BudgetExhausted, Problem
from allocbench.solvers.base import register

# pymoo 0.6's single-objective algorithms (pymoo.algorithms.soo.nonconvex), by class name
ALGORITHMS = {"GA": "ga", "DE": "de", "BRKGA": "brkga", "PSO": "pso", "EPPSO": "pso_ep", "CMAES": "cmaes",
              "BIPOPCMAES": "cmaes", "SimpleCMAES": "cmaes", "ES": "es", "SRES": "sres", "ISRES": "isres",
              "G3PCX": "g3pcx", "NelderMead": "nelder", "PatternSearch": "pattern", "NRBO": "nrbo",
              "RandomSearch": "random_search", "NicheGA": "ga_niching"}
ENCODINGS = ("auto", "permutation", "random-keys", "integer", "rounded")
_GA_ENCODINGS = ("permutation", "integer")  # pymoo's discrete operators: GA only


@register("pymoo", "heuristic",
          "a pymoo single-objective algorithm by name (GA: permutation operators, integer GA with rounding "
          "for gap; others on random keys or floored reals)",
          params={"algorithm": "GA", "pop_size": 100, "encoding": "auto", "crossover": "order"},
          choices={"algorithm": tuple(ALGORITHMS), "encoding": ENCODINGS, "crossover": ("order", "edge")},
          families=("lap", "gap", "bottleneck"), requires=("pymoo",),
          accounting=common.accounting("pymoo", "each population is one counted batch; pop_size is passed to the "
                                "algorithms that take one; encoding auto: GA permutation (lap, bottleneck) or "
                                "integer (gap), other algorithms random-keys or rounded"))
def pymoo_solver(problem: Problem, rng: np.random.Generator) -> None:
    """Run ``algorithm`` with pymoo's ``minimize`` until the counted budget is spent; the result is
    the best assignment the harness counted."""
    params = problem.params
    name = str(params.get("algorithm", "GA"))
    genetic = name == "GA"
    encoding = common.encoding_for(problem, str(params.get("encoding", "auto")),
                            "permutation" if genetic else "random-keys", "integer" if genetic else "rounded",
                            ENCODINGS[1:] if genetic else ("random-keys", "rounded"))
    try:
        from pymoo.optimize import minimize
        algorithm = _algorithm(name, int(params.get("pop_size", 100)), encoding, str(params.get("crossover", "order")))
        minimize(_counted(problem, encoding), algorithm, termination=("n_eval", problem.budget),
                 seed=common.seed_from(rng), verbose=False)
    except BudgetExhausted:
        raise  # the problem ended the run: a clean stop
    except Exception as exc:  # noqa: BLE001 - the library's failure is the run's, named
        raise common.library_failed(f"pymoo {name}", exc) from exc
    return None


def _counted(problem: Problem, encoding: str) -> Any:
    """A pymoo problem whose vectorised ``_evaluate`` is allocbench's counted ``evaluate_many``."""
    from pymoo.core.problem import Problem as PymooProblem
    n_var = common.encoded_length(problem)
    if encoding == "permutation":
        bounds, vtype = (0, n_var - 1), int
    elif encoding == "integer":
        bounds, vtype = (0, problem.n_uavs - 1), int
    elif encoding == "rounded":
        bounds, vtype = (0.0, float(problem.n_uavs)), float
    else:
        bounds, vtype = (0.0, 1.0), float

    class Counted(PymooProblem):
        def _evaluate(self, x: Any, out: dict[str, Any], *args: Any, **kwargs: Any) -> None:
            out["F"] = common.evaluate_encoded(problem, encoding, x)[:, None]

    return Counted(n_var=n_var, n_obj=1, xl=bounds[0], xu=bounds[1], vtype=vtype)


def _algorithm(name: str, pop_size: int, encoding: str, crossover: str) -> Any:
    """The configured pymoo algorithm; the GA gets the operators of its encoding."""
    if encoding == "permutation":
        from pymoo.algorithms.soo.nonconvex.ga import GA
        from pymoo.operators.crossover.erx import EdgeRecombinationCrossover
        from pymoo.operators.crossover.ox import OrderCrossover
        from pymoo.operators.mutation.inversion import InversionMutation
        from pymoo.operators.sampling.rnd import PermutationRandomSampling
        return GA(pop_size=pop_size, sampling=PermutationRandomSampling(),
                  crossover=OrderCrossover() if crossover == "order" else EdgeRecombinationCrossover(),
                  mutation=InversionMutation(), eliminate_duplicates=True)
    if encoding == "integer":
        from pymoo.algorithms.soo.nonconvex.ga import GA
        from pymoo.operators.crossover.sbx import SBX
        from pymoo.operators.mutation.pm import PM
        from pymoo.operators.repair.rounding import RoundingRepair
        from pymoo.operators.sampling.rnd import IntegerRandomSampling
        return GA(pop_size=pop_size, sampling=IntegerRandomSampling(),
                  crossover=SBX(prob=1.0, eta=3.0, vtype=float, repair=RoundingRepair()),
                  mutation=PM(prob=1.0, eta=3.0, vtype=float, repair=RoundingRepair()), eliminate_duplicates=True)
    cls = getattr(importlib.import_module(f"pymoo.algorithms.soo.nonconvex.{ALGORITHMS[name]}"), name)
    takes_pop = "pop_size" in inspect.signature(cls.__init__).parameters
    return cls(pop_size=pop_size) if takes_pop else cls()
