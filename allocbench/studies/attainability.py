"""Attainability of published figures: is a reported value the cost of some assignment of the instance?

A figure printed to d decimals stands for every cost in [value - h, value + h], h = 0.5 * 10^-d. We
count the assignments whose cost falls in that window exactly, by meet in the middle: split the UAVs
into a first half and the rest; for every set S of tasks the first half may take, list the costs of
the first half's assignments onto S and of the rest onto the other tasks, sort the second list, and
count the pairs summing into the window with two binary searches per first-half cost. That visits
C(n, n/2) (n/2)! + C(n, n/2) (n - n/2)! partial assignments instead of n!, so n = 11 takes well
under a second. The same counts over a wider window give the local density of assignment costs,
and so the number of matches that chance alone would give a figure of that precision.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

MAX_ENUMERATED = 11  # n = max(n_uavs, n_tasks) up to which attainability is decided exactly


@dataclass(frozen=True)
class Attainability:
    """What enumeration says about one figure."""

    value: float
    half_width: float           # the figure stands for [value - half_width, value + half_width]
    attainable: bool | None     # None: not checked (too large)
    matches: int                # assignments whose cost is in the window
    nearest_cost: float         # the assignment cost nearest to the figure
    expected_by_chance: float   # matches a figure of this precision would get from the local density


def printed_half_width(values: list[float]) -> float:
    """Half a unit in the last printed decimal, from the most decimals among ``values`` (as written)."""
    decimals = 0
    for v in values:
        text = repr(float(v))
        if "e" in text or "E" in text:
            continue
        if "." in text:
            decimals = max(decimals, len(text.split(".")[1].rstrip("0")))
    return 0.5 * 10.0 ** -decimals


def _square(costs: NDArray[np.float64]) -> tuple[NDArray[np.float64], int]:
    """Pad to square with zero-cost dummies; the multiplicity with which each real assignment recurs."""
    n_uavs, n_tasks = costs.shape
    size = max(n_uavs, n_tasks)
    padded = np.zeros((size, size))
    padded[:n_uavs, :n_tasks] = costs
    return padded, math.factorial(size - min(n_uavs, n_tasks))


def _half_costs(costs: NDArray[np.float64], rows: list[int], tasks: tuple[int, ...]) -> NDArray[np.float64]:
    """Costs of every bijection of ``rows`` onto ``tasks`` (finite ones only)."""
    if not rows:
        return np.zeros(1)
    perms = np.array(list(itertools.permutations(tasks)), dtype=np.int64)
    values = costs[np.array(rows)[None, :], perms].sum(axis=1)
    return values[np.isfinite(values)]


class AssignmentCosts:
    """The multiset of all assignment costs of a small matrix, queried by meet in the middle."""

    def __init__(self, costs: NDArray[np.float64]) -> None:
        padded, self.multiplicity = _square(np.asarray(costs, dtype=float))
        size = len(padded)
        if size > MAX_ENUMERATED:
            raise ValueError(f"enumeration is limited to n <= {MAX_ENUMERATED}, got {size}")
        first = list(range(size // 2))
        rest = list(range(size // 2, size))
        self.pairs: list[tuple[NDArray[np.float64], NDArray[np.float64]]] = []
        for chosen in itertools.combinations(range(size), len(first)):
            others = tuple(j for j in range(size) if j not in chosen)
            a = _half_costs(padded, first, chosen)
            b = np.sort(_half_costs(padded, rest, others))
            if a.size and b.size:
                self.pairs.append((a, b))

    def nearest(self, value: float) -> float:
        """The assignment cost nearest to ``value``."""
        return float(self.nearest_many(np.array([value]))[0])

    def count(self, low: float, high: float) -> int:
        """Assignments (counted once each) whose cost lies in [low, high]."""
        return int(self.count_many(np.array([low]), np.array([high]))[0])

    def count_many(self, lows: NDArray[np.float64], highs: NDArray[np.float64]) -> NDArray[np.int64]:
        """For each window [lows[k], highs[k]], the assignments whose cost lies in it."""
        total = np.zeros(len(lows), dtype=np.int64)
        for a, b in self.pairs:
            above = np.searchsorted(b, highs[:, None] - a[None, :], side="right")
            below = np.searchsorted(b, lows[:, None] - a[None, :], side="left")
            total += (above - below).sum(axis=1)
        return total // self.multiplicity

    def nearest_many(self, values: NDArray[np.float64]) -> NDArray[np.float64]:
        """For each value, the assignment cost nearest to it."""
        best = np.full(len(values), np.nan)
        gap = np.full(len(values), np.inf)
        for a, b in self.pairs:
            target = values[:, None] - a[None, :]
            pos = np.searchsorted(b, target)
            for idx in (np.clip(pos - 1, 0, len(b) - 1), np.clip(pos, 0, len(b) - 1)):
                total = a[None, :] + b[idx]
                here = np.abs(total - values[:, None])
                k = here.argmin(axis=1)
                found = here[np.arange(len(values)), k]
                better = found < gap
                gap = np.where(better, found, gap)
                best = np.where(better, total[np.arange(len(values)), k], best)
        return best


def attainability_many(costs: NDArray[np.float64] | None, values: list[float], half_width: float,
                       enumerated: AssignmentCosts | None = None) -> list[Attainability]:
    """Whether some assignment of ``costs`` has each of ``values`` as its cost to within ``half_width``,
    with the number of matches expected by chance from the density of assignment costs around it."""
    if enumerated is None:
        if costs is None or max(costs.shape) > MAX_ENUMERATED:
            return [Attainability(v, half_width, None, 0, math.nan, math.nan) for v in values]
        enumerated = AssignmentCosts(costs)
    v = np.asarray(values, dtype=float)
    matches = enumerated.count_many(v - half_width, v + half_width)
    nearest = enumerated.nearest_many(v)
    # local density: the narrowest of a ladder of windows (from 100 half-widths up, doubling) that
    # holds at least 50 assignments, or the widest
    start = np.maximum(np.maximum(half_width * 100, np.abs(nearest - v) * 2), 1e-12)
    ladder = start[:, None] * 2.0 ** np.arange(32)[None, :]
    # climb the ladder a rung at a time, counting only the values that have not yet reached 50
    # (each window is counted on its own, so this is the full ladder's result at a fraction of its cost)
    pick = np.full(len(v), ladder.shape[1] - 1)
    picked = np.zeros(len(v))
    open_rows = np.arange(len(v))
    for rung in range(ladder.shape[1]):
        width = ladder[open_rows, rung]
        counts = enumerated.count_many(v[open_rows] - width, v[open_rows] + width)
        done = (counts >= 50) | (rung == ladder.shape[1] - 1)
        pick[open_rows[done]] = rung
        picked[open_rows[done]] = counts[done]
        open_rows = open_rows[~done]
        if not open_rows.size:
            break
    rows = np.arange(len(v))
    expected = picked / (2 * ladder[rows, pick]) * (2 * half_width)
    return [Attainability(float(v[k]), half_width, bool(matches[k] > 0), int(matches[k]), float(nearest[k]),
                          float(expected[k])) for k in range(len(v))]
