"""Exact shortest flight paths around any number of circular no-fly zones: the matrix of every
UAV x task pair, tile by tile on the tangent visibility graph (:mod:`.zone_graph`, :mod:`.blocked`)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from allocbench.geometry.blocked import blocked_distance_matrix
from allocbench.geometry.zone_graph import ANGLE_TOL, TWO_PI, Arc, Segment, ZoneGraph  # noqa: F401 - the geometry's public names

__all__ = ["ANGLE_TOL", "TWO_PI", "Arc", "Segment", "ZoneGraph", "distance_matrix", "exact_matrix"]


def distance_matrix(graph: ZoneGraph, uavs: NDArray[np.float64], tasks: NDArray[np.float64],
                    workers: int | None = None) -> NDArray[np.float64]:
    """Shortest zone-avoiding flight length for every UAV (rows) and task (columns); inf if none.

    Computed tile by tile with zones culled per tile, on ``workers`` threads (default: every CPU
    this process may use), by :func:`allocbench.geometry.blocked.blocked_distance_matrix`; the
    result equals :meth:`ZoneGraph.distance_matrix_reference` entry for entry.
    """
    uavs = np.asarray(uavs, dtype=float).reshape(-1, 2)
    tasks = np.asarray(tasks, dtype=float).reshape(-1, 2)
    return blocked_distance_matrix(graph, uavs, tasks, workers=workers)


def exact_matrix(uavs: NDArray[np.float64], tasks: NDArray[np.float64],
                 centers: NDArray[np.float64], radii: NDArray[np.float64]) -> NDArray[np.float64]:
    """Exact zone-avoiding flight lengths, UAVs x tasks (inf where no path exists)."""
    return distance_matrix(ZoneGraph(centers, radii), uavs, tasks)
