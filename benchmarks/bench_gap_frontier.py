"""The GAP frontier: bounds, proofs and heuristics on the 117 published instances (data/gap-hard).

    python benchmarks/bench_gap_frontier.py bounds               # LP and Lagrangian bounds, all 117
    python benchmarks/bench_gap_frontier.py proofs [--time-limit 60] [--baseline]
    python benchmarks/bench_gap_frontier.py heuristics [--budget 20000] [--seeds 2] [--wall 2]
    python benchmarks/bench_gap_frontier.py summary              # the tables of benchmarks/README.md

Each part appends one CSV row per instance (and solver, seed) to benchmarks/results/gap_frontier_PART.csv
(kept between runs: an instance already there is skipped, so a stopped run resumes) and prints a
summary per type and size against the published values in data/gap-hard/values.csv. ``proofs``
runs gap-lagrange (Lagrangian bound, reduced-cost fixing, HiGHS at zero gap) on the target set
(types A, B, C up to 20 x 200, type E up to 10 x 200, and type D up to 20 x 200), with
``--baseline`` also the bare MILP (milp-cvxpy, HiGHS at zero gap) side by side. Every figure is the
harness's own: ``allocbench.solve`` re-checks each solution and certifies each bound.
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import allocbench
from allocbench.certify.family_evidence import gap_lower_bound, knapsack_lagrangian_bound
from allocbench.families import problem_data
from allocbench.instances.instance_file import load_instance
from allocbench.instances.orlib import convert_gap_path
from allocbench.solvers.exact.gap_lagrangian import lp_assignment_duals, subgradient

ROOT = Path(__file__).resolve().parent.parent
DATA = ROOT / "data" / "gap-hard"
RESULTS = ROOT / "benchmarks" / "results"
HEURISTICS = ("gap-anneal", "gap-tabu", "paper-de[constraints=penalty]", "paper-de[constraints=repair]")


def instances() -> dict[str, tuple[dict, object]]:
    """Every published instance, converted by `convert-gap`, with its generator labels."""
    folder = Path(tempfile.mkdtemp(prefix="gap-frontier-"))
    written, errors = convert_gap_path(DATA / "instances", folder, None, values=DATA / "values.csv")
    if errors:
        sys.exit("\n".join(errors))
    out = {}
    for path in written:
        inst = load_instance(path)
        out[inst.name] = (inst.generator, problem_data(inst, "matrix"))
    return dict(sorted(out.items(), key=lambda kv: (kv[1][0]["type"], kv[1][0]["agents"] * kv[1][0]["jobs"], kv[0])))


def in_proof_set(generator: dict) -> bool:
    m, n, kind = generator["agents"], generator["jobs"], generator["type"]
    return (kind in "abcd" and m <= 20 and n <= 200) or (kind == "e" and m <= 10 and n <= 200)


def published_best(generator: dict) -> float:
    return float(generator.get("published_optimum", generator.get("published_best_known", math.nan)))


def done(path: Path, key: str) -> set[tuple[str, ...]]:
    if not path.exists():
        return set()
    with path.open() as handle:
        return {tuple(row[k] for k in key.split(",")) for row in csv.DictReader(handle)}


def common(name: str, generator: dict, solver: str) -> dict:
    return dict(instance=name, type=generator["type"], agents=generator["agents"], jobs=generator["jobs"],
                solver=solver)


def gap_to(cost: float, generator: dict) -> str:
    best = published_best(generator)
    return f"{(cost - best) / best:.6g}" if math.isfinite(cost) else ""


def timed_solve(data: object, solver: str, **options: object) -> tuple[object, float]:
    start = time.perf_counter()
    result = allocbench.solve(data, solver=solver, **options)
    return result, time.perf_counter() - start


def append(path: Path, row: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    new = not path.exists()
    with path.open("a", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(row))
        if new:
            writer.writeheader()
        writer.writerow(row)
    print(",".join(str(v) for v in row.values()), flush=True)


def bounds(args: argparse.Namespace) -> Path:
    path = RESULTS / "gap_frontier_bounds.csv"
    seen = done(path, "instance")
    for name, (generator, data) in instances().items():
        if (name,) in seen:
            continue
        start = time.perf_counter()
        lp = gap_lower_bound(data.costs, data.weights, data.capacities).value
        lp_s = time.perf_counter() - start
        start = time.perf_counter()
        duals, _ = lp_assignment_duals(data.costs, data.weights, data.capacities)
        relaxed = subgradient(data.costs, data.weights, data.capacities, duals, args.iterations)
        lagrangian = knapsack_lagrangian_bound(data.costs, data.weights, data.capacities, relaxed.multipliers)
        lag_s = time.perf_counter() - start
        row = dict(instance=name, type=generator["type"], agents=generator["agents"], jobs=generator["jobs"],
                   lp_bound=f"{lp:.6f}", lagrangian_bound=f"{lagrangian:.6f}",
                   lagrangian_rounded=math.ceil(lagrangian - 1e-6), iterations=relaxed.iterations,
                   published_bound=generator.get("published_bound", ""), published_best=published_best(generator),
                   status=generator.get("published_status", ""), lp_s=f"{lp_s:.3f}", lagrangian_s=f"{lag_s:.3f}")
        append(path, row)
    return path


def proofs(args: argparse.Namespace) -> Path:
    path = RESULTS / "gap_frontier_proofs.csv"
    seen = done(path, "instance,solver")
    solvers = ["gap-lagrange"] + (["milp-cvxpy"] if args.baseline else [])
    for name, (generator, data) in instances().items():
        if not in_proof_set(generator):
            continue
        for solver in solvers:
            if (name, solver) in seen:
                continue
            result, seconds = timed_solve(data, solver, time_limit_s=args.time_limit)
            append(path, dict(common(name, generator, solver), status=result.status, proven=result.proven,
                              cost=result.cost, certified_bound=f"{result.lower_bound:.6f}",
                              published_best=published_best(generator),
                              published_status=generator.get("published_status", ""),
                              gap_to_published=gap_to(result.cost, generator), seconds=f"{seconds:.2f}",
                              time_limit_s=args.time_limit))
    return path


def heuristics(args: argparse.Namespace) -> Path:
    path = RESULTS / "gap_frontier_heuristics.csv"
    seen = done(path, "instance,solver,seed,limit")
    rng = np.random.SeedSequence(20261218)
    seeds = [int(s.generate_state(1)[0]) for s in rng.spawn(args.seeds)]
    for name, (generator, data) in instances().items():
        for solver in HEURISTICS:
            runs = [("budget", seed, dict(budget=args.budget)) for seed in seeds]
            runs.append(("wall", seeds[0], dict(budget=10 ** 9, time_limit_s=args.wall)))
            for limit, seed, options in runs:
                if (name, solver, str(seed), limit) in seen:
                    continue
                # at equal wall time gap-anneal cools by the clock (its default cools by the budget)
                spec = "gap-anneal[schedule=clock]" if limit == "wall" and solver == "gap-anneal" else solver
                result, seconds = timed_solve(data, spec, seed=seed, **options)
                append(path, dict(common(name, generator, solver), seed=seed, limit=limit, budget=options["budget"],
                                  time_limit_s=options.get("time_limit_s", ""), status=result.status,
                                  cost=result.cost, nfe=result.nfe, published_best=published_best(generator),
                                  gap_to_published=gap_to(result.cost, generator), seconds=f"{seconds:.2f}"))
    return path


def _table(frame, keys: list[str], columns: dict[str, object]) -> str:
    """A Markdown table: one row per group of ``keys``, one column per (title, function of the group)."""
    lines = ["| " + " | ".join(keys + list(columns)) + " |", "|" + "---|" * (len(keys) + len(columns))]
    for key, group in frame.groupby(keys, sort=False):  # the frame comes sorted by type and size
        key = key if isinstance(key, tuple) else (key,)
        cells = [str(k).upper() if i == 0 else str(k) for i, k in enumerate(key)]
        lines.append("| " + " | ".join(cells + [str(f(group)) for f in columns.values()]) + " |")
    return "\n".join(lines)


def summary(args: argparse.Namespace) -> str:
    """The figures of benchmarks/README.md, per type and size, from the three CSV files."""
    import pandas as pd
    out = []
    size = lambda f: f.assign(size=f["agents"].astype(str) + " x " + f["jobs"].astype(str),  # noqa: E731
                              order=f["agents"] * f["jobs"])
    pct = lambda v: f"{100 * v:.3f}%" if v == v else "-"  # noqa: E731
    path = RESULTS / "gap_frontier_proofs.csv"
    if path.exists():
        every = size(pd.read_csv(path)).sort_values(["type", "order"])
        every["left"] = (every["cost"] - every["certified_bound"]) / every["certified_bound"]
        proofs = every[every["solver"] == "gap-lagrange"]
        bare = every[every["solver"] == "milp-cvxpy"].set_index("instance")

        def baseline(g) -> str:
            mine = bare.reindex(g["instance"]).dropna(subset=["proven"])
            if mine.empty:
                return "-"
            return f"{int(mine['proven'].astype(bool).sum())} of {len(mine)}, median {mine['seconds'].median():.2f} s"
        out.append(_table(proofs, ["type", "size"], {
            "instances": len, "gap-lagrange proven within the limit": lambda g: f"{int(g['proven'].sum())} of {len(g)}",
            "equal to the published optimum": lambda g: int(((g["cost"] == g["published_best"]) & g["proven"]).sum()),
            "gap-lagrange median s": lambda g: f"{g['seconds'].median():.2f}",
            "bare MILP (milp-cvxpy, zero gap) proven": baseline,
            "unproven by gap-lagrange: cost vs certified bound": lambda g: ", ".join(
                f"{r.instance} {pct(r.left)}" for r in g[~g["proven"]].itertuples()) or "-"}))
    path = RESULTS / "gap_frontier_bounds.csv"
    if path.exists():
        bounds = size(pd.read_csv(path)).sort_values(["type", "order"])
        bounds["gain"] = bounds["lagrangian_bound"] - bounds["lp_bound"]
        bounds["to_best"] = (bounds["published_best"] - bounds["lagrangian_bound"]) / bounds["published_best"]
        out.append(_table(bounds, ["type", "size"], {
            "instances": len, "median Lagrangian - LP": lambda g: f"{g['gain'].median():.3f}",
            "least Lagrangian - LP": lambda g: f"{g['gain'].min():.2g}",
            "median (published best - Lagrangian) / published best": lambda g: pct(g["to_best"].median()),
            "Lagrangian above a published optimum or best":
                lambda g: int((g["lagrangian_bound"] > g["published_best"]).sum()),
            "median s (LP, Lagrangian)": lambda g: f"{g['lp_s'].median():.2f}, {g['lagrangian_s'].median():.2f}"}))
    path = RESULTS / "gap_frontier_heuristics.csv"
    if path.exists():
        runs = size(pd.read_csv(path)).sort_values(["type", "order"])
        for limit, title in (("budget", f"at an equal counted budget ({args.budget} evaluations)"),
                             ("wall", f"at equal wall time ({args.wall:g} s a run)")):
            part = runs[runs["limit"] == limit]
            if part.empty:
                continue

            def cell(solver: str):
                def figure(g) -> str:
                    mine = g[g["solver"] == solver]
                    feasible = mine["gap_to_published"].dropna()
                    return f"{pct(feasible.median()) if len(feasible) else '-'} ({len(feasible)}/{len(mine)})"
                return figure
            out.append(f"Median gap to the published best {title}, feasible runs / runs in brackets:")
            out.append(_table(part, ["type", "size"], {solver: cell(solver) for solver in HEURISTICS}))
    return "\n\n".join(out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("part", choices=["bounds", "proofs", "heuristics", "summary"])
    parser.add_argument("--iterations", type=int, default=300, help="bounds: subgradient iterations")
    parser.add_argument("--time-limit", type=float, default=60.0, help="proofs: seconds per instance and solver")
    parser.add_argument("--baseline", action="store_true", help="proofs: also the bare MILP (milp-cvxpy)")
    parser.add_argument("--budget", type=int, default=20_000, help="heuristics: counted evaluations per run")
    parser.add_argument("--seeds", type=int, default=2, help="heuristics: seeds per solver at the budget")
    parser.add_argument("--wall", type=float, default=2.0, help="heuristics: seconds per run at equal wall time")
    args = parser.parse_args()
    print({"bounds": bounds, "proofs": proofs, "heuristics": heuristics, "summary": summary}[args.part](args))


if __name__ == "__main__":
    main()
