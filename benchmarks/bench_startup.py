"""A small call as a whole process: `allocbench matrix FILE --model exact [--json]` on a 400 x 400
instance with 25 zones, side by side with `python -c "import numpy, scipy.optimize"` (the oracle:
what any scipy tool pays to start) and a bare `python -c pass`, interleaved round by round.

    python benchmarks/bench_startup.py [--rounds 7]
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def _timed(command: list[str]) -> float:
    start = time.perf_counter()
    subprocess.run(command, check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=7)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        subprocess.run([sys.executable, "-m", "allocbench", "generate", "--family", "uniform", "--n-uavs", "400",
                        "--n-tasks", "400", "--zones", "25", "--seed", "3", "--out", folder], check=True,
                       stdout=subprocess.DEVNULL)
        instance = str(next(Path(folder).glob("*.json")))
        commands = {
            "python -c pass": [sys.executable, "-c", "pass"],
            "import numpy, scipy.optimize (oracle)": [sys.executable, "-c", "import numpy, scipy.optimize"],
            "allocbench matrix --model exact --json": [sys.executable, "-m", "allocbench", "matrix", instance,
                                                       "--model", "exact", "--json"],
            "allocbench matrix --model exact (CSV)": [sys.executable, "-m", "allocbench", "matrix", instance,
                                                      "--model", "exact"],
        }
        for command in commands.values():  # warm the file cache and numba's
            _timed(command)
        times: dict[str, list[float]] = {name: [] for name in commands}
        for _ in range(args.rounds):
            for name, command in commands.items():
                times[name].append(_timed(command))
    oracle = statistics.median(times["import numpy, scipy.optimize (oracle)"])
    print(f"| whole process ({args.rounds} interleaved rounds) | median s | best s | median / oracle |")
    print("|---|---|---|---|")
    for name, spent in times.items():
        median = statistics.median(spent)
        print(f"| {name} | {median:.3f} | {min(spent):.3f} | {median / oracle:.2f} |")


if __name__ == "__main__":
    main()
