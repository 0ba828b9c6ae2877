"""The routing local search compiled by numba (the loops of
:mod:`allocbench.solvers.heuristics.routing_descent_loop`)."""

from __future__ import annotations

from numba import njit

from allocbench.solvers.heuristics.routing_descent_loop import accept as _accept
from allocbench.solvers.heuristics.routing_descent_loop import descend as _descend

descend = njit(cache=True, nogil=True)(_descend)
accept = njit(cache=True, nogil=True)(_accept)
