"""Draw a report's figures in parallel: each figure is a job (a plotting function and its data), run
in forked processes so that matplotlib's per-figure layout does not sit on the critical path. A
figure that cannot be drawn is a line of the report saying why, never the end of it."""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import signal
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

from allocbench.core.failures import first_line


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


def _draw_one(figure: Figure) -> str:
    """Draw one figure; '' when it was written, else why it could not be drawn."""
    try:
        figure.draw(*figure.args)
    except Exception as exc:  # noqa: BLE001 - a figure never sinks its report
        with contextlib.suppress(Exception):
            import matplotlib.pyplot as plt
            plt.close("all")
        figure.path.unlink(missing_ok=True)  # a half-written file is not a figure
        return first_line(exc)
    return ""


@dataclass
class Drawn:
    """What drawing a report's figures gave: per section, the files written (relative to the report
    folder), and per figure that could not be drawn, why."""

    files: dict[str, list[str]] = field(default_factory=dict)
    failed: list[tuple[str, str]] = field(default_factory=list)  # (file, why)


def draw_all(figures: list[Figure], processes: int | None = None,
             progress: Callable[[int, int], None] | None = None) -> Drawn:
    """Draw every figure (in ``processes`` forked workers when there are several, default: the CPUs
    this process may use), calling ``progress(done, total)`` as they finish."""
    if processes is None:
        processes = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    processes = max(1, min(processes, len(figures)))
    whys: list[str] = []
    if processes > 1 and "fork" in multiprocessing.get_all_start_methods():
        pool = multiprocessing.get_context("fork").Pool(processes, initializer=_quiet_worker)
        try:
            for why in pool.imap(_draw_one, figures, chunksize=1):
                whys.append(why)
                if progress:
                    progress(len(whys), len(figures))
            pool.close()
        except Exception:  # noqa: BLE001 - a job that cannot travel (not picklable): the rest are drawn here
            pass
        finally:
            pool.terminate()
            pool.join()
    for figure in figures[len(whys):]:
        whys.append(_draw_one(figure))
        if progress:
            progress(len(whys), len(figures))
    drawn = Drawn()
    for figure, why in zip(figures, whys):
        name = f"{figure.path.parent.name}/{figure.path.name}"
        if why:
            drawn.failed.append((name, why))
        else:
            drawn.files.setdefault(figure.section, []).append(name)
    return drawn
