"""Exact distance matrix: our vectorised tangent graph vs a per-pair implementation vs
extremitypathfinder on circumscribed 64-gons, side by side in one run.

    python benchmarks/bench_exact_matrix.py
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import best_of, scene  # noqa: E402

from allocbench.geometry.shortest_paths import ZoneGraph, exact_matrix  # noqa: E402


def per_pair(uavs, tasks, centers, radii, pairs):
    """Straightforward: for each pair, attach both points to the tangent graph and run Dijkstra."""
    graph = ZoneGraph(centers, radii)
    total = 0.0
    for i, j in pairs:
        pieces = graph.path(uavs[i], tasks[j])
        total += math.inf if pieces is None else sum(p.length for p in pieces)
    return total


def polygon_reference(uavs, tasks, centers, radii, pairs, sides=64):
    from extremitypathfinder import PolygonEnvironment
    env = PolygonEnvironment()
    lo, hi = min(uavs.min(), tasks.min(), (centers - radii[:, None]).min()) - 100, \
        max(uavs.max(), tasks.max(), (centers + radii[:, None]).max()) + 100
    boundary = [(lo, lo), (hi, lo), (hi, hi), (lo, hi)]
    angles = np.linspace(0, 2 * math.pi, sides, endpoint=False)[::-1]  # holes clockwise
    holes = [[(c[0] + r / math.cos(math.pi / sides) * math.cos(a), c[1] + r / math.cos(math.pi / sides) * math.sin(a))
              for a in angles] for c, r in zip(centers, radii)]
    env.store(boundary, holes, validate=False)
    env.prepare()
    out = []
    for i, j in pairs:
        _, length = env.find_shortest_path(tuple(uavs[i]), tuple(tasks[j]))
        out.append(math.inf if length is None else length)
    return np.array(out)


def whole_process(n, k):
    uavs, tasks, centers, radii = scene(n, n, k, seed=n + k)
    doc = {"name": f"bench-{n}-{k}", "uavs": uavs.tolist(), "tasks": tasks.tolist(),
           "zones": [{"center": c.tolist(), "radius": float(r)} for c, r in zip(centers, radii)]}
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "bench.json"
        path.write_text(json.dumps(doc))
        def call():
            subprocess.run([sys.executable, "-m", "allocbench.cli", "matrix", str(path), "--model", "exact"],
                           check=True, stdout=subprocess.DEVNULL)
        return best_of(call, 3)


def main() -> None:
    warnings.simplefilter("ignore", UserWarning)  # extremitypathfinder warns on re-prepare
    print("exact matrix, vectorised (best of 3):")
    for n, k in [(200, 15), (500, 30), (1000, 50)]:
        uavs, tasks, centers, radii = scene(n, n, k, seed=n + k)
        nodes = ZoneGraph(centers, radii).n_nodes
        seconds = best_of(lambda: exact_matrix(uavs, tasks, centers, radii))
        print(f"  {n:>4} x {n:<4} {k:>2} zones  {seconds:7.3f} s   ({nodes} graph nodes)")
    print(f"  whole `allocbench matrix --model exact` process, 200 x 200, 15 zones: {whole_process(200, 15):.3f} s")

    n, k, sample = 100, 10, 60
    uavs, tasks, centers, radii = scene(n, n, k, seed=7)
    rng = np.random.default_rng(0)
    pairs = [tuple(p) for p in rng.integers(0, n, (sample, 2))]
    vec = best_of(lambda: exact_matrix(uavs, tasks, centers, radii))
    start = time.perf_counter()
    per_pair(uavs, tasks, centers, radii, pairs)
    per_pair_full = (time.perf_counter() - start) / sample * n * n
    print(f"\n{n} x {n}, {k} zones, per-pair timings on {sample} sampled pairs, extrapolated to all {n * n}:")
    print(f"  vectorised tangent graph     {vec:8.3f} s   (measured, whole matrix)")
    print(f"  per-pair attach + Dijkstra   {per_pair_full:8.3f} s   ({per_pair_full / vec:6.0f}x slower)")
    try:
        start = time.perf_counter()
        reference = polygon_reference(uavs, tasks, centers, radii, pairs)
        epf_full = (time.perf_counter() - start) / sample * n * n
        ours = exact_matrix(uavs, tasks, centers, radii)[tuple(np.array(pairs).T)]
        error = (reference - ours) / ours
        print(f"  extremitypathfinder 64-gons  {epf_full:8.3f} s   ({epf_full / vec:6.0f}x slower)")
        print(f"  64-gon length over exact: mean {100 * error.mean():.4f}%, max {100 * error.max():.4f}%, "
              f"min {error.min():.1e} (relative; circumscribed polygons are never shorter)")
    except ImportError:
        print("  extremitypathfinder not installed: pip install --no-deps extremitypathfinder==2.7.2 networkx")


if __name__ == "__main__":
    main()
