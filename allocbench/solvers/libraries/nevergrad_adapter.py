"""nevergrad's optimizers as counted allocbench solvers (``nevergrad[optimizer=NGOpt]``).

Any name of ``nevergrad.optimizers.registry`` runs through nevergrad's ask-and-tell interface:
``workers`` candidates are asked, evaluated as one counted batch, and told back. nevergrad's
default ``Choice`` samples its categories stochastically, so the value it is told is not that of
the candidate it asked for (measured on OR-Library gap1-0: no feasible assignment at 20,000
evaluations); this adapter uses ``Choice(..., deterministic=True)`` for gap (``encoding=choice``)
or a bounded real vector floored to the UAV of each task (``rounded``), and random keys decoded
by ``argsort`` for the permutations of lap and bottleneck (``random-keys``).

References
----------
J. Rapin and O. Teytaud, "Nevergrad - A gradient-free optimization platform",
https://github.com/FacebookResearch/Nevergrad (2018).
"""

from __future__ import annotations

from typing import Any

import numpy as np

import allocbench.solvers.libraries.common as common
from allocbench.core.problem import BudgetExhausted, Problem
from allocbench.solvers.base import register

ENCODINGS = ("auto", "random-keys", "choice", "rounded")
# ask-and-tell grows with the variables: about 50 ms an evaluation on a 20 x 200 gap problem (4 min
# for 5,000 evaluations), so `run` skips larger problems unless --milp-max-pairs raises the limit
MAX_PAIRS_IN_RUN = 2_000


def check_optimizer(params: dict[str, Any]) -> None:
    """ValueError unless ``params["optimizer"]`` is in nevergrad's registry (imports nevergrad) and
    ``workers`` is at least 1."""
    from allocbench.solvers.base import did_you_mean
    if int(params.get("workers", 1)) < 1:
        raise ValueError(f"nevergrad: workers must be at least 1, got {params['workers']}")
    name = str(params.get("optimizer", "NGOpt"))
    registry = _registry()
    if name not in registry:
        raise ValueError(f"nevergrad has no optimizer {name!r}{did_you_mean(name, registry)} "
                         f"({len(registry)} names: python -c \"import nevergrad as ng; "
                         "print(sorted(ng.optimizers.registry))\")")


@register("nevergrad", "heuristic",
          "a nevergrad optimizer by registry name (NGOpt, DiscreteLenglerOnePlusOne, PSO, TwoPointsDE, ...), "
          "ask-and-tell in batches of `workers`",
          params={"optimizer": "NGOpt", "encoding": "auto", "workers": 1},
          choices={"encoding": ENCODINGS}, families=("lap", "gap", "bottleneck"), requires=("nevergrad",),
          check=check_optimizer, max_pairs_in_run=MAX_PAIRS_IN_RUN,
          accounting=common.accounting("nevergrad", "each batch of `workers` asked candidates is one counted batch; "
                                "encoding auto: random-keys (lap, bottleneck) or deterministic choice (gap)"))
def nevergrad_solver(problem: Problem, rng: np.random.Generator) -> None:
    """Ask, evaluate (counted) and tell until the budget is spent; the result is the best
    assignment the harness counted."""
    params = problem.params
    name = str(params.get("optimizer", "NGOpt"))
    check_optimizer(params)
    encoding = common.encoding_for(problem, str(params.get("encoding", "auto")), "random-keys", "choice", ENCODINGS[1:])
    workers = int(params.get("workers", 1))
    try:
        optimizer = _registry()[name](parametrization=_parametrization(problem, encoding, common.seed_from(rng)),
                                      budget=problem.budget, num_workers=workers)
        while True:
            count = max(1, min(workers, int(problem.remaining)))  # at the budget, the problem stops the run
            asked = [optimizer.ask() for _ in range(count)]
            values = common.evaluate_encoded(problem, "integer" if encoding == "choice" else encoding,
                                      np.array([np.asarray(c.value, dtype=float) for c in asked]))
            for candidate, value in zip(asked, values.tolist()):
                optimizer.tell(candidate, value)
    except BudgetExhausted:
        raise  # the problem ended the run: a clean stop
    except Exception as exc:  # noqa: BLE001 - the library's failure is the run's, named
        raise common.library_failed(f"nevergrad {name}", exc) from exc


def _registry() -> Any:
    import nevergrad as ng
    return ng.optimizers.registry


def _parametrization(problem: Problem, encoding: str, seed: int) -> Any:
    """The nevergrad parametrization of the encoding, its random state seeded from the run."""
    import nevergrad as ng
    n_var = common.encoded_length(problem)
    if encoding == "choice":
        space = ng.p.Choice(list(range(problem.n_uavs)), repetitions=n_var, deterministic=True)
    elif encoding == "rounded":
        space = ng.p.Array(shape=(n_var,), lower=0.0, upper=float(problem.n_uavs))
    else:
        space = ng.p.Array(shape=(n_var,))
    space.random_state = np.random.RandomState(seed)
    return space
