"""What the adapters of other libraries' optimizers share: their encodings, versions and failures.

An adapter runs a library's optimizer on allocbench's counted :class:`~allocbench.core.problem.Problem`.
Every evaluation the library asks for goes through ``problem.evaluate_many``, so the harness, not
the library, counts it; when the budget or the time limit is reached the problem stops the run
(:class:`~allocbench.core.problem.BudgetExhausted`) after the last evaluation it allows, whatever the
library would have done next. An exception the library raises becomes a :class:`LibraryError`
naming the library: a failed run, recorded as data.

Encodings (the ``encoding`` parameter of each adapter):

* ``permutation``: an integer permutation of ``range(max(n_uavs, n_tasks))`` (lap, bottleneck),
  decoded by :class:`~allocbench.solvers.heuristics.encoding.Permutations`;
* ``random-keys``: a real vector of that length, decoded by ``argsort`` into a permutation (lap,
  bottleneck; Bean 1994);
* ``integer``: the UAV of each task, an integer in ``0..n_uavs-1`` (gap);
* ``rounded``: a real vector in ``[0, n_uavs)``, floored to the UAV of each task (gap);
* ``choice``: nevergrad's deterministic categorical variable, one per task (gap).
"""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version
from typing import Any

import numpy as np
from numpy.typing import NDArray

from allocbench.core.problem import Problem
from allocbench.solvers.heuristics.encoding import permutations

LIBRARIES_EXTRA = "pip install -e '.[libraries]'"
PERMUTATION_ENCODINGS = ("permutation", "random-keys")
VECTOR_ENCODINGS = ("integer", "rounded", "choice")


class LibraryError(RuntimeError):
    """The library's optimizer raised: the run failed, and the message names the library."""


def library_version(distribution: str) -> str | None:
    """The installed version of a distribution (read from its metadata, without importing it)."""
    try:
        return version(distribution)
    except PackageNotFoundError:
        return None


def accounting(library: str, how: str) -> str:
    """The accounting line of an adapter: library and version, and how its work is counted."""
    found = library_version(library)
    where = f"{library} {found}" if found else f"{library} (not installed: {LIBRARIES_EXTRA})"
    return f"{where}; counted by the harness: every solution the library evaluates is one evaluation; {how}"


def seed_from(rng: np.random.Generator) -> int:
    """The integer seed a library takes, drawn from the run's generator (same seed, same run)."""
    return int(rng.integers(2**31 - 1))


def encoding_for(problem: Problem, asked: str, default_permutation: str, default_vector: str,
                 supported: tuple[str, ...]) -> str:
    """The encoding a run uses: ``asked``, or for ``auto`` the family's default; ValueError when the
    family cannot be expressed in it or the adapter does not offer it."""
    vector_family = problem.family == "gap"
    chosen = asked if asked != "auto" else (default_vector if vector_family else default_permutation)
    fits = VECTOR_ENCODINGS if vector_family else PERMUTATION_ENCODINGS
    if chosen not in fits or chosen not in supported:
        offered = [e for e in supported if e in fits]
        raise ValueError(f"encoding {chosen!r} cannot express a {problem.family} problem here (use "
                         f"{' or '.join(offered)}, or auto)")
    return chosen


def encoded_length(problem: Problem) -> int:
    """Variables of an encoded solution: the permutation size, or one per task for gap."""
    return problem.n_tasks if problem.family == "gap" else permutations(problem).size


def decode(problem: Problem, encoding: str, x: NDArray[Any]) -> NDArray[np.int64]:
    """A batch of encoded solutions (rows) -> the assignments ``problem.evaluate_many`` takes."""
    x = np.atleast_2d(np.asarray(x))
    if encoding == "random-keys":
        return permutations(problem).tasks(np.argsort(x, axis=1, kind="stable"))
    if encoding == "permutation":
        return permutations(problem).tasks(np.rint(x).astype(np.int64))
    if encoding == "rounded":
        return np.clip(np.floor(x), 0, problem.n_uavs - 1).astype(np.int64)
    return np.clip(np.rint(x), 0, problem.n_uavs - 1).astype(np.int64)  # integer, choice


def evaluate_encoded(problem: Problem, encoding: str, x: NDArray[Any]) -> NDArray[np.float64]:
    """Counted values of a batch of encoded solutions (one evaluation each)."""
    return problem.evaluate_many(decode(problem, encoding, x))


def library_failed(library: str, exc: Exception) -> LibraryError:
    """The error a run records when the library raised ``exc``."""
    text = str(exc).strip().splitlines()
    return LibraryError(f"{library} raised {type(exc).__name__}: {text[0] if text else ''}".rstrip(": "))
