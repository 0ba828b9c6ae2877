"""Percentile bootstrap intervals for per-cell statistics (mean gap, median gap, ERT), seeded per cell.

Efron and Tibshirani, *An Introduction to the Bootstrap* (1993), Ch. 13: resample the runs with
replacement, recompute the statistic, and take the 2.5% and 97.5% order statistics. The ERT of a
resample without a success is infinite, so its upper end may be ``inf``: the data cannot exclude a
solver that never succeeds. Order statistics (not interpolated quantiles) keep ``inf`` exact.
"""

from __future__ import annotations

import hashlib
import math
from typing import Callable

import numpy as np

RESAMPLES = 2000
LEVEL = 0.95


def cell_rng(*key: object) -> np.random.Generator:
    """A generator seeded from a cell's identity, so an interval never depends on table order."""
    digest = hashlib.sha256("\x1f".join(map(str, key)).encode("utf-8", "surrogatepass")).digest()
    return np.random.default_rng(np.random.SeedSequence(int.from_bytes(digest[:16], "big")))


def _ends(values: np.ndarray, level: float) -> tuple[float, float]:
    ordered = np.sort(values)
    b = len(ordered)
    alpha = (1 - level) / 2
    return float(ordered[int(math.floor(alpha * (b - 1)))]), float(ordered[int(math.ceil((1 - alpha) * (b - 1)))])


def interval(samples: np.ndarray, statistic: Callable[[np.ndarray], np.ndarray], rng: np.random.Generator,
             resamples: int = RESAMPLES, level: float = LEVEL) -> tuple[float, float]:
    """Percentile interval of ``statistic`` (applied along axis 1 of a resamples x n array)."""
    x = np.asarray(samples, dtype=float)
    if x.size == 0:
        return math.nan, math.nan
    draws = x[rng.integers(0, x.size, size=(resamples, x.size))]
    return _ends(statistic(draws), level)


def mean_interval(samples: np.ndarray, rng: np.random.Generator) -> tuple[float, float]:
    return interval(samples, lambda d: d.mean(axis=1), rng)


def median_interval(samples: np.ndarray, rng: np.random.Generator) -> tuple[float, float]:
    return interval(samples, lambda d: np.median(d, axis=1), rng)


def ert_interval(reached: np.ndarray, spent: np.ndarray, rng: np.random.Generator,
                 resamples: int = RESAMPLES, level: float = LEVEL) -> tuple[float, float]:
    """Interval of ERT = sum(spent) / successes, resampling (reached, spent) pairs of runs."""
    reached = np.asarray(reached, dtype=bool)
    spent = np.asarray(spent, dtype=float)
    if reached.size == 0:
        return math.nan, math.nan
    idx = rng.integers(0, reached.size, size=(resamples, reached.size))
    wins = reached[idx].sum(axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        ert = np.where(wins > 0, spent[idx].sum(axis=1) / np.maximum(wins, 1), np.inf)
    return _ends(ert, level)
