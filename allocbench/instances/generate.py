"""Seeded random instances in a layout (uniform, corridor, domain), written as instance files that record their
parameters."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from allocbench.core.family import DEFAULT_FAMILY, get_family, problem_names

SIDE = 1000.0           # the battlefield is [0, SIDE]^2
RADIUS_RANGE = (40.0, 140.0)
GENERATOR_VERSION = 1


def _zones(rng: np.random.Generator, count: int, x_range: tuple[float, float], side: float,
           radius: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
    centers = np.column_stack([rng.uniform(*x_range, count), rng.uniform(0.15 * side, 0.85 * side, count)])
    return centers, rng.uniform(*radius, count)


def _points_outside(rng: np.random.Generator, count: int, x_range: tuple[float, float], side: float,
                    centers: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """``count`` points uniform in x_range x [0, side], rejecting any inside (or on) a zone."""
    points = np.zeros((0, 2))
    for _ in range(1000):
        if len(points) >= count:
            break
        batch = np.column_stack([rng.uniform(*x_range, 2 * count), rng.uniform(0, side, 2 * count)])
        if len(radii):
            dist = np.hypot(batch[:, None, 0] - centers[None, :, 0], batch[:, None, 1] - centers[None, :, 1])
            batch = batch[(dist > radii * (1 + 1e-4)).all(axis=1)]
        points = np.concatenate([points, batch])
    else:
        raise ValueError("the zones leave almost no free space for UAVs and tasks: use a larger --field or a "
                         "smaller --radius")
    return points[:count]


def uniform_layout(rng: np.random.Generator, n_uavs: int, n_tasks: int, n_zones: int, side: float = SIDE,
                   radius: tuple[float, float] = RADIUS_RANGE):
    """UAVs, tasks and zone centres all uniform over the square."""
    centers, radii = _zones(rng, n_zones, (0.15 * side, 0.85 * side), side, radius)
    return (_points_outside(rng, n_uavs, (0, side), side, centers, radii),
            _points_outside(rng, n_tasks, (0, side), side, centers, radii), centers, radii)


def corridor_layout(rng: np.random.Generator, n_uavs: int, n_tasks: int, n_zones: int, side: float = SIDE,
                    radius: tuple[float, float] = RADIUS_RANGE):
    """The paper's layout: UAVs on the left fifth, tasks on the right fifth, zones in between."""
    centers, radii = _zones(rng, n_zones, (0.3 * side, 0.7 * side), side, radius)
    return (_points_outside(rng, n_uavs, (0, 0.2 * side), side, centers, radii),
            _points_outside(rng, n_tasks, (0.8 * side, side), side, centers, radii), centers, radii)


def domain_layout(rng: np.random.Generator, n_uavs: int, n_tasks: int, n_zones: int, side: float = SIDE,
                  radius: tuple[float, float] = RADIUS_RANGE):
    """The domain benchmark's layout (Xiao et al. 2020, *A Benchmark for Multi-UAV Task Assignment of an
    Extended Team Orienteering Problem*, arXiv:2009.00363): every UAV at one depot in the centre of the
    field, tasks uniform over it; zones (the benchmark has none) anywhere but on the depot."""
    depot = np.array([[side / 2, side / 2]])
    for _ in range(1000):
        centers, radii = _zones(rng, n_zones, (0.15 * side, 0.85 * side), side, radius)
        if (np.hypot(centers[:, 0] - depot[0, 0], centers[:, 1] - depot[0, 1]) > radii * (1 + 1e-4)).all():
            break
    else:
        raise ValueError("--zones: could not place the zones off the depot: use fewer or smaller zones")
    return (np.repeat(depot, n_uavs, axis=0), _points_outside(rng, n_tasks, (0, side), side, centers, radii),
            centers, radii)


LAYOUTS: dict[str, Callable[..., Any]] = {"uniform": uniform_layout, "corridor": corridor_layout,
                                          "domain": domain_layout}


TIGHTNESS = 0.8  # gap ranges: this share of a UAV's mean round trip load, as in Martello-Toth's type C


