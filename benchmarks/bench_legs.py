"""Every leg of a routing instance (allocbench.leg_matrix): the square matrix over bases and tasks,
side by side with the rectangular UAV x task cost matrix of the same instance, on the
benchmarks/common.py scene. Issue 25 asks for all legs of 2,000 points with 50 zones within 10 s.

    python benchmarks/bench_legs.py [--uavs 100] [--tasks 1900] [--zones 50] [--rounds 3]

The kernels are compiled (and the matrix's threads started) by a small call before any timing.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import best_of_interleaved, scene  # noqa: E402

import allocbench  # noqa: E402


def write_scene(folder: Path, n_uavs: int, n_tasks: int, n_zones: int, seed: int) -> Path:
    uavs, tasks, centers, radii = scene(n_uavs, n_tasks, n_zones, seed)
    doc = {"name": f"legs-{n_uavs}-{n_tasks}-{n_zones}", "uavs": uavs.tolist(), "tasks": tasks.tolist(),
           "zones": [{"center": c.tolist(), "radius": float(r)} for c, r in zip(centers, radii)]}
    path = folder / f"{doc['name']}.json"
    path.write_text(json.dumps(doc))
    return path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--uavs", type=int, default=100)
    parser.add_argument("--tasks", type=int, default=1900)
    parser.add_argument("--zones", type=int, default=50)
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        small = allocbench.load_instance(write_scene(folder, 5, 20, 5, 1))
        allocbench.leg_matrix(small, "exact")  # compile the kernels before any timing
        instance = allocbench.load_instance(write_scene(folder, args.uavs, args.tasks, args.zones, 0))
        legs = allocbench.leg_matrix(instance, "exact")
        rect = allocbench.cost_matrix(instance, "exact")
        n = instance.n_uavs
        agree = float(np.max(np.abs(legs[:n, n:] - rect) / rect))
        seconds = best_of_interleaved([lambda: allocbench.leg_matrix(instance, "exact"),
                                       lambda: allocbench.cost_matrix(instance, "exact"),
                                       lambda: allocbench.leg_matrix(instance, "fast"),
                                       lambda: allocbench.leg_matrix(instance, "euclidean")], repeat=args.rounds)
    points = args.uavs + args.tasks
    print(f"{points} points ({args.uavs} bases, {args.tasks} tasks), {args.zones} zones; best of {args.rounds}, "
          f"interleaved; base -> task legs equal the cost matrix to {agree:.1e} relative")
    print("| matrix | entries | s | ratio to the cost matrix |")
    print("|---|---|---|---|")
    rows = [("legs, exact", points * points, seconds[0]), ("cost matrix, exact", args.uavs * args.tasks, seconds[1]),
            ("legs, fast", points * points, seconds[2]), ("legs, euclidean", points * points, seconds[3])]
    for name, entries, spent in rows:
        print(f"| {name} | {entries:,} | {spent:.3f} | {spent / seconds[1]:.2f} |")


if __name__ == "__main__":
    main()
