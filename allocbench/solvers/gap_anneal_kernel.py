"""gap-anneal's move loop compiled by numba (the same function as :mod:`allocbench.solvers.gap_anneal_moves`)."""

from __future__ import annotations

from numba import njit

from .gap_anneal_moves import anneal_moves as _moves

anneal_moves = njit(cache=True, nogil=True)(_moves)
