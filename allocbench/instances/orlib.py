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

Collections that hold one problem per file print it without OR-Library's leading count (the
published types A-E of ``fontanf/generalizedassignmentsolver`` and AssignmentProblems.jl); that
layout is read too, and a folder of such files is converted in one call, each file named by its
stem. Published values (a bound, an optimum, a best known cost) come from a CSV with an
``instance`` column naming each file's stem; they are kept in ``generator`` and the optimum (or,
for an open instance, the best known cost, labelled as such) becomes a ``reference`` entry.
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass, field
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
    counted: bool = True  # False: read from a one-problem file without OR-Library's leading count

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


def _single(path: Path, values: list[float]) -> GapProblem | None:
    """The one problem of a file without OR-Library's leading count (``m n``, costs, resources,
    capacities), or None if the numbers do not have that layout's length."""
    if len(values) < 2:
        return None
    m, n = values[0], values[1]
    if not (isinstance(m, int) and isinstance(n, int) and m >= 1 and n >= 1) or len(values) != 2 + 2 * m * n + m:
        return None
    costs, weights = values[2:2 + m * n], values[2 + m * n:2 + 2 * m * n]
    return GapProblem(tuple(tuple(costs[i * n:(i + 1) * n]) for i in range(m)),
                      tuple(tuple(weights[i * n:(i + 1) * n]) for i in range(m)), tuple(values[2 + 2 * m * n:]),
                      counted=False)


def read_gap_file(path: str | Path) -> list[GapProblem]:
    """Every problem of an OR-Library GAP file: OR-Library's layout (a count, then the problems,
    with or without stated optima) or one problem without the count."""
    path = Path(path)
    values = _numbers(path)
    try:
        return _parse(path, values, stated=False)
    except OrlibError as plain:
        try:
            return _parse(path, values, stated=True)
        except OrlibError:
            single = _single(path, values)
            if single is not None:
                return [single]
            raise plain from None


@dataclass(frozen=True)
class Published:
    """A problem's published values in its file's sense: a bound on the optimum (a lower bound for
    min, an upper bound for max), the optimum where the source gives one, the best known value,
    and the source's status and labels (type, set)."""

    bound: float | None = None
    optimum: float | None = None
    best_known: float | None = None
    status: str = ""
    labels: dict[str, str] = field(default_factory=dict)


VALUE_COLUMNS = {"lower_bound": "bound", "optimum": "optimum", "best_known": "best_known"}
LABEL_COLUMNS = ("type", "set", "orlib_name", "status")


def read_values(path: str | Path) -> dict[str, tuple[Published, str | None]]:
    """The published values of a CSV (``instance`` column = file stem; optional ``lower_bound``,
    ``optimum``, ``best_known``, ``status``, ``type``, ``set``, ``sense``) by instance name, each with
    its stated sense (None if the CSV has no ``sense`` column)."""
    path = Path(path)
    try:
        with path.open(newline="", encoding="utf-8") as handle:
            rows = list(csv.DictReader(handle))
    except FileNotFoundError:
        raise OrlibError(f"--values: {path}: no such file") from None
    except (UnicodeDecodeError, csv.Error) as exc:
        raise OrlibError(f"--values: {path}: not a CSV file ({exc})") from None
    if not rows or "instance" not in rows[0]:
        raise OrlibError(f"--values: {path}: expected a header row with an 'instance' column")
    table: dict[str, tuple[Published, str | None]] = {}
    for line, row in enumerate(rows, start=2):
        name = (row.get("instance") or "").strip()
        if not name:
            raise OrlibError(f"--values: {path}: line {line}: instance: empty")
        if name in table:
            raise OrlibError(f"--values: {path}: line {line}: instance: {name!r} appears twice")
        where = f"--values: {path}: line {line}"
        numbers: dict[str, float | None] = {}
        for column, key in VALUE_COLUMNS.items():
            text = (row.get(column) or "").strip()
            try:
                value = float(text) if text else None
            except ValueError:
                raise OrlibError(f"{where}: {column}: expected a number, got {text[:40]!r}") from None
            if value is not None and not math.isfinite(value):
                raise OrlibError(f"{where}: {column}: must be finite, got {text[:40]!r}")
            numbers[key] = int(value) if value is not None and value.is_integer() else value
        sense = (row.get("sense") or "").strip() or None
        if sense is not None and sense not in SENSES:
            raise OrlibError(f"{where}: sense: expected one of {', '.join(SENSES)}, got {sense!r}")
        labels = {key: row[key].strip() for key in LABEL_COLUMNS if (row.get(key) or "").strip()}
        table[name] = (Published(status=labels.pop("status", ""), labels=labels, **numbers), sense)
    return table


