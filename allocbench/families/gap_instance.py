"""gap's instance fields: ranges and services for coordinates, weights and capacities for a matrix."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from allocbench.instances.instance_file import MAX_COST, _as_list, _Checker, _numbers

KEYS = {"ranges": "coordinate", "services": "coordinate", "weights": "matrix-only", "capacities": "matrix-only"}


def parse_instance(check: _Checker, data: dict[str, Any], costs: NDArray[np.float64] | None,
                   uavs: NDArray[np.float64], tasks: NDArray[np.float64]) -> dict[str, NDArray[np.float64]]:
    """The gap fields, validated; a coordinate instance's tasks are held to the straight line."""
    fields = _parse_gap(check, data, costs, len(uavs), len(tasks))
    if costs is None:
        _check_ranges_straight(check, uavs, tasks, fields["ranges"], fields["services"])
    return fields


def _parse_gap(check: _Checker, data: dict[str, Any], costs: NDArray[np.float64] | None, n_uavs: int,
               n_tasks: int) -> dict[str, NDArray[np.float64]]:
    """The gap fields: ranges (+ services) for coordinates, weights + capacities for a matrix."""
    if costs is None:
        if "ranges" not in data:
            raise check.fail("ranges", "missing required key (a coordinate gap instance gives each UAV's range)")
        ranges = _numbers(check, data["ranges"], "ranges", n_uavs, "UAV", 0.0, strict=True)
        services = (_numbers(check, data["services"], "services", n_tasks, "task", 0.0, strict=False)
                    if "services" in data else np.zeros(n_tasks))
        return dict(ranges=ranges, services=services)
    n_uavs, n_tasks = costs.shape
    for key in ("weights", "capacities"):
        if key not in data:
            raise check.fail(key, "missing required key (a matrix-only gap instance gives costs, weights and "
                                  "capacities)")
    rows = _as_list(check, data["weights"], "weights")
    if len(rows) != n_uavs:
        raise check.fail("weights", f"has {len(rows)} rows, expected one per UAV like costs ({n_uavs})")
    weights = np.empty((n_uavs, n_tasks))
    for i, row in enumerate(rows):
        if not isinstance(row, list) or len(row) != n_tasks:
            raise check.fail(f"weights[{i}]", f"expected a list of {n_tasks} numbers like costs[{i}]")
        for j, entry in enumerate(row):
            if entry is None and not math.isfinite(costs[i, j]):
                weights[i, j] = math.inf
                continue
            if entry is None:
                raise check.fail(f"weights[{i}][{j}]", "null is allowed only where costs is null too")
            weights[i, j] = check.number(entry, f"weights[{i}][{j}]", MAX_COST)
            if weights[i, j] < 0:
                raise check.fail(f"weights[{i}][{j}]", f"must be >= 0, got {entry}")
    capacities = _numbers(check, data["capacities"], "capacities", n_uavs, "UAV", 0.0, strict=False)
    fits = np.isfinite(costs) & (weights <= capacities[:, None])
    for dead in np.flatnonzero(~fits.any(axis=0)):
        raise check.fail(f"weights[*][{dead}]", f"task {dead} fits no UAV: its weight exceeds every allowed UAV's "
                                             "capacity")
    return dict(weights=weights, capacities=capacities)


def _check_ranges_straight(check: _Checker, uavs: NDArray[np.float64], tasks: NDArray[np.float64],
                           ranges: NDArray[np.float64], services: NDArray[np.float64]) -> None:
    """A task no UAV can fly even in a straight line there and back within its range is rejected
    here; every distance model is at least the straight line, so no model could serve it."""
    straight = np.hypot(uavs[:, None, 0] - tasks[None, :, 0], uavs[:, None, 1] - tasks[None, :, 1])
    fits = 2 * straight + services[None, :] <= ranges[:, None] * (1 + 1e-12)
    for j in np.flatnonzero(~fits.any(axis=0)):
        i = int(np.argmin(2 * straight[:, j] - ranges))
        raise check.fail(f"tasks[{j}]", f"no UAV can fly this task within its range, even in a straight line "
                                        f"(round trip {2 * straight[i, j] + services[j]:.6g} with service for the "
                                        f"closest fit, UAV {i} with range {ranges[i]:g})")
