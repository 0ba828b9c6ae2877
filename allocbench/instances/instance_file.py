"""Instance files: load a JSON instance, validate it field by field, and hold it frozen."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from allocbench.core.family import DEFAULT_FAMILY, family_names, get_family, problem_names

GEOMETRIC_MODELS = ("euclidean", "fast", "exact")
MATRIX_MODEL = "matrix"
ALL_MODELS = GEOMETRIC_MODELS + (MATRIX_MODEL,)

# A point closer to a zone's centre than radius * (1 - INSIDE_RTOL) is strictly inside it.
INSIDE_RTOL = 1e-9
# Coordinates and radii beyond this magnitude would overflow squared distances in float64.
MAX_COORDINATE = 1e100
# Matrix-only costs beyond this magnitude could overflow a float64 total.
MAX_COST = 1e290

_TOP_KEYS = {"name", "description", "uavs", "tasks", "zones", "models", "reference", "costs",
             "generator", "clearance", "problem"}  # and every registered family's own keys
_FAMILY_FIELDS = ("ranges", "services", "weights", "capacities")  # gap's, kept as Instance fields
_ZONE_KEYS = {"center", "radius"}
_REFERENCE_KEYS = {"source", "model", "best", "mean", "median", "worst", "variance", "runs",
                   "values", "solution", "decimals"}
_REFERENCE_NUMBERS = ("best", "mean", "median", "worst", "variance")


class InstanceError(ValueError):
    """A bad instance file; the message reads ``FILE: FIELD[index]: problem``."""


@dataclass(frozen=True)
class Reference:
    """Figures reported elsewhere (a paper) for one model of an instance."""

    source: str
    model: str
    best: float | None = None
    mean: float | None = None
    median: float | None = None
    worst: float | None = None
    variance: float | None = None
    runs: int | None = None
    values: tuple[float, ...] | None = None
    solution: tuple[int | None, ...] | None = None  # 1-based task of UAV 1, UAV 2, ... (None: idle)
    decimals: int | None = None  # decimals the figures were printed with (else read from the numbers)


@dataclass(frozen=True)
class Instance:
    """One task-allocation instance: UAVs, tasks and circular no-fly zones, or a bare cost matrix."""

    name: str
    path: str
    description: str
    uavs: NDArray[np.float64]          # (n_uavs, 2)
    tasks: NDArray[np.float64]         # (n_tasks, 2)
    zone_centers: NDArray[np.float64]  # (n_zones, 2)
    zone_radii: NDArray[np.float64]    # (n_zones,)
    models: tuple[str, ...]
    reference: tuple[Reference, ...] = ()
    costs: NDArray[np.float64] | None = None  # matrix-only instance; inf = forbidden pair
    generator: dict[str, Any] = field(default_factory=dict)
    clearance: float = 0.0  # safety margin added to every zone's radius by every model
    problem: str = DEFAULT_FAMILY  # the family: a registered name (lap, gap, bottleneck, or a user's)
    ranges: NDArray[np.float64] | None = None      # gap, coordinates: each UAV's flight range
    services: NDArray[np.float64] | None = None    # gap, coordinates: range a task uses on site
    weights: NDArray[np.float64] | None = None     # gap, matrix-only: range task j uses on UAV i
    capacities: NDArray[np.float64] | None = None  # gap, matrix-only: each UAV's capacity
    extra: dict[str, Any] = field(default_factory=dict)  # a user family's own fields, as its parser gave them

    @property
    def n_uavs(self) -> int:
        return int(self.costs.shape[0]) if self.costs is not None else len(self.uavs)

    @property
    def n_tasks(self) -> int:
        return int(self.costs.shape[1]) if self.costs is not None else len(self.tasks)

    @property
    def n_zones(self) -> int:
        return len(self.zone_radii)

    @property
    def is_matrix(self) -> bool:
        return self.costs is not None

    @property
    def layout(self) -> str | None:
        """Where the points came from: a generated instance's layout (uniform, corridor), a converted
        one's collection (or-library); ``family`` is what files written before 0.2 called it."""
        for key in ("layout", "collection", "family"):
            if key in self.generator:
                return str(self.generator[key])
        return None

    @property
    def paper_references(self) -> tuple[Reference, ...]:
        """The figures the paper's-experiments analysis reads (the paper's own family, lap). A gap
        or bottleneck reference is a published optimum, shown in its family's section of the report."""
        return self.reference if get_family(self.problem).paper else ()


