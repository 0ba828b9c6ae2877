"""The generator's routing fields: the objective, the domain benchmark's problem (open tours, speeds,
services, prizes, a time limit) and closed prize tours with ranges."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from allocbench.families.routing_tours import OBJECTIVES


def check(options: Any) -> None:
    """The generator's routing option: a run objective (ValueError naming the flag)."""
    if options["objective"] not in OBJECTIVES:
        raise ValueError(f"--objective: expected one of {', '.join(OBJECTIVES)}, got {options['objective']!r}")


DOMAIN_SPEEDS = (10.0, 15.0, 30.0)   # the domain benchmark's speeds (Xiao et al. 2020)
DOMAIN_PRIZES = (1, 10)              # its rewards, whole numbers drawn uniformly
DOMAIN_SERVICES = (5, 30)            # its times spent at a target, whole numbers
DOMAIN_LIMIT_SPEED = 15.0            # its time limit: the map's edge / 15


def _reachable(legs: NDArray[np.float64], speeds: NDArray[np.float64], services: NDArray[np.float64],
               limit: float) -> bool:
    """Whether every task can be flown to (open tours: one way) by some UAV within the time limit."""
    return bool((legs / speeds[:, None] + services[None, :] <= limit).any(axis=0).all())


def _domain_fields(doc: dict[str, Any], instance: Any, rng: np.random.Generator, side: float, objective: str) -> None:
    """The domain benchmark's problem (Xiao et al. 2020): open tours from the one depot, speeds drawn
    from {10, 15, 30}, services of 5-30, and for ``prize`` rewards of 1-10 and every UAV's time limit the
    field's edge / 15. Speeds are redrawn (up to 100 times) until every task is reachable in time under
    the exact model; total and makespan, which visit every task, get no time limit."""
    from allocbench.instances.cost_matrix import cost_matrix
    n, m = len(instance.uavs), len(instance.tasks)
    legs = cost_matrix(instance, "exact")
    services = rng.integers(DOMAIN_SERVICES[0], DOMAIN_SERVICES[1] + 1, m).astype(float)
    limit = side / DOMAIN_LIMIT_SPEED
    for _ in range(100):
        speeds = rng.choice(DOMAIN_SPEEDS, n)
        if objective != "prize" or _reachable(legs, speeds, services, limit):
            break
    else:
        raise ValueError(f"--field: with a time limit of {limit:g} (the field {side:g} / 15) some task is out of "
                         "reach of every UAV: use a larger --field")
    doc.update(open=True, speeds=speeds.tolist(), services=services.astype(int).tolist())
    if not doc["zones"]:  # as in the benchmark: then every distance model is the straight line
        doc["models"] = ["euclidean"]
    if objective == "prize":
        doc["prizes"] = rng.integers(DOMAIN_PRIZES[0], DOMAIN_PRIZES[1] + 1, m).tolist()
        doc["time_limits"] = [limit] * n
        doc["description"] += (f"; the domain benchmark's problem: open tours, speeds from {{10, 15, 30}}, services "
                               f"5-30, prizes 1-10, time limit {limit:g} (field / 15)")
    else:
        doc["description"] += (f"; the domain benchmark's open tours, speeds and services, objective {objective}, "
                               "no time limit (every task is visited)")


def _prize_fields(doc: dict[str, Any], instance: Any, rng: np.random.Generator, tightness: float) -> None:
    """Closed tours with prizes of 1-10 and one range per UAV: ``tightness`` x twice its mean distance to
    the tasks under the exact model; where a task is out of every UAV's round trip, its nearest UAV's
    range is raised to reach it."""
    from allocbench.instances.cost_matrix import cost_matrix
    legs = cost_matrix(instance, "exact")
    ranges = 2.0 * tightness * legs.mean(axis=1)
    for j in range(legs.shape[1]):
        if not (2.0 * legs[:, j] <= ranges).any():
            nearest = int(np.argmin(legs[:, j]))
            ranges[nearest] = 2.0 * float(legs[nearest, j]) * (1 + 1e-6)
    doc["prizes"] = rng.integers(DOMAIN_PRIZES[0], DOMAIN_PRIZES[1] + 1, len(instance.tasks)).tolist()
    doc["ranges"] = np.round(ranges, 3).tolist()
    doc["description"] += (f"; closed tours, objective prize (prizes 1-10), ranges {tightness:g} x twice each UAV's "
                           "mean distance to the tasks, raised where a task is out of every UAV's reach")


def fields(doc: dict[str, Any], instance: Any, rng: np.random.Generator, side: float, options: Any) -> None:
    """A generated routing instance: the chosen objective; in the domain layout the domain benchmark's
    fields, else closed tours (for ``prize`` with prizes and ranges, else with no limit)."""
    objective = options["objective"]
    doc["name"] = doc["name"].replace("routing-", f"routing-{objective}-", 1)
    doc["objective"] = doc["generator"]["objective"] = objective
    if doc["generator"]["layout"] == "domain":
        _domain_fields(doc, instance, rng, side, objective)
    elif objective == "prize":
        doc["generator"]["tightness"] = options["tightness"]
        _prize_fields(doc, instance, rng, options["tightness"])
    else:
        doc["description"] += f"; closed tours, objective {objective}, no range or time limit"
