"""Progress a person can trust: the time a sweep has left, weighed by the kind of run, and the
one-line-at-intervals report for a log (the terminal's bar is the CLI's)."""

from __future__ import annotations

import math
import sys
import time
from collections import Counter
from collections.abc import Callable
from typing import Any

import numpy as np

PRIOR_EVALUATIONS_PER_S = 200_000.0  # a counted heuristic's rate before any of its runs has finished here (the built-in
# ones measure 0.1 to 1.5 million evaluations per second on the committed instances: 20,000 in 0.015 to 0.2 s)
RUN_OVERHEAD_S = 0.01  # a run's own cost beyond its solver (process, check, store): 0.009 s in the main job
LONG_ENGINE_S = 5.0  # an exact run expected to take longer is spaced out from the others (TimeLeft.order)


class TimeLeft:
    """The time a sweep has left: every run has an expected duration before it starts.

    A kind is a solver on a family at a problem size: a 10 x 10 run says little about a 200 x 200 one,
    and a lap run nothing about a routing one. A run's
    expectation is the mean measured time of its kind in this sweep; else its solver's measured time
    at other sizes, scaled by the pairs (an engine) or by the longer side (a counted heuristic, whose
    budget of evaluations is fixed), at most its time limit; else the store's history of that solver on
    that matrix; else the solver's own limit: a wall-time solver's ``seconds``, an engine's time
    limit (a second for a polynomial family's; once runs of that engine expected from their limit have
    finished, the limit times the share of it they took), a counted heuristic's budget at its measured
    evaluation rate (before it has run, the rate of every counted run so far; before any,
    :data:`PRIOR_EVALUATIONS_PER_S`). :meth:`order` starts the longest first and one run of every kind
    early, so the unknown part is never the tail.
    """

    def __init__(self, specs: list[Any], matrices: dict[str, Any], workers: int,
                 history: dict[tuple[str, str], list[float]] | None = None) -> None:
        self.workers = max(1, workers)
        shapes = {key: np.shape(getattr(value, "costs", value)) for key, value in matrices.items()}
        self._pairs = {key: int(np.prod(shape)) for key, shape in shapes.items()}
        # a counted heuristic's run is its budget of evaluations, each about as long as a solution: its time
        # grows with the longer side of the matrix, not with the pairs (an engine's grows with the pairs)
        self._side = {key: int(max(shape)) if len(shape) else 0 for key, shape in shapes.items()}
        self._history = {key: sum(values) / len(values) for key, values in (history or {}).items() if values}
        self.pending: Counter[tuple[str, str, tuple[int, int]]] = Counter()
        self._examples: dict[tuple[str, str, tuple[int, int]], Any] = {}
        for spec in specs:
            kind = self._kind(spec)
            self.pending[kind] += 1
            self._examples.setdefault(kind, spec)
        self.spent: dict[tuple[str, str, tuple[int, int]], list[float]] = {}
        self._rate: dict[tuple[str, str], list[float]] = {}  # (solver, family) -> [seconds, evaluations] so far
        self._calibration: dict[str, list[float]] = {}  # engine -> [seconds taken, limits] of runs foretold by limit

    def _kind(self, spec: Any) -> tuple[str, str, tuple[int, int]]:
        """(solver, family, (pairs, longer side))."""
        key = spec.matrix_hash
        return spec.solver, str(spec.problem), (self._pairs.get(key, 0), self._side.get(key, 0))

    def finished(self, spec: Any, seconds: float, nfe: float = 0.0) -> None:
        kind = self._kind(spec)
        if self._from_limit(spec):  # what the engines' limits foretold, against what the runs took
            took, foretold = self._calibration.get(spec.solver, [0.0, 0.0])
            self._calibration[spec.solver] = [took + max(0.0, seconds), foretold + self._engine_limit(spec)]
        self.pending[kind] -= 1
        total, count = self.spent.get(kind, [0.0, 0])
        self.spent[kind] = [total + max(0.0, seconds), count + 1]
        if nfe > 0:
            spent, evaluations = self._rate.get(kind[:2], [0.0, 0.0])
            self._rate[kind[:2]] = [spent + max(0.0, seconds), evaluations + nfe]

    def expected(self, spec: Any) -> float:
        """The seconds ``spec`` is expected to take (see the class)."""
        solver, family, size = kind = self._kind(spec)
        limit = float(spec.time_limit_s) if spec.time_limit_s else math.inf
        measured = self.spent.get(kind)
        if measured:
            return measured[0] / measured[1]
        others = [(t, c, self._scale(spec.kind, z)) for (s, f, z), (t, c) in self.spent.items()
                  if s == solver and f == family and z[0]]
        if others:
            per_unit = sum(t for t, _, _ in others) / max(1e-300, sum(c * u for _, c, u in others))
            return min(limit, per_unit * self._scale(spec.kind, size)) + RUN_OVERHEAD_S
        stored = self._history.get((solver, spec.matrix_hash))
        if stored is not None:
            return min(limit, stored) + RUN_OVERHEAD_S
        return min(limit, self._prior(spec)) + RUN_OVERHEAD_S

    @staticmethod
    def _engine_limit(spec: Any) -> float:
        return float(spec.time_limit_s) if spec.time_limit_s else 60.0

    def _from_limit(self, spec: Any) -> bool:
        """Whether ``spec``'s expectation is an engine's time limit alone (nothing measured or stored)."""
        if spec.kind != "exact" or (spec.params or {}).get("seconds") is not None:
            return False
        solver, family, _ = kind = self._kind(spec)
        if self.spent.get(kind) or any(s == solver and f == family for (s, f, _z) in self.spent):
            return False
        from allocbench.core.family import get_family
        return (solver, spec.matrix_hash) not in self._history and not get_family(spec.problem).polynomial

    @staticmethod
    def _scale(kind: str, size: tuple[int, int]) -> float:
        """The size a run's time grows with: the pairs for an engine, the longer side for a heuristic."""
        return float(size[0] if kind == "exact" else size[1])

    def _prior(self, spec: Any) -> float:
        """A run's duration from its solver's own limits alone."""
        seconds = (spec.params or {}).get("seconds")
        if seconds is None:
            from allocbench.solvers import registered
            registry_spec = registered(spec.solver)
            seconds = None if registry_spec is None else registry_spec.params.get("seconds")
        if isinstance(seconds, (int, float)) and seconds > 0:
            return float(seconds)
        if spec.kind == "exact":
            from allocbench.core.family import get_family
            if get_family(spec.problem).polynomial:  # an engine of a polynomial family: well under a second
                return 1.0
            # engines stop before their limit: by the share this engine's finished runs took (else every engine's)
            took, foretold = self._calibration.get(spec.solver) or [sum(v[i] for v in self._calibration.values())
                                                                    for i in (0, 1)]
            share = took / foretold if foretold > 0 else 1.0
            return self._engine_limit(spec) * share
        spent, evaluations = self._rate.get((spec.solver, str(spec.problem)), [0.0, 0.0])
        if not (spent > 0 and evaluations > 0):  # not run yet: the rate of every counted run so far
            spent = sum(t for t, _ in self._rate.values())
            evaluations = sum(e for _, e in self._rate.values())
        rate = evaluations / spent if spent > 0 and evaluations > 0 else PRIOR_EVALUATIONS_PER_S
        return float(spec.budget or 0) / rate

    def order(self, specs: list[Any]) -> list[Any]:
        """``specs`` with the longest expected first (the larger problem first among equals), except that
        the long exact runs are spaced out: after each, enough of the other runs to keep the other
        workers busy while it runs. An engine (CP-SAT runs several threads) then shares the machine with
        single-threaded runs, not with another engine, so its time limit buys the same search whether
        the sweep runs it first or last."""
        ranked = sorted(specs, key=lambda spec: (-self.expected(spec), -self._kind(spec)[2][0]))
        engines = [s for s in ranked if s.kind == "exact" and self.expected(s) > LONG_ENGINE_S]
        others = [s for s in ranked if not (s.kind == "exact" and self.expected(s) > LONG_ENGINE_S)]
        # one run of every kind first (a probe: each kind's time is measured within the first few percent),
        # then the rest, each group longest first
        seen: set[Any] = set()
        probes = [s for s in others if not (self._kind(s) in seen or seen.add(self._kind(s)))]
        probed = {id(s) for s in probes}
        others = probes + [s for s in others if id(s) not in probed]
        if self.workers < 2:
            return engines + others
        out: list[Any] = []
        taken = 0
        for engine in engines:
            out.append(engine)
            filled, wanted = 0.0, self.expected(engine) * (self.workers - 1)
            while taken < len(others) and filled < wanted:
                filled += self.expected(others[taken])
                out.append(others[taken])
                taken += 1
        return out + others[taken:]

    def remaining(self) -> tuple[float, int]:
        """(seconds left, 0): every run to do is expected (the second figure is kept for callers that
        counted runs without an estimate)."""
        left = 0.0
        for kind, count in self.pending.items():
            if count > 0:
                left += count * self.expected(self._examples[kind])
        return left / self.workers, 0

    def seconds_left(self) -> float:
        """The time left."""
        return self.remaining()[0]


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
