"""A small call as a whole process: `allocbench matrix FILE --model exact [--json]` on a 400 x 400
instance with 25 zones, side by side with `python -c "import numpy, scipy.optimize"` (the oracle:
what any scipy tool pays to start) and a bare `python -c pass`, interleaved round by round.

    python benchmarks/bench_startup.py [--rounds 7] [--compare-with CHECKOUT]

``--compare-with`` adds the same `matrix --json` call run from another checkout's package (for
example a worktree of an earlier commit), side by side in the same rounds.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def _timed(command: list[str], cwd: str) -> float:
    env = None
    if command and command[0].startswith("PYTHONPATH="):
        import os
        env = dict(os.environ, PYTHONPATH=command[0].split("=", 1)[1])
        command = command[1:]
    start = time.perf_counter()
    # run from an empty folder: `python -m` puts the working directory first on sys.path, ahead of PYTHONPATH
    subprocess.run(command, check=True, stdout=subprocess.DEVNULL, env=env, cwd=cwd)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=7)
    parser.add_argument("--compare-with", help="another checkout whose allocbench package runs the same call")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        subprocess.run([sys.executable, "-m", "allocbench", "generate", "--layout", "uniform", "--n-uavs", "400",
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
        if args.compare_with:
            commands[f"the same --json call, from {args.compare_with}"] = [
                f"PYTHONPATH={args.compare_with}", sys.executable, "-m", "allocbench", "matrix", instance,
                "--model", "exact", "--json"]
        for command in commands.values():  # warm the file cache and numba's
            _timed(command, folder)
        times: dict[str, list[float]] = {name: [] for name in commands}
        for _ in range(args.rounds):
            for name, command in commands.items():
                times[name].append(_timed(command, folder))
        writer = _writers(instance)
    oracle = statistics.median(times["import numpy, scipy.optimize (oracle)"])
    print(f"| whole process ({args.rounds} interleaved rounds) | median s | best s | median / oracle |")
    print("|---|---|---|---|")
    for name, spent in times.items():
        median = statistics.median(spent)
        print(f"| {name} | {median:.3f} | {min(spent):.3f} | {median / oracle:.2f} |")
    print(f"\nIn one process, best of 5 interleaved: json.dump of the rows {writer[0]:.3f} s, the rows by "
          f"float.__repr__ (what matrix --json writes) {writer[1]:.3f} s: {writer[0] / writer[1]:.1f}x")


def _writers(instance: str) -> list[float]:
    """The JSON body two ways, side by side: json.dump of the nested lists (with None for inf) as
    before, and the join of float.__repr__ that `matrix --json` writes (the same text)."""
    import io
    import json
    import math

    sys.path[:0] = [str(Path(__file__).resolve().parents[1]), str(Path(__file__).resolve().parent)]
    from common import best_of_interleaved

    import allocbench
    costs = allocbench.cost_matrix(allocbench.load_instance(instance), "exact")

    def dumped() -> str:
        rows = [[float(x) if math.isfinite(x) else None for x in row] for row in costs.tolist()]
        out = io.StringIO()
        json.dump(rows, out)
        return out.getvalue()

    def joined() -> str:
        rows = ", ".join("[" + ", ".join(map(float.__repr__, row)) + "]" for row in costs.tolist())
        return f"[{rows.replace('inf', 'null')}]"
    assert json.loads(dumped()) == json.loads(joined())
    return best_of_interleaved([dumped, joined], repeat=5)


if __name__ == "__main__":
    main()
