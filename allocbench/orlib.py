"""OR-Library GAP files (gap1-gap12, gapa-gapd) converted into allocbench matrix-only gap instances.

The format (Beasley, OR-Library, ``gapinfo``): the number of problems P; then for each problem the
number of agents m and jobs n, the m x n cost (or profit) matrix row by row, the m x n resource
matrix, and the m capacities. Numbers are separated by any white space. Copies that circulate with
each problem's optimum written after its capacities are read too, and that value is kept as the
file's stated optimum.

gap1-gap12 are maximisation problems. They are written with costs ``c_ij = offset - p_ij``, where
``offset`` is the problem's largest profit, so every cost is >= 0. Every job is assigned exactly
once, so a total cost C is the profit ``n * offset - C``, and the least cost is the greatest profit.
The file records this in its description and in ``generator``, and turns a published optimum into a
``reference`` entry on the cost scale. gapa-gapd are minimisation problems and are written as they
are.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

SENSES = ("max", "min")
FORMAT = "OR-Library GAP"


class OrlibError(ValueError):
    """A file that is not in the OR-Library GAP format: one line naming the file and the place."""


@dataclass(frozen=True)
class GapProblem:
    """One problem of an OR-Library GAP file, as printed there (agents x jobs)."""

    costs: tuple[tuple[float, ...], ...]
    weights: tuple[tuple[float, ...], ...]
    capacities: tuple[float, ...]
    stated_optimum: float | None = None

    @property
    def n_agents(self) -> int:
        return len(self.capacities)

    @property
    def n_jobs(self) -> int:
        return len(self.costs[0])


def _numbers(path: Path) -> list[float]:
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise OrlibError(f"{path}: not a text file (not UTF-8)") from None
    values = []
    for index, token in enumerate(text.split()):
        try:
            value = float(token)
        except ValueError:
            raise OrlibError(f"{path}: number {index + 1}: expected a number, got {token[:40]!r}") from None
        if not math.isfinite(value):
            raise OrlibError(f"{path}: number {index + 1}: must be finite, got {token[:40]!r}")
        values.append(int(value) if value.is_integer() else value)
    return values


def _parse(path: Path, values: list[float], stated: bool) -> list[GapProblem]:
    if not values:
        raise OrlibError(f"{path}: empty file")
    count, position, problems = values[0], 1, []
    if not (isinstance(count, int) and count >= 1):
        raise OrlibError(f"{path}: number of problems: expected an integer >= 1, got {count}")

    def take(amount: int, what: str, k: int) -> list[float]:
        nonlocal position
        if position + amount > len(values):
            raise OrlibError(f"{path}: problem {k}: {what}: expected {amount} numbers, the file ends after "
                             f"{len(values) - position}")
        chunk = values[position:position + amount]
        position += amount
        return chunk

    for k in range(1, count + 1):
        m, n = take(2, "agents and jobs", k)
        if not (isinstance(m, int) and isinstance(n, int) and m >= 1 and n >= 1):
            raise OrlibError(f"{path}: problem {k}: agents and jobs: expected two integers >= 1, got {m} {n}")
        costs = take(m * n, "costs", k)
        weights = take(m * n, "resources", k)
        capacities = take(m, "capacities", k)
        optimum = take(1, "stated optimum", k)[0] if stated else None
        problems.append(GapProblem(tuple(tuple(costs[i * n:(i + 1) * n]) for i in range(m)),
                                   tuple(tuple(weights[i * n:(i + 1) * n]) for i in range(m)),
                                   tuple(capacities), optimum))
    if position != len(values):
        raise OrlibError(f"{path}: {len(values) - position} numbers left after the {count} problems the file "
                         f"announces")
    return problems


def read_gap_file(path: str | Path) -> list[GapProblem]:
    """Every problem of an OR-Library GAP file (either layout: with or without stated optima)."""
    path = Path(path)
    values = _numbers(path)
    try:
        return _parse(path, values, stated=False)
    except OrlibError as plain:
        try:
            return _parse(path, values, stated=True)
        except OrlibError:
            raise plain from None


def instance_document(problem: GapProblem, name: str, sense: str, source: str,
                      published: float | None = None) -> dict:
    """The allocbench instance (a JSON-ready dict) of one OR-Library problem.

    ``published`` is the problem's published optimum in the file's own sense (a profit for
    ``sense="max"``); it becomes a ``reference`` entry on the cost scale.
    """
    if sense not in SENSES:
        raise ValueError(f"--sense: expected one of {', '.join(SENSES)}, got {sense!r}")
    n = problem.n_jobs
    generator: dict = {"family": "or-library", "format": FORMAT, "source": source, "sense": sense,
                       "agents": problem.n_agents, "jobs": n}
    if sense == "max":
        offset = max(max(row) for row in problem.costs)
        costs = [[offset - p for p in row] for row in problem.costs]
        generator.update(offset=offset, profit_of_cost=f"profit = {n} * {offset} - cost")
        description = (f"{name}: {FORMAT} problem from {source}, a maximisation problem written as costs "
                       f"c_ij = {offset} - p_ij (its largest profit minus the profit). Every job is assigned "
                       f"once, so a total cost C is the profit {n} * {offset} - C = {n * offset} - C.")
        to_cost = (lambda value: n * offset - value)
    else:
        costs = [list(row) for row in problem.costs]
        description = f"{name}: {FORMAT} problem from {source}, a minimisation problem, written as it is."
        to_cost = (lambda value: value)
    document: dict = {"name": name, "description": description, "problem": "gap", "costs": costs,
                      "weights": [list(row) for row in problem.weights], "capacities": list(problem.capacities),
                      "generator": generator}
    if problem.stated_optimum is not None:
        generator["stated_optimum"] = problem.stated_optimum
    if published is not None:
        generator["published_optimum"] = published
        document["reference"] = [{"source": f"published optimum ({sense}imisation) {published:g}, {source}",
                                  "model": "matrix", "best": to_cost(published)}]
    return document


def convert_gap_file(path: str | Path, out: str | Path, sense: str,
                     optima: list[float] | None = None) -> list[Path]:
    """Write one instance file per problem of ``path`` into ``out`` (``STEM-K.json``, K from 1).

    ``optima`` gives the published optimum of each problem in the file's sense; without it a stated
    optimum in the file is used. Each file written is read back by the instance loader, so a problem
    it would refuse (say, a job no agent can take within its capacity) fails here, naming the field.
    """
    from .instance import InstanceError, load_instance
    path, folder = Path(path), Path(out)
    problems = read_gap_file(path)
    if optima is not None and len(optima) != len(problems):
        raise OrlibError(f"--optima: {path} holds {len(problems)} problems, got {len(optima)} optima")
    for k, problem in enumerate(problems, start=1):
        if optima is not None and problem.stated_optimum is not None and optima[k - 1] != problem.stated_optimum:
            raise OrlibError(f"--optima: problem {k}: {optima[k - 1]:g} differs from the optimum {path.name} "
                             f"states ({problem.stated_optimum:g})")
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for k, problem in enumerate(problems, start=1):
        published = optima[k - 1] if optima is not None else problem.stated_optimum
        name = f"{path.stem}-{k}"
        target = folder / f"{name}.json"
        target.write_text(json.dumps(instance_document(problem, name, sense, f"{path.name} problem {k}", published))
                          + "\n")
        try:
            load_instance(target)
        except InstanceError as exc:
            target.unlink()
            raise OrlibError(f"{path}: problem {k}: {str(exc).split(': ', 1)[1]}") from None
        written.append(target)
    return written
