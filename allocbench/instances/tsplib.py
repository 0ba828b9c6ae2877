"""TSPLIB coordinate files (EUC_2D, NODE_COORD_SECTION) as routing instances: mTSPLib's min-max
multiple TSP puts every salesman at node 1 and flies the other nodes, with unrounded Euclidean
distances (Necula et al., 2015)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

SUPPORTED_EDGE_TYPES = ("EUC_2D",)
MAX_COORDINATE = 1e12  # beyond it, squared distances lose every digit a tour length needs
# mTSPLib's published min-max optima (Necula et al., 2015), by (TSPLIB name, salesmen)
PUBLISHED_MIN_MAX = {("eil51", 2): 222.73, ("eil76", 2): 280.85}


def _check_type(path: Path, header: dict[str, str]) -> None:
    """Only symmetric TSP files are read: any other TSPLIB TYPE (ATSP, CVRPLIB's CVRP, ...) is one line."""
    problem = header.get("TYPE", "TSP").split()[0].upper() if header.get("TYPE", "").strip() else "TSP"
    if problem != "TSP":
        kinds = {"ATSP": "an asymmetric TSP", "CVRP": "a CVRPLIB capacitated VRP", "HCP": "a Hamiltonian cycle problem",
                 "SOP": "a sequential ordering problem", "TOUR": "a tour file"}
        kind_of = kinds.get(problem, f"type {problem}")
        raise ValueError(f"{path}: TYPE: {header['TYPE']} is {kind_of}, which convert-tsplib does not read (only "
                         "symmetric TSP files with EUC_2D coordinates)")


def read_tsplib(path: str | Path) -> tuple[str, list[tuple[float, float]]]:
    """(name, coordinates in node order) of a TSPLIB file; ValueError ``FILE: KEY: problem``."""
    path = Path(path)
    try:
        lines = path.read_text(encoding="utf-8-sig").splitlines()  # a byte-order mark and a UTF-8 NAME are fine
    except (OSError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path}: cannot read it as a TSPLIB file ({exc.__class__.__name__})") from None
    header: dict[str, str] = {}
    coords: dict[int, tuple[float, float]] = {}
    in_coords = False
    for number, raw in enumerate(lines, start=1):
        line = raw.strip()
        if not line:
            continue
        if line == "EOF":
            break
        if line == "NODE_COORD_SECTION":
            _check_type(path, header)  # before the coordinates: a CVRPLIB file says so here, not at its demands
            in_coords = True
            continue
        if not in_coords:
            key, colon, value = line.partition(":")
            if not colon:
                raise ValueError(f"{path}: line {number}: expected 'KEY : VALUE' or NODE_COORD_SECTION, got {line!r}")
            header[key.strip().upper()] = value.strip()
            continue
        parts = line.split()
        try:
            if len(parts) != 3:
                raise ValueError
            node, x, y = int(parts[0]), float(parts[1]), float(parts[2])
        except (IndexError, ValueError):
            raise ValueError(f"{path}: line {number}: expected 'node x y' (EUC_2D: two coordinates), "
                             f"got {line!r}") from None
        if not (math.isfinite(x) and math.isfinite(y)) or max(abs(x), abs(y)) > MAX_COORDINATE:
            raise ValueError(f"{path}: line {number}: node {node}: coordinates must be finite numbers of at most "
                             f"{MAX_COORDINATE:g} in size, got {parts[1]} {parts[2]}")
        if node in coords:
            raise ValueError(f"{path}: line {number}: node {node} is given twice")
        coords[node] = (x, y)
    _check_type(path, header)
    kind = header.get("EDGE_WEIGHT_TYPE", "")
    if kind not in SUPPORTED_EDGE_TYPES:
        raise ValueError(f"{path}: EDGE_WEIGHT_TYPE: {kind or 'missing'}; only {', '.join(SUPPORTED_EDGE_TYPES)} "
                         "coordinates are read")
    if "DIMENSION" in header and header["DIMENSION"] != str(len(coords)):
        raise ValueError(f"{path}: DIMENSION: says {header['DIMENSION']}, the file has {len(coords)} nodes")
    if sorted(coords) != list(range(1, len(coords) + 1)):
        raise ValueError(f"{path}: NODE_COORD_SECTION: nodes must be numbered 1..{len(coords)}")
    return header.get("NAME", path.stem), [coords[k] for k in range(1, len(coords) + 1)]


def min_max_mtsp(path: str | Path, salesmen: int, depot: int = 1) -> dict[str, Any]:
    """The routing instance document of mTSPLib's min-max case: ``salesmen`` UAVs at node ``depot``,
    every other node a task, closed tours, objective makespan, no zones."""
    name, coords = read_tsplib(path)
    if salesmen < 1:
        raise ValueError(f"salesmen: must be >= 1, got {salesmen}")
    if not 1 <= depot <= len(coords):
        raise ValueError(f"depot: node {depot} does not exist (1..{len(coords)})")
    if len(coords) < 2:
        raise ValueError(f"{path}: NODE_COORD_SECTION: {len(coords)} node; a tour needs the depot and at least one "
                         "other node")
    if salesmen > len(coords) - 1:
        raise ValueError(f"salesmen: {salesmen} salesmen for {len(coords) - 1} cities; at most one per city")
    from allocbench.instances.sizes import check_instance_size
    check_instance_size("--salesmen", salesmen, len(coords) - 1, legs=True)
    base = list(coords[depot - 1])
    tasks = [list(c) for k, c in enumerate(coords, start=1) if k != depot]
    return {"name": f"{name}-m{salesmen}", "problem": "routing", "objective": "makespan", "open": False,
            "uavs": [base] * salesmen, "tasks": tasks, "models": ["euclidean"],
            "description": f"mTSPLib min-max {name} with {salesmen} salesmen at node {depot} (TSPLIB coordinates, "
                           "unrounded Euclidean distances)",
            "generator": {"collection": "mtsplib", "source": name, "salesmen": salesmen, "depot": depot,
                          **({"published_optimum": PUBLISHED_MIN_MAX[(name, salesmen)]}
                             if depot == 1 and (name, salesmen) in PUBLISHED_MIN_MAX else {})}}


def write_min_max_mtsp(path: str | Path, salesmen: int, folder: str | Path, depot: int = 1) -> Path:
    """Write :func:`min_max_mtsp`'s document as ``NAME-mK.json`` into ``folder``; returns its path."""
    import json

    from allocbench.instances.instance_file import InstanceError, parse_instance
    doc = min_max_mtsp(path, salesmen, depot)
    try:  # what is written is what `run` loads: the same loader checks it first
        parse_instance(json.loads(json.dumps(doc)), str(path))
    except InstanceError as exc:
        raise ValueError(f"{path}: the instance it would write is refused by the loader: "
                         f"{str(exc).split(': ', 1)[-1]}") from None
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    target = out / f"{doc['name']}.json"
    target.write_text(json.dumps(doc, indent=1) + "\n")
    return target
