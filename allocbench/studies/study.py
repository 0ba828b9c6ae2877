"""A study of a sweep as a value: its tables, its report sections, its files."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any


@dataclass(frozen=True)
class Study:
    """A study of a sweep: ``analyse(instances, results, summary, matrices)`` computes its tables,
    ``sections`` render them (functions of the report's context), ``write_files(tables, folder)``
    writes its files and returns their names.

    A study may add runs of its own: ``extra_solvers`` on the instances it ``covers``, when
    ``adds_extra(config, solvers)`` says so; ``extra_note(solvers, cells)`` is the sweep's line about
    them and ``extra_accounting`` prefixes their accounting in the report."""

    name: str
    analyse: Callable[..., Any]
    sections: tuple[Callable[[Any], list[str]], ...] = ()
    write_files: Callable[[Any, Path], list[str]] | None = None
    extra_solvers: tuple[str, ...] = ()
    adds_extra: Callable[[Any, Sequence[str]], bool] | None = None
    covers: Callable[[Any], bool] | None = None
    extra_note: Callable[[Sequence[str], int], str] | None = None
    extra_accounting: str = ""
