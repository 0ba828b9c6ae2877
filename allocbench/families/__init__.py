"""The built-in problem families, one module each (lap, gap, bottleneck, routing), registered on import, and
the family-blind entry points: data from arrays or from an instance, and the independent check.

:func:`check_solution` recomputes feasibility and cost from the data alone; it shares no code with
any solver and is what every result is scored by. A user's family is registered with
:func:`allocbench.register_family` and is then served by every function here as a built-in one.
"""

from __future__ import annotations

from typing import Any

from numpy.typing import ArrayLike

from allocbench.core.family import Checked, Family, ProblemData, family_names, get_family, register_family
from allocbench.families import bottleneck, gap, lap, routing
from allocbench.families.gap import usable_pairs

for _module in (lap, gap, bottleneck, routing):
    register_family(_module.FAMILY)
register_family(routing.PRIZE_FAMILY)

__all__ = ["Checked", "Family", "ProblemData", "as_data", "check_solution", "family_names", "get_family",
           "problem_data", "register_family", "unreachable_problem", "usable_pairs"]


def as_data(data: Any, family: str | None = None, weights: ArrayLike | None = None,
            capacities: ArrayLike | None = None) -> ProblemData:
    """A ProblemData from one, or from a cost matrix plus the family's arrays (validated)."""
    if isinstance(data, ProblemData):
        if family not in (None, data.family) or weights is not None or capacities is not None:
            raise ValueError("give either a ProblemData or costs with problem/weights/capacities, not both")
        if data.extra is not None:  # a family's own data is validated when it is made
            return get_family(data.family).from_arrays(data, None, None)
        family, weights, capacities, data = data.family, data.weights, data.capacities, data.costs
    return get_family(family or "lap").from_arrays(data, weights, capacities)


def problem_data(instance: Any, model: str, clearance: float | None = None) -> ProblemData:
    """The family data of ``instance`` under a distance model (its family's ``from_instance``).

    For a coordinate gap instance ``c_ij`` is the round trip under ``model`` (what
    :func:`allocbench.cost_matrix` returns), ``w_ij = c_ij + services[j]`` and the capacities are
    the ``ranges``. Raises ValueError ``FILE: tasks[j]: ...`` when no UAV can fly a task within its
    range under ``model``.
    """
    from allocbench.instances.cost_matrix import cost_matrix, leg_matrix
    family = get_family(instance.problem)
    costs = (leg_matrix if family.legs else cost_matrix)(instance, model, clearance=clearance)
    return family.from_instance(instance, costs, model)


def unreachable_problem(instance: Any, model: str, costs: Any) -> str | None:
    """A one-line ``FILE: FIELD[index]: problem`` if ``instance`` has no solution under ``model``
    (lap and bottleneck: no complete assignment), else None; its family decides."""
    return get_family(instance.problem).unreachable(instance, model, costs)


def check_solution(data: ProblemData, assignment: Any) -> Checked:
    """Recompute a solution's feasibility and cost from the data alone (no solver code).

    ``cost`` is the family's objective: the total (lap, gap) or the longest flight (bottleneck).
    An infeasible solution has ``cost = inf`` and ``why`` says what is wrong.
    """
    import math
    try:
        entries = list(assignment)
    except TypeError:
        return Checked(False, math.inf, math.inf, "the assignment is not a sequence", malformed=True)
    return get_family(data.family).check(data, entries)
