"""Progress a person can trust: the time a sweep has left, weighed by the kind of run, and the
one-line-at-intervals report for a log (the terminal's bar is the CLI's)."""

from __future__ import annotations

import sys
import time
from collections import Counter
from collections.abc import Callable
from typing import Any

import numpy as np


class TimeLeft:
    """The time a sweep has left, from the mean measured time of each kind of run still to do.

    A kind is a solver at a problem size: a 10 x 10 run says little about a 200 x 200 one. A kind
    with no finished run yet borrows its solver's measured time per pair at other sizes; the runs of
    a solver with no finished run at all are counted apart (:meth:`remaining`), never guessed.
    """

    def __init__(self, specs: list[Any], matrices: dict[str, Any], workers: int) -> None:
        self.workers = max(1, workers)
        self._pairs = {key: int(np.size(getattr(value, "costs", value))) for key, value in matrices.items()}
        self.pending = Counter(self._kind(spec) for spec in specs)
        self.spent: dict[tuple[str, int], list[float]] = {}

    def _kind(self, spec: Any) -> tuple[str, int]:
        return spec.solver, self._pairs.get(spec.matrix_hash, 0)

    def finished(self, spec: Any, seconds: float) -> None:
        kind = self._kind(spec)
        self.pending[kind] -= 1
        total, count = self.spent.get(kind, [0.0, 0])
        self.spent[kind] = [total + max(0.0, seconds), count + 1]

    def remaining(self) -> tuple[float, int]:
        """(seconds left for the runs whose solver has been timed, runs of solvers not timed yet)."""
        left, untimed = 0.0, 0
        for (solver, pairs), count in self.pending.items():
            if count <= 0:
                continue
            measured = self.spent.get((solver, pairs))
            if measured:
                left += count * measured[0] / measured[1]
                continue
            others = [(t, c, p) for (s, p), (t, c) in self.spent.items() if s == solver and p]
            if not others:
                untimed += count
                continue
            per_pair = sum(t for t, _, _ in others) / max(1e-300, sum(c * p for _, c, p in others))
            left += count * per_pair * pairs
        return left / self.workers, untimed

    def seconds_left(self) -> float | None:
        """The time left, or None while some solver still to run has no finished run."""
        left, untimed = self.remaining()
        return None if untimed else left


def time_left_text(left: tuple[float, int] | None) -> str:
    """'about 4 min left', with the runs whose solver has not been timed yet beside it
    (:meth:`TimeLeft.remaining`; None: nothing is known yet)."""
    if left is None:
        return "time left not known yet"
    seconds, untimed = left
    if seconds < 90:
        text = f"about {seconds:.0f} s left"
    else:
        text = f"about {seconds / 60:.0f} min left" if seconds < 5400 else f"about {seconds / 3600:.1f} h left"
    return text + (f" + {untimed} runs of solvers not timed yet" if untimed > 1 else
                   " + runs of a solver not timed yet" if untimed else "")


def stderr_progress(prefix: str = "allocbench", interval_s: float = 10.0
                    ) -> Callable[[int, int, Any], None]:
    """A progress callback for a log (not a terminal): one line at most every ``interval_s`` seconds
    and at the end, with percentage, rate and the time left (:class:`TimeLeft`)."""
    state = {"last": 0.0, "start": time.perf_counter()}

    def report(done: int, total: int, seconds_left: tuple[float, int] | None = None) -> None:
        now = time.perf_counter()
        if total and (done == total or now - state["last"] >= interval_s):
            state["last"] = now
            elapsed = now - state["start"]
            rate = done / elapsed if elapsed > 0 else 0.0
            left = f", {time_left_text(seconds_left)}" if done < total else ""
            print(f"{prefix}: {done}/{total} runs ({100 * done / total:.0f}%), {rate:.1f} runs/s, "
                  f"{elapsed:.0f} s{left}", file=sys.stderr, flush=True)
    return report


def progress_for(quiet: bool, label: str = "allocbench") -> Callable[..., None] | None:
    """A bar with percentage, rate and the time left on a terminal (tqdm); one line at intervals
    otherwise. The time left is the harness's estimate per kind of run (solver x size), not tqdm's
    mean rate; the callback's ``close()`` ends the bar (an interrupted sweep closes it first)."""
    if quiet:
        return None

    if not sys.stderr.isatty():
        return stderr_progress(label)
    from tqdm import tqdm
    state: dict[str, Any] = {}

    def report(done: int, total: int, seconds_left: Any = None) -> None:
        bar = state.get("bar")
        if bar is None or bar.total != total:
            if bar is not None:
                bar.close()
            bar = state["bar"] = tqdm(total=total, unit="run", desc=label, file=sys.stderr, dynamic_ncols=True,
                                      bar_format="{desc}: {percentage:3.0f}%|{bar}| {n_fmt}/{total_fmt} "
                                                 "[{elapsed}, {rate_fmt}{postfix}]")
        bar.set_postfix_str(time_left_text(seconds_left) if done < total else "", refresh=False)
        bar.update(done - bar.n)
        if done >= total:
            bar.close()

    def close() -> None:
        if state.get("bar") is not None:
            state["bar"].close()
    report.close = close  # type: ignore[attr-defined]
    report.bar = lambda: state.get("bar")  # type: ignore[attr-defined]
    return report


def say_for(quiet: bool, progress: Any = None) -> Callable[[str], None]:
    """Lines for the user on stderr; above the progress bar when one is drawn."""
    if quiet:
        return lambda text: None

    def say(text: str) -> None:
        bar = progress.bar() if hasattr(progress, "bar") else None
        if bar is not None and not bar.disable:
            bar.write(f"allocbench: {text}", file=sys.stderr)
        else:
            print(f"allocbench: {text}", file=sys.stderr, flush=True)
    return say
