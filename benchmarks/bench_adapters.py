"""What an adapter of another library costs per evaluation, beside a direct counted `evaluate` loop.

    python benchmarks/bench_adapters.py [--rounds 3] [--budget 5000]

Each round runs, interleaved on the same problems (lap 30 x 30 and gap 10 x 60, random data):
the direct loop (random permutations or vectors through ``Problem.evaluate_many`` in batches of
100, and one at a time through ``Problem.evaluate``), the paper's DE, and each adapter, all through
``allocbench.solve`` at the same counted budget. It prints the median seconds per run and the ratio
to the batched direct loop. A library's import and the warm-up solve happen before the first round.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

import allocbench
from allocbench.core.problem import Problem

LABELS = ("paper-de", "pymoo", "pymoo[algorithm=DE]", "deap-ga", "nevergrad[optimizer=DiscreteLenglerOnePlusOne]",
          "nevergrad[optimizer=TwoPointsDE,workers=100]")


def _problems() -> dict[str, dict]:
    rng = np.random.default_rng(7)
    weights = rng.uniform(1.0, 10.0, (10, 60))
    return {"lap 30x30": dict(costs=rng.uniform(1.0, 100.0, (30, 30))),
            "gap 10x60": dict(costs=rng.uniform(1.0, 100.0, (10, 60)), problem="gap", weights=weights,
                              capacities=weights.sum(axis=1) / 10 * 1.2)}


def _direct(problem: dict, budget: int, batch: int) -> None:
    data = allocbench.families.as_data(problem["costs"], problem.get("problem"), problem.get("weights"),
                                       problem.get("capacities"))
    counted = Problem.from_data(data, budget=budget)
    rng = np.random.default_rng(1)
    for _ in range(budget // batch):
        if data.family == "gap":
            rows = rng.integers(0, data.n_uavs, (batch, data.n_tasks))
        else:
            rows = np.argsort(rng.random((batch, data.n_uavs)), axis=1)
        if batch == 1:
            counted.evaluate(rows[0])
        else:
            counted.evaluate_many(rows)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--budget", type=int, default=5000)
    args = parser.parse_args()
    problems = _problems()
    for problem in problems.values():  # imports and warm-up solves, outside the timing
        for label in LABELS:
            allocbench.solve(**problem, solver=label, seed=0, budget=200)
    cases = [("direct, batches of 100", lambda p: _direct(p, args.budget, 100)),
             ("direct, one at a time", lambda p: _direct(p, args.budget, 1))]
    cases += [(label, lambda p, label=label: allocbench.solve(**p, solver=label, seed=1, budget=args.budget))
              for label in LABELS]
    for name, problem in problems.items():
        times: dict[str, list[float]] = {case: [] for case, _ in cases}
        for _ in range(args.rounds):
            for case, run in cases:
                start = time.perf_counter()
                run(problem)
                times[case].append(time.perf_counter() - start)
        base = statistics.median(times[cases[0][0]])
        print(f"\n{name}, {args.budget} evaluations, median of {args.rounds} rounds")
        for case, _ in cases:
            median = statistics.median(times[case])
            print(f"  {case:<50} {median:8.3f} s  {median / args.budget * 1e3:7.3f} ms/eval  {median / base:8.1f}x")


if __name__ == "__main__":
    main()
