"""The measures every report shares: the success tolerance, the relative gap, the Wilson interval."""

from __future__ import annotations

import math

SUCCESS_RTOL = 1e-9
NO_FEASIBLE = "no_feasible"  # gap: a heuristic run that met the capacities nowhere (infinite gap, unsuccessful)
AGREE_RTOL = 1e-9
WILSON_Z = 1.959963984540054


def relative_gap(cost: float, optimum: float, sense: float = 1.0) -> float:
    """(cost - optimum) / |optimum| where the cost is minimised (``sense`` +1), (optimum - cost) /
    |optimum| where it is maximised (-1); 0 or inf when the optimum is 0, NaN without an optimum."""
    if not (math.isfinite(cost) and math.isfinite(optimum)):
        return math.nan if not math.isfinite(optimum) else math.inf
    if optimum == 0:
        return 0.0 if cost == 0 else math.inf
    return sense * (cost - optimum) / abs(optimum)


def tidy_gap(value: float) -> float:
    """A gap with the noise of floating point taken off: values within the success tolerance below 0
    (a bound or optimum recomputed a few ulps past a cost), and -0, read 0."""
    return 0.0 if -SUCCESS_RTOL < value <= 0 else value


def reaches(cost: float, target: float, sense: float = 1.0, rtol: float = SUCCESS_RTOL) -> bool:
    """Whether ``cost`` is as good as ``target`` but for ``rtol`` relative: at most target (1 + rtol)
    where the cost is minimised, at least target (1 - rtol) where it is maximised."""
    return bool(math.isfinite(cost) and sense * cost <= sense * target + rtol * abs(target))


def wilson_interval(successes: int, trials: int, z: float = WILSON_Z) -> tuple[float, float]:
    """Wilson score interval for a binomial proportion (Wilson 1927, doi:10.1080/01621459.1927.10502953)."""
    if trials == 0:
        return math.nan, math.nan
    p = successes / trials
    denom = 1 + z * z / trials
    centre = (p + z * z / (2 * trials)) / denom
    half = z * math.sqrt(p * (1 - p) / trials + z * z / (4 * trials * trials)) / denom
    low = 0.0 if successes == 0 else max(0.0, centre - half)  # exact ends: no rounding residue
    high = 1.0 if successes == trials else min(1.0, centre + half)
    return low, high
