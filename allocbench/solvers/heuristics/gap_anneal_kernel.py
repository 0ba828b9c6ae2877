"""gap-anneal's move loop compiled by numba (the function of :mod:`allocbench.solvers.heuristics.gap_anneal_moves`)."""

from __future__ import annotations

from numba import njit

from allocbench.solvers.heuristics.gap_anneal_moves import anneal_moves as _moves

anneal_moves = njit(cache=True, nogil=True)(_moves)
