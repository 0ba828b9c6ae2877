"""Cost arrays checked at the boundary: finite or forbidden entries, no overflow, a complete assignment."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

# Costs above this in magnitude could overflow a float64 total of up to 10^8 pairs.
MAX_ABS_COST = 1e300


class InfeasibleError(ValueError):
    """No complete assignment exists (some task, or UAV, cannot be served)."""


def as_cost_array(costs: Any, what: str = "cost matrix") -> NDArray[np.float64]:
    """A float64 2-D, non-empty matrix with no NaN or -inf, and no entry so large that a total of
    ``min(shape)`` of them overflows; ``None`` (JSON ``null``) becomes ``inf``. ValueError naming
    ``what`` otherwise."""
    try:
        if not isinstance(costs, np.ndarray):
            costs = np.array(costs, dtype=object)
            costs[np.equal(costs, None)] = np.inf  # type: ignore[call-overload]  # numpy's stubs miss object arrays
        array = np.asarray(costs, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{what} must be a rectangular 2-D array of numbers") from None
    if array.ndim != 2 or array.shape[0] == 0 or array.shape[1] == 0:
        raise ValueError(f"{what} must be 2-D and non-empty, got shape {array.shape}")
    # two reductions without temporaries decide the usual case (NaN propagates through min)
    low, high = float(array.min()), float(array.max())
    if math.isnan(low):
        i, j = np.argwhere(np.isnan(array))[0]
        raise ValueError(f"{what} contains NaN at [{i}, {j}]")
    if low == -math.inf:
        i, j = np.argwhere(np.isneginf(array))[0]
        raise ValueError(f"{what} contains -inf at [{i}, {j}]")
    limit = MAX_ABS_COST / min(array.shape)
    if high == math.inf:  # forbidden pairs: the largest finite entry decides
        high = float(array.max(where=np.isfinite(array), initial=-math.inf))
    if max((abs(x) for x in (low, high) if math.isfinite(x)), default=0.0) > limit:
        too_large = np.isfinite(array) & (np.abs(array) > limit)
        i, j = np.argwhere(too_large)[0]
        raise ValueError(f"{what} entry [{i}, {j}] = {array[i, j]:.3g} is too large: a total of "
                         f"{min(array.shape)} such costs would overflow float64")
    return array


def check_cost_matrix(costs: Any) -> NDArray[np.float64]:
    """Validate a cost matrix: 2-D, non-empty, no NaN or -inf, and a complete assignment exists.

    ``None`` entries (JSON ``null``) mean a forbidden pair, like ``inf``.
    """
    array = as_cost_array(costs)
    if float(array.max()) < math.inf:
        return array
    finite = np.isfinite(array)
    if array.shape[0] >= array.shape[1]:
        dead = np.flatnonzero(~finite.any(axis=0))
        if len(dead):
            raise InfeasibleError(f"cost matrix is infeasible: task {dead[0]} cannot be reached by any UAV")
    else:
        dead = np.flatnonzero(~finite.any(axis=1))
        if len(dead):
            raise InfeasibleError(f"cost matrix is infeasible: UAV {dead[0]} can reach no task")
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import maximum_bipartite_matching
    matched = maximum_bipartite_matching(csr_matrix(finite.astype(np.int8)), perm_type="column")
    if (matched >= 0).sum() < min(array.shape):
        raise InfeasibleError("cost matrix is infeasible: no complete assignment exists "
                              f"(at most {(matched >= 0).sum()} of {min(array.shape)} pairs can be served)")
    return array