def instance_document(problem: GapProblem, name: str, sense: str, source: str,
                      published: float | None = None, values: Published | None = None) -> dict:
    """The allocbench instance (a JSON-ready dict) of one OR-Library problem.

    ``published`` is the problem's published optimum in the file's own sense (a profit for
    ``sense="max"``); it becomes a ``reference`` entry on the cost scale. ``values`` are the
    published values of a collection (:func:`read_values`), kept in ``generator`` on the cost scale;
    their optimum, or without one their best known value (labelled "not proven"), becomes the
    reference.
    """
    if sense not in SENSES:
        raise ValueError(f"--sense: expected one of {', '.join(SENSES)}, got {sense!r}")
    n = problem.n_jobs
    generator: dict = {"collection": "or-library", "format": FORMAT, "source": source, "sense": sense,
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
    if values is not None:
        generator.update(values.labels)
        scaled = {key: to_cost(value) for key, value in (("published_bound", values.bound),
                                                         ("published_optimum", values.optimum),
                                                         ("published_best_known", values.best_known))
                  if value is not None}
        generator.update(scaled, published_status=values.status or "unstated")
        if published is None and values.optimum is None and values.best_known is not None:
            document["reference"] = [{"source": f"published best known ({sense}imisation) {values.best_known:g}, not "
                                                f"proven optimal ({values.status or 'no optimum stated'}), {source}",
                                      "model": "matrix", "best": to_cost(values.best_known)}]
        published = published if published is not None else values.optimum
    if published is not None:
        generator["published_optimum"] = published
        document["reference"] = [{"source": f"published optimum ({sense}imisation) {published:g}, {source}",
                                  "model": "matrix", "best": to_cost(published)}]
    return document


def convert_gap_file(path: str | Path, out: str | Path, sense: str,
                     optima: list[float] | None = None, values: Published | None = None) -> list[Path]:
    """Write one instance file per problem of ``path`` into ``out`` (``STEM-K.json``, K from 1;
    ``STEM.json`` for a file without OR-Library's leading count, which holds one problem).

    ``optima`` gives the published optimum of each problem in the file's sense; without it a stated
    optimum in the file is used. ``values`` are a one-problem file's published values. Each file
    written is read back by the instance loader, so a problem it would refuse (say, a job no agent
    can take within its capacity) fails here, naming the field.
    """
    from allocbench.instances.instance_file import InstanceError, load_instance
    path, folder = Path(path), Path(out)
    problems = read_gap_file(path)
    single = len(problems) == 1 and not problems[0].counted
    if values is not None and len(problems) != 1:
        raise OrlibError(f"--values: {path} holds {len(problems)} problems; published values name one-problem files")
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
        name = path.stem if single else f"{path.stem}-{k}"
        target = folder / f"{name}.json"
        source = path.name if single else f"{path.name} problem {k}"
        target.write_text(json.dumps(instance_document(problem, name, sense, source, published, values)) + "\n")
        try:
            load_instance(target)
        except InstanceError as exc:
            target.unlink()
            raise OrlibError(f"{path}: problem {k}: {str(exc).split(': ', 1)[1]}") from None
        written.append(target)
    return written


def _data_files(folder: Path) -> list[Path]:
    """The files of a folder and its subfolders that may hold problems (not hidden, not .md/.csv/.json)."""
    return sorted(p for p in folder.rglob("*") if p.is_file() and not any(part.startswith(".") for part in
                  p.relative_to(folder).parts) and p.suffix.lower() not in (".md", ".csv", ".json"))


def convert_gap_path(path: str | Path, out: str | Path, sense: str | None, optima: list[float] | None = None,
                     values: str | Path | None = None) -> tuple[list[Path], list[str]]:
    """Convert one file or every file of a folder: (the files written, one error line per file
    that could not be converted). A bad file does not stop the others.

    A file holding one problem is written as ``STEM.json``, one holding several as ``STEM-K.json``.
    ``values`` is a CSV of published values (:func:`read_values`) that may also give each file's
    sense; ``sense`` overrides it, and one of the two is needed.
    """
    path = Path(path)
    table = read_values(values) if values is not None else {}
    files = _data_files(path) if path.is_dir() else [path]
    if path.is_dir() and not files:
        raise OrlibError(f"{path}: the folder holds no data files")
    if optima is not None and len(files) > 1:
        raise OrlibError("--optima: gives the optima of one file; for a folder use --values")
    stems: dict[str, Path] = {}
    for file in files:
        if file.stem in stems:
            raise OrlibError(f"{file}: same name as {stems[file.stem]}; instance names must differ")
        stems[file.stem] = file
    written: list[Path] = []
    errors: list[str] = []
    for file in files:
        published, stated_sense = table.get(file.stem, (None, None))
        file_sense = sense or stated_sense
        try:
            if file_sense is None:
                raise OrlibError(f"{file}: sense: not given (--sense) and not in --values")
            if values is not None and published is None:
                raise OrlibError(f"{file}: --values: {Path(values).name} has no row for instance {file.stem!r}")
            written += convert_gap_file(file, out, file_sense, optima, published)
        except OrlibError as exc:
            errors.append(str(exc))
    return written, errors
