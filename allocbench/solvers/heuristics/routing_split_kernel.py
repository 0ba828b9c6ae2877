"""The giant-tour split compiled by numba (the loops of :mod:`allocbench.solvers.heuristics.routing_split_loop`)."""

from __future__ import annotations

from numba import njit

from allocbench.solvers.heuristics.routing_split_loop import split_batch as _split

split_batch = njit(cache=True, nogil=True)(_split)
