"""The main job's wall time and the honesty of its time left: `allocbench run --instances instances/` in a
fresh output folder, on a cold numba cache (an empty NUMBA_CACHE_DIR) or a warm one (filled first by one small
sweep of every family, not timed), with every progress
line timestamped; then, at each 10% of the runs, the time left the line said beside the time that was
really left (from that line to the end of the sweep's runs), and their ratio.

    python benchmarks/bench_main_job.py --cache cold
    python benchmarks/bench_main_job.py --log /tmp/main.log   # a log this script (or the README's regeneration) wrote

A log line is ``<unix time> <stderr line>``.
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PROGRESS = re.compile(r"allocbench: (\d+)/(\d+) runs \((\d+)%\).*?, (\d+) s(?:, about ([\d.]+) (s|min|h) left)?")
UNIT_S = {"s": 1.0, "min": 60.0, "h": 3600.0}


def run_main_job(cache: str, log: Path) -> tuple[int, float]:
    """Run the main job, writing the timestamped stderr to ``log``; (exit code, wall seconds)."""
    env = dict(os.environ, NUMBA_CACHE_DIR=tempfile.mkdtemp(prefix=f"numba-{cache}-"))
    if cache == "warm":  # one small sweep of every family first (not timed) fills the cache the main job reads
        warm = ["instances/paper/simple-r10.json", "instances/orlib/gap1-1.json",
                "instances/random/bottleneck-corridor-u10-t10-z2-s24-000.json",
                "instances/routing/routing-total-uniform-u3-t8-z2-s25-000.json",
                "instances/routing/routing-prize-uniform-u3-t12-z2-s25-000.json"]
        subprocess.run([sys.executable, "-m", "allocbench", "run", "--instances", *warm, "--runs", "1", "--out",
                        tempfile.mkdtemp(prefix="warm-up-"), "--no-plots", "--quiet"], cwd=ROOT, env=env, check=False)
    out = tempfile.mkdtemp(prefix="main-job-")
    start = time.time()
    with log.open("w") as handle:
        proc = subprocess.Popen([sys.executable, "-m", "allocbench", "run", "--instances", "instances/", "--out", out],
                                cwd=ROOT, env=env, stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True)
        assert proc.stderr is not None
        for line in proc.stderr:
            handle.write(f"{time.time():.3f} {line}")
        code = proc.wait()
    handle.close()
    return code, time.time() - start


def trace(log: Path) -> list[tuple[int, float, float, float]]:
    """(percent, elapsed s, said left s, true left s) at the first progress line of each 10% mark."""
    points = []
    for raw in log.read_text().splitlines():
        stamp, _, line = raw.partition(" ")
        found = PROGRESS.search(line)
        if found:
            done, total = int(found.group(1)), int(found.group(2))
            said = float(found.group(5)) * UNIT_S[found.group(6)] if found.group(5) else 0.0
            points.append((float(stamp), done, total, said))
    if not points:
        return []
    end = points[-1][0]  # the last progress line: every run finished
    first = float(log.read_text().split(" ", 1)[0])
    rows, mark = [], 10
    for stamp, done, total, said in points:
        if 100 * done / total >= mark and done < total:
            rows.append((mark, stamp - first, said, end - stamp))
            while mark <= 100 * done / total:
                mark += 10
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cache", choices=["cold", "warm"], default="cold")
    parser.add_argument("--log", type=Path, help="analyse this log instead of running the main job")
    args = parser.parse_args()
    log = args.log
    if log is None:
        log = Path(tempfile.mkstemp(prefix="main-job-", suffix=".log")[1])
        code, wall = run_main_job(args.cache, log)
        print(f"main job, {args.cache} numba cache: exit {code}, {wall / 60:.1f} min wall ({log})")
    print("| runs done | elapsed | said left | true left | said / true |")
    print("| --- | --- | --- | --- | --- |")
    for mark, elapsed, said, true in trace(log):
        ratio = said / true if true > 0 else float("nan")
        print(f"| {mark}% | {elapsed:.0f} s | {said:.0f} s | {true:.0f} s | {ratio:.2f} |")


if __name__ == "__main__":
    main()
