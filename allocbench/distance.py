"""Build the cost matrix of an instance under a distance model (euclidean, fast, exact, matrix)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .instance import GEOMETRIC_MODELS, MATRIX_MODEL, Instance


def cost_matrix(instance: Instance, model: str = "exact") -> NDArray[np.float64]:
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
        float64, ``inf`` where a pair is unreachable (or forbidden).
    """
    if instance.is_matrix:
        if model != MATRIX_MODEL:
            raise ValueError(f"{instance.path}: model: a matrix-only instance has only model 'matrix', not {model!r}")
        return np.array(instance.costs, dtype=float)
    if model == "euclidean":
        from .geometry.straight import euclidean_matrix
        return euclidean_matrix(instance.uavs, instance.tasks)
    if model == "fast":
        from .geometry.straight import fast_matrix
        return fast_matrix(instance.uavs, instance.tasks, instance.zone_centers, instance.zone_radii)
    if model == "exact":
        from .geometry.exact import exact_matrix
        return exact_matrix(instance.uavs, instance.tasks, instance.zone_centers, instance.zone_radii)
    raise ValueError(f"{instance.path}: model: unknown model {model!r} "
                     f"(expected one of {', '.join(GEOMETRIC_MODELS)})")
