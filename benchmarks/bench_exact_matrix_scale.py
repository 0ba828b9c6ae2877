"""The exact model at scale: the blocked matrix (tiles, zones culled per tile, threads) against the
whole-matrix reference it replaced, on the benchmarks/common.py scene with 100 zones. Each case runs
in its own process so that its peak memory (max RSS) is its own.

    python benchmarks/bench_exact_matrix_scale.py [--sizes 1000 2000 10000] [--reference-up-to 2000]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent

CASE = """
import json, resource, sys, time
sys.path[:0] = [{here!r}, {root!r}]
from common import scene
from allocbench.geometry.shortest_paths import ZoneGraph, distance_matrix
uavs, tasks, centers, radii = scene({n}, {n}, 100, 0)
start = time.perf_counter()
graph = ZoneGraph(centers, radii)
out = graph.distance_matrix_reference(uavs, tasks) if {reference} else distance_matrix(graph, uavs, tasks)
wall = time.perf_counter() - start
usage = resource.getrusage(resource.RUSAGE_SELF)
warm = wall
if {warm}:  # again in the same process: numba's kernels are loaded by now
    start = time.perf_counter()
    distance_matrix(ZoneGraph(centers, radii), uavs, tasks)
    warm = time.perf_counter() - start
print(json.dumps(dict(wall_s=wall, warm_s=warm, cpu_s=usage.ru_utime + usage.ru_stime, peak_mb=usage.ru_maxrss / 1024,
                      output_mb=out.nbytes / 2**20, checksum=float(out[out < float("inf")].sum()))))
"""


def run_case(n: int, reference: bool) -> dict:
    code = CASE.format(here=str(HERE), root=str(ROOT), n=n, reference=reference, warm=not reference and n <= 2000)
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return json.loads(proc.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", nargs="+", type=int, default=[1000, 2000, 10000])
    parser.add_argument("--reference-up-to", type=int, default=2000, dest="reference_up_to",
                        help="run the whole-matrix reference only up to this n (it took 2,189 s at 10,000)")
    args = parser.parse_args()
    print("| n x n, 100 zones | method | wall s (fresh process) | wall s (second call) | CPU s | peak RSS MB | "
          "output MB | ratio to reference |")
    print("|---|---|---|---|---|---|---|---|")
    for n in args.sizes:
        new = run_case(n, reference=False)
        old = run_case(n, reference=True) if n <= args.reference_up_to else None
        if old is not None:
            assert abs(new["checksum"] - old["checksum"]) <= 1e-9 * abs(old["checksum"]), (new, old)
            print(f"| {n} | whole-matrix reference | {old['wall_s']:.2f} | - | {old['cpu_s']:.1f} | {old['peak_mb']:.0f} | "
                  f"{old['output_mb']:.0f} | 1 |")
        ratio = f"{new['wall_s'] / old['wall_s']:.2f}" if old else "(reference not run)"
        warm = f"{new['warm_s']:.2f}" if new["warm_s"] != new["wall_s"] else "-"
        print(f"| {n} | blocked, 2 threads | {new['wall_s']:.2f} | {warm} | {new['cpu_s']:.1f} | {new['peak_mb']:.0f} | "
              f"{new['output_mb']:.0f} | {ratio} |")


if __name__ == "__main__":
    main()
