"""Build the cost matrix of an instance under a distance model (euclidean, fast, exact, matrix)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from allocbench.core.family import get_family
from allocbench.instances.instance_file import GEOMETRIC_MODELS, MATRIX_MODEL, Instance, point_inside

# The tangent graph's cost grows about as k^2.3 in the zones: ~4 s at 100, ~20 s at 300 on 2 cores.
MAX_EXACT_ZONES = 500


def _unit_scale(*arrays: NDArray[np.float64]) -> float:
    """The power of two nearest the largest magnitude among the coordinates and radii."""
    largest = max((float(np.abs(a).max()) for a in arrays if a.size), default=0.0)
    return float(2.0 ** round(np.log2(largest))) if largest > 0 else 1.0


def cost_matrix(instance: Instance, model: str = "exact", clearance: float | None = None) -> NDArray[np.float64]:
    """The n_uavs x n_tasks flight-distance matrix of ``instance`` under ``model``.

    Parameters
    ----------
    instance : Instance
        A loaded instance (see :func:`allocbench.load_instance`).
    model : {"euclidean", "fast", "exact", "matrix"}
        ``euclidean`` is the straight line; ``fast`` is Eq. (9) of Wang et al., line plus
        (pi - 2) R for every zone whose interior the line enters; ``exact`` is the shortest path
        that avoids every zone's interior; ``matrix`` returns a matrix-only instance's costs.

    Returns
    -------
    numpy.ndarray
        float64, ``inf`` where a pair is unreachable (or forbidden). For a coordinate ``gap``
        instance each entry is the round trip (twice the one-way distance), the cost ``c_ij``
        of that family.
    """
    if get_family(instance.problem).round_trip and not instance.is_matrix:
        return 2.0 * one_way_matrix(instance, model, clearance)
    return one_way_matrix(instance, model, clearance)


def one_way_matrix(instance: Instance, model: str = "exact", clearance: float | None = None) -> NDArray[np.float64]:
    """The one-way flight-distance matrix of ``instance`` under ``model`` (see :func:`cost_matrix`)."""
    if instance.is_matrix:
        if model != MATRIX_MODEL:
            raise ValueError(f"{instance.path}: model: a matrix-only instance has only model 'matrix', not {model!r}")
        if clearance:
            raise ValueError(f"{instance.path}: clearance: has no meaning for a matrix-only instance")
        return np.array(instance.costs, dtype=float)
    return _flights(instance, model, clearance, instance.uavs, instance.tasks)


def leg_matrix(instance: Instance, model: str = "exact", clearance: float | None = None) -> NDArray[np.float64]:
    """Every leg a tour can fly: the square matrix over the bases, then the tasks, under ``model``.

    Row and column ``i < n_uavs`` is UAV i's base (``uavs[i]``), ``n_uavs + j`` is task j; entry
    (a, b) is the flight from point a to point b under the same geometry as :func:`cost_matrix`
    (straight line, the paper's Eq. (9), or the exact shortest path around every zone), so a
    base-to-task entry equals the one-way cost of that pair. Flights are symmetric: each entry is
    the shorter of the two directions as computed (they differ by rounding, ~1e-12 relative), and
    the diagonal is 0.

    Raises ValueError ``FILE: field: problem`` for a matrix-only instance (it has no points to fly
    between) and for the same bad models and clearances as :func:`cost_matrix`.
    """
    if instance.is_matrix:
        raise ValueError(f"{instance.path}: costs: a matrix-only instance has no points to fly legs between "
                         "(give uavs and tasks)")
    points = np.vstack([instance.uavs, instance.tasks])
    legs = _flights(instance, model, clearance, points, points)
    legs = np.minimum(legs, legs.T)
    np.fill_diagonal(legs, 0.0)
    return legs


def _flights(instance: Instance, model: str, clearance: float | None, starts: NDArray[np.float64],
             ends: NDArray[np.float64]) -> NDArray[np.float64]:
    """The flight lengths from each of ``starts`` (rows) to each of ``ends`` of a coordinate instance."""
    margin = instance.clearance if clearance is None else float(clearance)
    radii = instance.zone_radii + margin
    if margin:
        for field, points in (("uavs", instance.uavs), ("tasks", instance.tasks)):
            problem = point_inside(points, instance.zone_centers, instance.zone_radii, margin)
            if problem:
                raise ValueError(f"{instance.path}: {field}[{problem[0]}]: {problem[1]}")
    # Work at unit scale: squared distances neither overflow nor underflow at any magnitude, and a
    # power-of-two scale is exact, so every relative tolerance means the same at every scale.
    scale = _unit_scale(instance.uavs, instance.tasks, instance.zone_centers, radii)
    starts, ends, centers = starts / scale, ends / scale, instance.zone_centers / scale
    if model == "euclidean":
        from allocbench.geometry.straight import euclidean_matrix
        return euclidean_matrix(starts, ends) * scale
    if model == "fast":
        from allocbench.geometry.straight import fast_matrix
        return fast_matrix(starts, ends, centers, radii / scale) * scale
    if model == "exact":
        if instance.n_zones > MAX_EXACT_ZONES:
            raise ValueError(f"{instance.path}: zones: the exact model handles at most {MAX_EXACT_ZONES} zones "
                             f"(this instance has {instance.n_zones}; at 300 it already takes about 20 s); use "
                             "model fast, or fewer zones")
        from allocbench.geometry.shortest_paths import exact_matrix
        return exact_matrix(starts, ends, centers, radii / scale) * scale
    raise ValueError(f"{instance.path}: model: unknown model {model!r} "
                     f"(expected one of {', '.join(GEOMETRIC_MODELS)})")
