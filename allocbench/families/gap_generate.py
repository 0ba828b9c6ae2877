"""gap's generated fields: services and ranges that bind yet leave every distance model feasible."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np


def check(options: Mapping[str, float]) -> None:
    """The generator's options for gap (``tightness`` in (0, 1]), ValueError naming the flag."""
    tightness = options["tightness"]
    if not (np.isfinite(tightness) and 0 < tightness <= 1):
        raise ValueError(f"--tightness: must be in (0, 1], got {tightness:g}")


def fields(doc: dict[str, Any], instance: Any, rng: np.random.Generator, side: float,
           options: Mapping[str, float]) -> None:
    """Add services, ranges (:func:`gap_ranges`) and their parameters to a generated document;
    the name records the tightness."""
    tightness = options["tightness"]
    seed = doc["generator"]["seed"]
    doc["name"] = doc["name"].replace(f"-s{seed}-", f"-k{tightness:g}-s{seed}-")
    services = np.round(rng.uniform(0, 0.1 * side, instance.n_tasks), 3)
    doc["ranges"], raised = gap_ranges(instance, services, tightness)
    doc["services"] = services.tolist()
    doc["generator"].update(tightness=tightness, raised=raised)
    doc["description"] += (f"; ranges {tightness:g} x each UAV's mean load (type C), capped so the "
                           f"nearest-UAV assignment overloads one, {raised} raised so that a feasible "
                           "assignment exists under every model")


def gap_ranges(instance: Any, services: np.ndarray, tightness: float) -> tuple[list[float], int]:
    """Ranges that bind and leave a feasible assignment under every distance model.

    The weight of a pair is its largest round trip over the three models plus the service, so an
    assignment feasible for these weights is feasible under every model. Each range starts at
    ``tightness`` x the UAV's mean load over all tasks (sum_j w_ij / n_uavs, Martello and Toth's type
    C), capped at ``tightness`` x the heaviest load of the nearest-UAV assignment under any model, so
    that giving every task its cheapest UAV overloads one (in a uniform layout type C alone is often
    that loose). Tasks are then placed cheapest pair first where they fit, and a task that fits
    nowhere goes to the UAV it overloads least, whose range is raised to fit it (counted in
    ``raised``).
    """
    from allocbench.instances.cost_matrix import one_way_matrix
    per_model = [2 * one_way_matrix(instance, m) + services[None, :] for m in ("euclidean", "fast", "exact")]
    weights = np.max(per_model, axis=0)
    n_uavs, n_tasks = weights.shape
    nearest_peak = min(float(np.bincount(w.argmin(axis=0), weights=w.min(axis=0), minlength=n_uavs).max())
                       for w in per_model)
    ranges = np.minimum(tightness * weights.sum(axis=1) / n_uavs, tightness * nearest_peak)
    loads = np.zeros(n_uavs)
    placed = np.zeros(n_tasks, dtype=bool)
    for flat in np.argsort(weights, axis=None, kind="stable"):
        i, j = divmod(int(flat), n_tasks)
        if not placed[j] and loads[i] + weights[i, j] <= ranges[i]:
            loads[i] += weights[i, j]
            placed[j] = True
    raised = set()
    for j in np.flatnonzero(~placed):
        i = int(np.argmin(loads + weights[:, j] - ranges))
        loads[i] += weights[i, j]
        ranges[i] = max(ranges[i], loads[i])
        raised.add(i)
    # rounded up at 3 decimals: never below a load
    return [float(np.ceil(r * 1000) / 1000) for r in ranges], len(raised)
