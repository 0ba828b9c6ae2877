"""The giant-tour split compiled by numba (the loops of :mod:`allocbench.solvers.heuristics.routing_split_loop`)."""

from __future__ import annotations

from numba import njit

from allocbench.solvers.heuristics.routing_split_loop import fits as _fits
from allocbench.solvers.heuristics.routing_split_loop import prize_split_batch as _prize_split
from allocbench.solvers.heuristics.routing_split_loop import split_batch as _split

split_batch = njit(cache=True, nogil=True)(_split)
prize_split_batch = njit(cache=True, nogil=True)(_prize_split)
fits = njit(cache=True, nogil=True)(_fits)