def _shown(value: Any, limit: int = 60) -> str:
    """A short JSON rendering of a bad value for a one-line message."""
    try:
        text = json.dumps(value)
    except (ValueError, RecursionError):
        text = type(value).__name__
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _reject_constant(token: str) -> float:
    raise ValueError(f"{token} is not a finite number")


def _frozen(array: NDArray[np.float64]) -> NDArray[np.float64]:
    array.setflags(write=False)
    return array


class _Checker:
    """Collects the file name so every message names file, field and problem."""

    def __init__(self, path: str) -> None:
        self.path = path

    def fail(self, where: str, problem: str) -> InstanceError:
        return InstanceError(f"{self.path}: {where}: {problem}" if where else f"{self.path}: {problem}")

    def number(self, value: Any, where: str, limit: float | None = None) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(where, f"expected a number, got {_shown(value)}")
        try:
            number = float(value)
        except OverflowError:
            raise self.fail(where, "number too large for a float64") from None
        if not math.isfinite(number):
            raise self.fail(where, "not a finite number")
        if limit is not None and abs(number) > limit:
            raise self.fail(where, f"{number:.3g} is outside the supported range +-{limit:.0e}")
        return number

    def points(self, value: Any, where: str) -> NDArray[np.float64]:
        if not isinstance(value, list):
            raise self.fail(where, "expected a list of [x, y] points")
        if not value:
            raise self.fail(where, "must not be empty")
        out = np.empty((len(value), 2))
        for i, point in enumerate(value):
            out[i] = self.point(point, f"{where}[{i}]")
        return out

    def point(self, value: Any, where: str) -> tuple[float, float]:
        if not isinstance(value, list) or len(value) != 2:
            raise self.fail(where, f"expected [x, y], got {_shown(value)}")
        return (self.number(value[0], where, MAX_COORDINATE), self.number(value[1], where, MAX_COORDINATE))

    def text(self, value: Any, where: str, required: bool = False) -> str:
        """A string that can be written anywhere: UTF-8 encodable, no control characters."""
        if not isinstance(value, str) or (required and not value.strip()):
            raise self.fail(where, "expected a non-empty string" if required else "expected a string")
        for k, char in enumerate(value):
            if 0xD800 <= ord(char) <= 0xDFFF:
                raise self.fail(where, f"character {k} is an unpaired surrogate (\\u{ord(char):04x}), not text")
            if ord(char) < 0x20 and char not in "\t\n" or ord(char) == 0x7F:
                raise self.fail(where, f"character {k} is a control character (\\x{ord(char):02x})")
        return value

    def keys(self, obj: Any, allowed: set[str], where: str) -> None:
        if not isinstance(obj, dict):
            raise self.fail(where, "expected a JSON object")
        unknown = sorted(set(obj) - allowed)
        if unknown:
            raise self.fail(f"{where}.{unknown[0]}" if where else unknown[0],
                            f"unknown key (allowed: {', '.join(sorted(allowed))})")