def generate_instance(layout: str, n_uavs: int, n_tasks: int, n_zones: int, seed: int, index: int,
                      side: float = SIDE, radius: tuple[float, float] = RADIUS_RANGE, problem: str = DEFAULT_FAMILY,
                      tightness: float = TIGHTNESS, objective: str = "total") -> dict[str, Any]:
    """One instance document; instance ``index`` of a layout and seed is independent of how many are drawn.

    ``side`` is the field's edge (the field is [0, side]^2) and ``radius`` the (low, high) range the
    zone radii are drawn from uniformly; both are recorded in the document when not the defaults.
    ``problem`` is the family written (lap, gap, bottleneck, or a registered one); a family with
    fields of its own adds them (for gap see :func:`allocbench.families.gap_generate.gap_ranges`;
    routing writes its ``objective``).
    """
    if problem not in problem_names():
        raise ValueError(f"--problem: unknown problem {problem!r} (expected one of {', '.join(problem_names())})")
    spec = get_family(problem)
    options: dict[str, Any] = {"tightness": tightness, "objective": objective}
    if spec.generate is not None:
        spec.generate.check(options)
    from allocbench.instances.cost_matrix import cost_matrix
    from allocbench.instances.instance_file import parse_instance
    if layout not in LAYOUTS:
        raise ValueError(f"--layout: unknown layout {layout!r} (expected one of {', '.join(LAYOUTS)})")
    for name, value in (("--n-uavs", n_uavs), ("--n-tasks", n_tasks)):
        if value < 1:
            raise ValueError(f"{name}: must be at least 1, got {value}")
    if n_zones < 0:
        raise ValueError(f"--zones: must be >= 0, got {n_zones}")
    from allocbench.instances.sizes import check_instance_size
    check_instance_size("--n-uavs/--n-tasks", n_uavs, n_tasks, n_zones, legs=problem == "routing")
    side, low, high = float(side), float(radius[0]), float(radius[1])
    if not (np.isfinite(side) and side > 0):
        raise ValueError(f"--field: must be a positive number, got {side:g}")
    if not (np.isfinite(low) and np.isfinite(high) and 0 < low <= high):
        raise ValueError(f"--radius: need 0 < LOW <= HIGH, got {low:g} {high:g}")
    if high >= 0.35 * side:
        raise ValueError(f"--radius: {high:g} is too large for a field of {side:g} (at most 0.35 x the field)")
    custom = side != SIDE or (low, high) != RADIUS_RANGE
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(index,)))
    name = f"{layout}-u{n_uavs}-t{n_tasks}-z{n_zones}-s{seed}-{index:03d}"
    if custom:
        name = f"{layout}-u{n_uavs}-t{n_tasks}-z{n_zones}-f{side:g}-r{low:g}-{high:g}-s{seed}-{index:03d}"
    if problem != DEFAULT_FAMILY:
        name = f"{problem}-{name}"
    for attempt in range(100):
        uavs, tasks, centers, radii = LAYOUTS[layout](rng, n_uavs, n_tasks, n_zones, side, (low, high))
        doc = {"name": name,
               "description": f"{layout} layout: {n_uavs} UAVs, {n_tasks} tasks, {n_zones} zones (seed {seed}, "
                              f"index {index})",
               "uavs": np.round(uavs, 3).tolist(), "tasks": np.round(tasks, 3).tolist(),
               "zones": [{"center": np.round(c, 3).tolist(), "radius": round(float(r), 3)}
                         for c, r in zip(centers, radii)],
               "generator": {"layout": layout, "n_uavs": n_uavs, "n_tasks": n_tasks, "zones": n_zones,
                             "seed": seed, "index": index, "version": GENERATOR_VERSION, "attempt": attempt}}
        if custom:
            doc["generator"].update(field=side, radius=[low, high])
            doc["description"] += f"; field {side:g} x {side:g}, radii {low:g} to {high:g}"
        if problem != DEFAULT_FAMILY:
            doc["problem"] = doc["generator"]["problem"] = problem
            doc["description"] = f"{problem}: " + doc["description"]
        instance = parse_instance({k: v for k, v in doc.items() if k != "problem"}, name)
        if not any(spec.unreachable(instance, m, cost_matrix(instance, m)) for m in ("exact",)):
            if spec.generate is not None:
                spec.generate.fields(doc, instance, rng, side, options)
                parse_instance(doc, name)
            return doc
    raise ValueError(f"could not place {n_zones} zones leaving every task reachable after 100 attempts")


def write_layout(layout: str, n_uavs: int, n_tasks: int, n_zones: int, seed: int, count: int,
                 out: str | Path, side: float = SIDE, radius: tuple[float, float] = RADIUS_RANGE,
                 problem: str = DEFAULT_FAMILY, tightness: float = TIGHTNESS, objective: str = "total") -> list[Path]:
    """Write ``count`` instance files into ``out``; the same arguments write the same files."""
    if count < 1:
        raise ValueError(f"--count: must be at least 1, got {count}")
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for index in range(count):
        doc = generate_instance(layout, n_uavs, n_tasks, n_zones, seed, index, side, radius, problem, tightness,
                                objective)
        path = folder / f"{doc['name']}.json"
        path.write_text(json.dumps(doc, indent=1) + "\n")
        paths.append(path)
    return paths
