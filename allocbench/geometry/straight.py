"""The straight-line model and the paper's fast model, Eq. (9): line + m (pi - 2) R per zone crossed."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from allocbench.geometry.segments import segment_enters


def euclidean_matrix(uavs: NDArray[np.float64], tasks: NDArray[np.float64]) -> NDArray[np.float64]:
    """Straight-line distance between every UAV (rows) and every task (columns)."""
    return np.hypot(uavs[:, None, 0] - tasks[None, :, 0], uavs[:, None, 1] - tasks[None, :, 1])


def crossing_counts(uavs: NDArray[np.float64], tasks: NDArray[np.float64],
                    centers: NDArray[np.float64], radii: NDArray[np.float64]) -> NDArray[np.int64]:
    """How many zones each UAV-task segment enters (distance from centre to segment < R)."""
    counts = np.zeros((len(uavs), len(tasks)), dtype=np.int64)
    starts, ends = uavs[:, None, :], tasks[None, :, :]
    for center, radius in zip(centers, radii):
        counts += segment_enters(starts, ends, center, radius)
    return counts


def fast_matrix(uavs: NDArray[np.float64], tasks: NDArray[np.float64],
                centers: NDArray[np.float64], radii: NDArray[np.float64]) -> NDArray[np.float64]:
    """The paper's fast model: D = Dis + sum over crossed zones of (pi - 2) R_z.

    Eq. (8)-(9) of Wang et al.: the maximal detour around one circular zone, pi R - 2 R, is added
    for every zone whose interior the straight segment enters.  With unequal radii each crossed
    zone adds its own (pi - 2) R_z.
    """
    costs = euclidean_matrix(uavs, tasks)
    starts, ends = uavs[:, None, :], tasks[None, :, :]
    for center, radius in zip(centers, radii):
        costs += np.where(segment_enters(starts, ends, center, radius), (math.pi - 2) * radius, 0.0)
    return costs