def load_instance(path: str | Path) -> Instance:
    """Load and validate one instance file.

    Raises
    ------
    InstanceError
        With a message ``FILE: FIELD[index]: problem`` for any invalid content.
    """
    path = Path(path)
    shown = str(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise InstanceError(f"{shown}: cannot read file: {exc.strerror or exc}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InstanceError(f"{shown}: not UTF-8 text (byte {exc.start} is 0x{raw[exc.start]:02x})") from None
    try:
        data = json.loads(text, parse_constant=_reject_constant)
    except json.JSONDecodeError as exc:
        raise InstanceError(f"{shown}: invalid JSON at line {exc.lineno} column {exc.colno}: {exc.msg}") from None
    except RecursionError:
        raise InstanceError(f"{shown}: invalid JSON: nested too deeply") from None
    except ValueError as exc:
        raise InstanceError(f"{shown}: invalid JSON: {exc}") from None
    try:
        return parse_instance(data, shown, default_name=path.stem)
    except RecursionError:
        raise InstanceError(f"{shown}: a value is nested too deeply") from None


def parse_instance(data: Any, path: str = "<instance>", default_name: str = "instance") -> Instance:
    """Validate an already-parsed JSON document as an instance (see :func:`load_instance`)."""
    check = _Checker(path)
    families = [get_family(name) for name in family_names()]
    check.keys(data, _TOP_KEYS.union(*(f.instance_keys for f in families)), "")
    name = check.text(data.get("name", default_name), "name", required=True)
    description = check.text(data.get("description", ""), "description")
    generator = data.get("generator", {})
    if not isinstance(generator, dict):
        raise check.fail("generator", "expected a JSON object")
    clearance = check.number(data.get("clearance", 0), "clearance", MAX_COORDINATE)
    if clearance < 0:
        raise check.fail("clearance", f"must be >= 0, got {data['clearance']}")
    if clearance and "costs" in data:
        raise check.fail("clearance", "has no meaning for a matrix-only instance (costs)")
    problem = data.get("problem", DEFAULT_FAMILY)
    if not isinstance(problem, str) or problem not in problem_names():
        also = next((f" (write problem {f.objective_of!r} with its objective)" for f in families
                     if f.name == problem and f.objective_of), "")
        raise check.fail("problem", f"unknown problem {_shown(problem)} (expected one of "
                                    f"{', '.join(problem_names())}){also}")
    family = get_family(problem)
    matrix_only = "costs" in data
    for owner in families:
        for key, needs in owner.instance_keys.items():
            own = family.instance_keys.get(key)  # a key two families share (services) is either's
            if key in data and (own is None or (own == "matrix-only") != matrix_only):
                if own is not None:
                    owner, needs = family, own
                raise check.fail(key, f"belongs only to a {needs} {owner.name} instance (problem \"{owner.name}\" "
                                      f"with {'costs' if needs == 'matrix-only' else 'uavs and tasks'})")

    if "costs" in data:
        for key in ("uavs", "tasks", "zones"):
            if key in data:
                raise check.fail(key, "not allowed together with costs (a matrix-only instance)")
        costs = _parse_costs(check, data["costs"])
        uavs = np.zeros((0, 2))
        tasks = np.zeros((0, 2))
        centers, radii = np.zeros((0, 2)), np.zeros(0)
        allowed_models: tuple[str, ...] = (MATRIX_MODEL,)
    else:
        for key in ("uavs", "tasks"):
            if key not in data:
                raise check.fail(key, "missing required key")
        costs = None
        uavs = check.points(data["uavs"], "uavs")
        tasks = check.points(data["tasks"], "tasks")
        centers, radii = _parse_zones(check, data.get("zones", []))
        _check_outside(check, uavs, "uavs", centers, radii, clearance)
        _check_outside(check, tasks, "tasks", centers, radii, clearance)
        _check_not_at_contact(check, uavs, "uavs", centers, radii + clearance)
        _check_not_at_contact(check, tasks, "tasks", centers, radii + clearance)
        allowed_models = GEOMETRIC_MODELS

    own_fields = family.parse_instance(check, data, costs, uavs, tasks) if family.parse_instance else {}
    models = _parse_models(check, data.get("models"), allowed_models)
    reference = tuple(_parse_reference(check, entry, f"reference[{i}]", len(uavs) if costs is None
                                       else costs.shape[0], len(tasks) if costs is None else costs.shape[1])
                      for i, entry in enumerate(_as_list(check, data.get("reference", []), "reference")))
    for i, ref in enumerate(reference):
        if ref.solution is not None and family.per_task:
            raise check.fail(f"reference[{i}].solution", "a reported solution is read as one task per UAV; it is "
                                                        f"not supported for a {problem} instance")
        if ref.model not in allowed_models:
            raise check.fail(f"reference[{i}].model",
                             f"unknown model {ref.model!r} for this instance (expected one of "
                             f"{', '.join(allowed_models)})")
    return Instance(name=name, path=path, description=description, uavs=_frozen(uavs),
                    tasks=_frozen(tasks), zone_centers=_frozen(centers), zone_radii=_frozen(radii),
                    models=models, reference=reference,
                    costs=None if costs is None else _frozen(costs), generator=generator, clearance=clearance,
                    problem=problem, **{key: _frozen(value) for key, value in own_fields.items()
                                        if key in _FAMILY_FIELDS and value is not None},
                    extra={key: value for key, value in own_fields.items() if key not in _FAMILY_FIELDS})


def _numbers(check: _Checker, value: Any, where: str, count: int, what: str, low: float,
             strict: bool) -> NDArray[np.float64]:
    """A list of ``count`` finite numbers, each > low (``strict``) or >= low."""
    items = _as_list(check, value, where)
    if len(items) != count:
        raise check.fail(where, f"has {len(items)} entries, expected one per {what} ({count})")
    out = np.array([check.number(x, f"{where}[{i}]", MAX_COST) for i, x in enumerate(items)], dtype=float)
    bad = out <= low if strict else out < low
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise check.fail(f"{where}[{i}]", f"must be {'>' if strict else '>='} {low:g}, got {items[i]}")
    return out


def _as_list(check: _Checker, value: Any, where: str) -> list[Any]:
    if not isinstance(value, list):
        raise check.fail(where, "expected a list")
    return value


def _parse_costs(check: _Checker, value: Any) -> NDArray[np.float64]:
    rows = _as_list(check, value, "costs")
    if not rows:
        raise check.fail("costs", "must not be empty")
    width = None
    out = []
    for i, row in enumerate(rows):
        if not isinstance(row, list) or not row:
            raise check.fail(f"costs[{i}]", "expected a non-empty list of numbers (null = forbidden pair)")
        if width is None:
            width = len(row)
        elif len(row) != width:
            raise check.fail(f"costs[{i}]", f"has {len(row)} entries, expected {width} like costs[0]")
        out.append([math.inf if entry is None else check.number(entry, f"costs[{i}][{j}]", MAX_COST)
                    for j, entry in enumerate(row)])
    costs = np.array(out, dtype=float)
    n_uavs, n_tasks = costs.shape
    finite = np.isfinite(costs)
    if n_uavs >= n_tasks:
        for j in np.flatnonzero(~finite.any(axis=0)):
            raise check.fail(f"costs[*][{j}]", f"task {j} cannot be reached by any UAV (all entries null)")
    else:
        for i in np.flatnonzero(~finite.any(axis=1)):
            raise check.fail(f"costs[{i}]", f"UAV {i} can reach no task (all entries null)")
    return costs


def _parse_zones(check: _Checker, value: Any) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    zones = _as_list(check, value, "zones")
    centers = np.empty((len(zones), 2))
    radii = np.empty(len(zones))
    for k, zone in enumerate(zones):
        where = f"zones[{k}]"
        check.keys(zone, _ZONE_KEYS, where)
        for key in ("center", "radius"):
            if key not in zone:
                raise check.fail(f"{where}.{key}", "missing required key")
        centers[k] = check.point(zone["center"], f"{where}.center")
        radii[k] = check.number(zone["radius"], f"{where}.radius", MAX_COORDINATE)
        if radii[k] <= 0:
            raise check.fail(f"{where}.radius", f"must be > 0, got {zone['radius']}")
    return centers, radii


def _check_outside(check: _Checker, points: NDArray[np.float64], where: str,
                   centers: NDArray[np.float64], radii: NDArray[np.float64], clearance: float = 0.0) -> None:
    problem = point_inside(points, centers, radii, clearance)
    if problem:
        raise check.fail(f"{where}[{problem[0]}]", problem[1])


def _check_not_at_contact(check: _Checker, points: NDArray[np.float64], where: str,
                          centers: NDArray[np.float64], radii: NDArray[np.float64]) -> None:
    """Touching zones count as joined (no path passes between them), so their contact point is a
    pinch of one obstacle, not a place to fly from or to: reject a point there."""
    from allocbench.geometry.segments import JOIN_RTOL
    if len(radii) < 2:
        return
    a, b = np.triu_indices(len(radii), 1)
    offset = centers[b] - centers[a]
    dist, total = np.hypot(offset[:, 0], offset[:, 1]), radii[a] + radii[b]
    touching = (dist > 0) & (np.abs(dist - total) <= JOIN_RTOL * total)
    for a_k, b_k, off, d, t in zip(a[touching], b[touching], offset[touching], dist[touching], total[touching]):
        contact = centers[a_k] + off * (radii[a_k] / d)
        near = np.hypot(*(points - contact).T) <= 1e-9 * t
        if near.any():
            i = int(np.flatnonzero(near)[0])
            raise check.fail(f"{where}[{i}]", f"point {points[i].tolist()} is the contact point of touching "
                                             f"zones[{a_k}] and zones[{b_k}], which count as joined: no path "
                                             "leaves or reaches it between them")


def point_inside(points: NDArray[np.float64], centers: NDArray[np.float64], radii: NDArray[np.float64],
                 clearance: float = 0.0) -> tuple[int, str] | None:
    """(index, why) of the first point strictly inside a zone grown by ``clearance``, or None."""
    if len(radii) == 0:
        return None
    grown = radii + clearance
    dist = np.hypot(points[:, None, 0] - centers[None, :, 0], points[:, None, 1] - centers[None, :, 1])
    inside = dist < grown * (1 - INSIDE_RTOL)
    if not inside.any():
        return None
    i, k = np.argwhere(inside)[0]
    within = f" or within its clearance {clearance:g}" if clearance and dist[i,
                                                                             k] >= radii[k] * (1 - INSIDE_RTOL) else ""
    return int(i), (f"point {points[i].tolist()} lies strictly inside zones[{k}]{within} (centre "
                    f"{centers[k].tolist()}, radius {radii[k]:g})")


def _parse_models(check: _Checker, value: Any, allowed: tuple[str, ...]) -> tuple[str, ...]:
    if value is None:
        return allowed
    models = _as_list(check, value, "models")
    if not models:
        raise check.fail("models", "must not be empty")
    for i, model in enumerate(models):
        if model not in allowed:
            raise check.fail(f"models[{i}]", f"unknown model {model!r} for this instance "
                                             f"(expected one of {', '.join(allowed)})")
        if model in models[:i]:
            raise check.fail(f"models[{i}]", f"duplicate model {model!r}")
    return tuple(models)


def _parse_reference(check: _Checker, entry: Any, where: str, n_uavs: int, n_tasks: int) -> Reference:
    check.keys(entry, _REFERENCE_KEYS, where)
    for key in ("source", "model"):
        if key not in entry:
            raise check.fail(f"{where}.{key}", "missing required key")
        check.text(entry[key], f"{where}.{key}")
    numbers = {key: check.number(entry[key], f"{where}.{key}") for key in _REFERENCE_NUMBERS if key in entry}
    runs = entry.get("runs")
    if runs is not None and (isinstance(runs, bool) or not isinstance(runs, int) or runs < 1):
        raise check.fail(f"{where}.runs", "expected a positive integer")
    decimals = entry.get("decimals")
    if decimals is not None and (isinstance(decimals, bool) or not isinstance(decimals,
                                                                              int) or not 0 <= decimals <= 15):
        raise check.fail(f"{where}.decimals", "expected a whole number of decimals from 0 to 15")
    values = None
    if "values" in entry:
        values = tuple(check.number(x, f"{where}.values[{i}]")
                       for i, x in enumerate(_as_list(check, entry["values"], f"{where}.values")))
    solution = None
    if "solution" in entry:
        raw = _as_list(check, entry["solution"], f"{where}.solution")
        if len(raw) != n_uavs:
            raise check.fail(f"{where}.solution", f"has {len(raw)} entries, expected one per UAV ({n_uavs})")
        for i, task in enumerate(raw):
            if task is None and n_uavs > n_tasks:
                continue  # a UAV left without a task
            if isinstance(task, bool) or not isinstance(task, int) or not 1 <= task <= n_tasks:
                raise check.fail(f"{where}.solution[{i}]", f"expected a 1-based task number in 1..{n_tasks}")
            if task in raw[:i]:
                raise check.fail(f"{where}.solution[{i}]", f"task {task} is assigned twice")
        if sum(task is not None for task in raw) != min(n_uavs, n_tasks):
            raise check.fail(f"{where}.solution", f"serves {sum(t is not None for t in raw)} pairs, "
                                                 f"expected {min(n_uavs, n_tasks)}")
        solution = tuple(raw)
    return Reference(source=entry["source"], model=entry["model"], runs=runs, values=values,
                     solution=solution, decimals=decimals, **numbers)
