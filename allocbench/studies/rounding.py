"""Summary rows checked against what rounding can explain, not against a fixed tolerance.

A paper prints each per-run figure rounded to d decimals, so each printed x_i is the true value plus
an error |e_i| <= h = 0.5 * 10^-d, and the printed summary figure carries its own rounding h_s. A
stated statistic disagrees with the printed values only when the difference exceeds the largest
change those errors can cause:

* best, worst, mean, median (any convention): h + h_s (each moves by at most h when every value
  moves by at most h);
* variance with divisor n - k (k = 1 sample, k = 0 population): with d_i = x_i - mean,
  |S(x + e) - S(x)| <= (2 h sum|d_i| + n h^2) / (n - k), where sum|d_i| is bounded from the printed
  values as sum|y_i - mean(y)| + 2 n h; plus h_s.

The median is tried under the three common conventions for an even count (lower middle, upper
middle, their average); a stated median that fits one of them is a convention, not an error.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

MEDIAN_CONVENTIONS = ("average of the two middle values", "lower middle value", "upper middle value")


@dataclass(frozen=True)
class StatisticCheck:
    """One stated statistic against the per-run values it summarises."""

    statistic: str
    stated: float
    computed: float      # under the convention that fits best
    convention: str      # e.g. "sample (n - 1)" or "lower middle value"
    difference: float    # stated - computed
    bound: float         # the largest difference rounding can explain
    consistent: bool


def _medians(values: np.ndarray) -> dict[str, float]:
    ordered = np.sort(values)
    n = len(ordered)
    if n % 2:
        middle = float(ordered[n // 2])
        return {"middle value": middle}
    low, high = float(ordered[n // 2 - 1]), float(ordered[n // 2])
    return dict(zip(MEDIAN_CONVENTIONS, (0.5 * (low + high), low, high)))


def check_summary(values: list[float], stated: dict[str, float | None], half_width: float,
                  stated_half_width: float | None = None) -> list[StatisticCheck]:
    """Each stated statistic (best, worst, mean, median, variance) against the printed values."""
    y = np.asarray(values, dtype=float)
    n = len(y)
    h, hs = half_width, half_width if stated_half_width is None else stated_half_width
    candidates: dict[str, dict[str, tuple[float, float]]] = {
        "best": {"minimum": (float(y.min()), h + hs)},
        "worst": {"maximum": (float(y.max()), h + hs)},
        "mean": {"arithmetic mean": (float(y.mean()), h + hs)},
        "median": {name: (value, h + hs) for name, value in _medians(y).items()},
    }
    if n > 1:
        spread = float(np.abs(y - y.mean()).sum()) + 2 * n * h
        candidates["variance"] = {
            label: (float(np.var(y, ddof=k)), (2 * h * spread + n * h * h) / (n - k) + hs)
            for label, k in (("sample (n - 1)", 1), ("population (n)", 0))}
    out = []
    for statistic, options in candidates.items():
        value = stated.get(statistic)
        if value is None or (isinstance(value, float) and math.isnan(value)):
            continue
        fits = sorted(options.items(), key=lambda item: abs(value - item[1][0]) - item[1][1])
        name, (computed, bound) = fits[0]
        out.append(StatisticCheck(statistic, float(value), computed, name, float(value) - computed, bound,
                                  abs(value - computed) <= bound))
    return out
