"""Draw a report's figures in parallel: each figure is a job (a plotting function and its data), run
in forked processes so that matplotlib's per-figure layout does not sit on the critical path."""

from __future__ import annotations

import multiprocessing
import os
import signal
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable


@dataclass(frozen=True)
class Figure:
    """One PNG of a report: its section, where it goes, and how to draw it (``draw(*args)`` writes
    ``path``, which is among the arguments)."""

    section: str
    path: Path
    draw: Callable[..., None]
    args: tuple[Any, ...]


def _quiet_worker() -> None:
    # the sweep's handlers belong to the parent: a worker stops with its pool, Ctrl-C is the parent's
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _draw_one(figure: Figure) -> None:
    figure.draw(*figure.args)


def draw_all(figures: list[Figure], processes: int | None = None) -> dict[str, list[str]]:
    """Draw every figure (in ``processes`` forked workers when there are several, default: the CPUs
    this process may use); returns, per section, the paths relative to the report folder."""
    if processes is None:
        processes = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    processes = max(1, min(processes, len(figures)))
    if processes > 1 and "fork" in multiprocessing.get_all_start_methods():
        pool = multiprocessing.get_context("fork").Pool(processes, initializer=_quiet_worker)
        try:
            pool.map(_draw_one, figures, chunksize=1)
            pool.close()
        finally:
            pool.terminate()
            pool.join()
    else:
        for figure in figures:
            _draw_one(figure)
    files: dict[str, list[str]] = {}
    for figure in figures:
        files.setdefault(figure.section, []).append(f"{figure.path.parent.name}/{figure.path.name}")
    return files
