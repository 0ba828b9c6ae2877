"""A study of a sweep as a value: its tables, its report sections, its files."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any


@dataclass(frozen=True)
class Study:
    """A study of a sweep: ``analyse(instances, results, summary, matrices)`` computes its tables,
    ``sections`` render them (functions of the report's context), ``write_files(tables, folder)``
    writes its files and returns their names."""

    name: str
    analyse: Callable[..., Any]
    sections: tuple[Callable[[Any], list[str]], ...] = ()
    write_files: Callable[[Any, Path], list[str]] | None = None
