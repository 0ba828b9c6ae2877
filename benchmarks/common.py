"""Shared helpers for the benchmarks: seeded scenes and a best-of-k timer."""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np


def scene(n_uavs: int, n_tasks: int, n_zones: int, seed: int, radius=(15.0, 45.0), side: float = 1000.0):
    """Zones spread over a side x side field (few overlaps, many free bitangents), points outside."""
    rng = np.random.default_rng(seed)
    centers = rng.uniform(0.05 * side, 0.95 * side, (n_zones, 2))
    radii = rng.uniform(*radius, n_zones)

    def points(count):
        out = np.zeros((0, 2))
        while len(out) < count:
            batch = rng.uniform(0, side, (2 * count, 2))
            dist = np.hypot(batch[:, None, 0] - centers[None, :, 0], batch[:, None, 1] - centers[None, :, 1])
            out = np.concatenate([out, batch[(dist > radii * 1.001).all(axis=1)]])
        return out[:count]
    return points(n_uavs), points(n_tasks), centers, radii


def best_of_interleaved(functions: list[Callable[[], object]], repeat: int = 5) -> list[float]:
    """Least wall time of each function over ``repeat`` rounds, calling them in turn within a
    round, so a burst of load on the shared machine hits every one of them alike."""
    times: list[list[float]] = [[] for _ in functions]
    for _ in range(repeat):
        for function, spent in zip(functions, times):
            start = time.perf_counter()
            function()
            spent.append(time.perf_counter() - start)
    return [min(spent) for spent in times]


def best_of(function: Callable[[], object], repeat: int = 3) -> float:
    """Least wall time of ``repeat`` calls: the machine is shared, the minimum is the signal."""
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return min(times)
