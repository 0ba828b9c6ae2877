"""The scaling study: success rate and mean gap of every heuristic against n at an equal budget."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from pathlib import Path

import pandas as pd

from allocbench.harness.sweep import SweepConfig, run_sweep
from allocbench.instances.generate import write_layout
from allocbench.solvers import SOLVERS


def scaling_table(summary: pd.DataFrame, results: pd.DataFrame | None = None) -> pd.DataFrame:
    """Per (n, solver): pooled success rate, mean gap and mean time; beside each, LSA's proof time:
    its solve plus the dual certificate that makes the optimum proven (from ``results``)."""
    rows = summary[summary["model"] == "exact"].copy()
    rows["wins"] = rows["success_rate"] * rows["runs"]
    rows["gap_sum"] = rows["gap_mean"] * rows["runs"]
    grouped = rows.groupby(["n_uavs", "solver", "kind"], sort=True).agg(
        instances=("instance", "nunique"), runs=("runs", "sum"), wins=("wins", "sum"), gap_sum=("gap_sum", "sum"),
        gap_max=("gap_max", "max"), seconds_mean=("seconds_mean", "mean")).reset_index()
    grouped["success_rate"] = grouped["wins"] / grouped["runs"]
    grouped["gap_mean"] = grouped["gap_sum"] / grouped["runs"]
    lsa = grouped[grouped["solver"] == "lsa"].set_index("n_uavs")["seconds_mean"]
    grouped["lsa_solve_s"] = grouped["n_uavs"].map(lsa)
    certificate = pd.Series(0.0, index=lsa.index)
    if results is not None and "certificate_s" in results.columns:
        runs = results[(results["solver"] == "lsa") & (results["model"] == "exact")]
        sizes = summary.drop_duplicates("instance").set_index("instance")["n_uavs"]
        certificate = runs.assign(n_uavs=runs["instance"].map(sizes)).groupby("n_uavs")["certificate_s"].mean()
    grouped["lsa_certificate_s"] = grouped["n_uavs"].map(certificate).fillna(0.0)
    grouped["lsa_seconds"] = grouped["lsa_solve_s"] + grouped["lsa_certificate_s"]
    # a ratio of times at or below the clock's resolution is noise, not a speed-up: leave it out
    resolution = time.get_clock_info("perf_counter").resolution
    measurable = (grouped["lsa_seconds"] > resolution) & (grouped["seconds_mean"] > resolution)
    grouped["time_vs_lsa"] = (grouped["seconds_mean"] / grouped["lsa_seconds"]).where(measurable)
    return grouped[["n_uavs", "solver", "kind", "instances", "runs", "success_rate", "gap_mean", "gap_max",
                    "seconds_mean", "lsa_solve_s", "lsa_certificate_s", "lsa_seconds", "time_vs_lsa"]]


def _tried(rows: pd.DataFrame) -> str:
    """How much a "none of its runs" rests on: instances and runs per size, and the Wilson 95% upper
    bound on the success rate that no success in that many runs leaves."""
    from allocbench.analysis.metrics import wilson_interval
    runs = int(rows["runs"].sum())
    per_size = ", ".join(f"n = {int(r.n_uavs)}: {int(r.instances)} instance{'s' * (int(r.instances) != 1)} x "
                         f"{int(r.runs) // max(1, int(r.instances))} runs" for r in rows.itertuples(index=False))
    return (f"({per_size}; 0 of {runs} runs, so its success rate there may still be up to "
            f"{wilson_interval(0, runs)[1]:.0%})")


def crossover_sentences(table: pd.DataFrame, budget: int) -> list[str]:
    """Plain statements of where each heuristic stops being useful."""
    heur = table[table["kind"] == "heuristic"]
    lines = []
    greedy = heur[heur["solver"] == "greedy"].set_index("n_uavs")["gap_mean"]
    paper = heur[heur["solver"] == "paper-de"].sort_values("n_uavs")
    if len(paper) and len(greedy):
        useful = paper[(paper["success_rate"] > 0)]
        beaten = [int(n) for n, g in zip(paper["n_uavs"], paper["gap_mean"]) if n in greedy.index and g > greedy[n]]
        lead = "**The crossover.** The paper's DE "
        lead += (f"reaches the proven optimum only up to n = {int(useful['n_uavs'].max())} "
                 f"({100 * useful['success_rate'].iloc[-1]:.0f}% of runs there)" if len(useful)
                 else "reaches the proven optimum in none of its runs at any size tried " + _tried(paper))
        if beaten:
            lead += f"; from n = {beaten[0]} one greedy pass (a single evaluation) gives a better allocation than it"
        slower = paper[paper["time_vs_lsa"].fillna(0) > 1]
        if len(slower):
            lead += (f"; and from n = {int(slower['n_uavs'].iloc[0])} LSA proves the optimum in less time than "
                     "the DE spends on its budget")
        lines += [lead + ".", ""]
    for solver, rows in heur.groupby("solver", sort=True):
        if solver == "greedy":
            continue
        rows = rows.sort_values("n_uavs")
        never = rows[rows["success_rate"] == 0]
        first_zero = int(never["n_uavs"].iloc[0]) if len(never) else None
        worse = [int(n) for n, g in zip(rows["n_uavs"], rows["gap_mean"]) if n in greedy.index and g > greedy[n]]
        text = f"- **{solver}**: "
        if first_zero is None:
            text += "reaches the proven optimum at every size tried"
        else:
            text += (f"reaches the proven optimum in none of its runs from n = {first_zero} on "
                     + _tried(rows[rows["n_uavs"] >= first_zero]))
        if worse:
            text += (f"; from n = {worse[0]} its mean gap is worse than the deterministic greedy rule's "
                     f"(one evaluation)")
        big = rows.iloc[-1]
        ratio = ""
        if not math.isnan(big["time_vs_lsa"]):  # the heuristic's mean run time over LSA's proof time
            ratio = (f", {big['time_vs_lsa']:.1f}x faster than the heuristic's run" if big["time_vs_lsa"] >= 1
                     else f"; the heuristic's run took {big['time_vs_lsa']:.2f}x that time")
        text += (f". At n = {int(big['n_uavs'])} its mean gap is {100 * big['gap_mean']:.2f}% after {budget} "
                 f"evaluations and {big['seconds_mean']:.3f} s, while LSA proves the optimum in "
                 f"{big['lsa_seconds']:.4f} s (solve {big['lsa_solve_s']:.4f} s + certificate "
                 f"{big['lsa_certificate_s']:.4f} s){ratio}.")
        lines.append(text)
    return lines


def _zones_text(sizes: list[int], zones: list[int]) -> str:
    if len(set(zones)) == 1:
        return f"{zones[0]} zones each"
    return "zones " + ", ".join(f"{k} at n = {n}" for n, k in zip(sizes, zones)) + \
        " (radii 15 to 45 where more than 20, else 40 to 140, on a 1000 x 1000 field)"


def run_scaling(sizes: list[int], per_size: int, runs: int, solvers: list[str] | None, seed: int, out: str,
                budget: int, workers: int, command: str, time_limit_s: float | None = 30.0,
                progress: Callable[[int, int], None] | None = None,
                say: Callable[[str], None] | None = None, zones: list[int] | None = None) -> Path:
    """Generate uniform instances per size (``zones[k]`` zones at ``sizes[k]``; one value for every
    size; default two), sweep exactly those under the exact model, and write scaling.md, scaling.csv
    and plots/scaling-*.png beside the sweep's own report.

    The instances go into a subfolder named after the configuration (sizes, zones, count, seed), so a
    second study with other sizes in the same folder never sweeps the first one's instances.
    """
    from allocbench.report import plots
    say = say or (lambda text: None)
    if any(n < 2 for n in sizes):
        raise ValueError(f"--sizes: every size must be at least 2, got {sizes}")
    zones = list(zones) if zones else [2]
    if len(zones) == 1:
        zones = zones * len(sizes)
    if len(zones) != len(sizes) or any(z < 0 for z in zones):
        raise ValueError(f"--zones: give one count >= 0 for every size, or one for all; got {zones} for {sizes}")
    folder = Path(out)
    label = f"n{'-'.join(str(n) for n in sizes)}-k{per_size}-s{seed}"
    if any(z != 2 for z in zones):
        label = f"n{'-'.join(str(n) for n in sizes)}-z{'-'.join(str(z) for z in zones)}-k{per_size}-s{seed}"
    instances = folder / "instances" / label
    for n, k in zip(sizes, zones):
        say(f"generating {per_size} instances with n = {n} and {k} zones ...")
        # many zones get the benchmark scene's radii (15 to 45), which leave free space between them
        radius = (15.0, 45.0) if k > 20 else (40.0, 140.0)
        write_layout("uniform", n, n, k, seed, per_size, instances, radius=radius)
    # the study is of lap: its heuristics, but not the other libraries' adapters (run them by naming them)
    heuristics = [s for s, spec in SOLVERS.items() if spec.kind == "heuristic" and spec.supports("lap")
                  and not spec.requires]
    chosen = tuple(solvers) if solvers else ("lsa", *heuristics)
    run_sweep(SweepConfig(instances=str(instances), out=str(folder), models=("exact",), solvers=chosen,
                          runs=runs, seed=seed, budget=budget, workers=workers, plots=False,
                          time_limit_s=time_limit_s, open_readings=False),
              command=command, progress=progress, say=say)
    table = scaling_table(pd.read_csv(folder / "summary.csv"), pd.read_csv(folder / "results.csv"))
    table.to_csv(folder / "scaling.csv", index=False)
    heur = table[table["kind"] == "heuristic"]
    series_gap = {s: (list(g["n_uavs"]), list(g["gap_mean"])) for s, g in heur.groupby("solver")}  # 0: a labelled floor
    series_success = {s: (list(g["n_uavs"]), list(g["success_rate"])) for s, g in heur.groupby("solver")}
    (folder / "plots").mkdir(exist_ok=True)
    plots.lines(series_gap, folder / "plots" / "scaling-gap.png",
                f"mean gap to the proven optimum ({budget} evaluations)",
                "n (UAVs = tasks)", "mean relative gap", logy=True, logx=True)
    plots.lines(series_success, folder / "plots" / "scaling-success.png", "success rate (reached the proven optimum)",
                "n (UAVs = tasks)", "success rate", logx=True)
    lines = ["# Scaling study: where does the paper's DE stop being useful?", "",
             f"Generated by `{command}`; regenerate it with the same command, never by hand. "
             f"{per_size} uniform instances per size (n = {', '.join(map(str, sizes))}) with "
             f"{_zones_text(sizes, zones)}, exact "
             f"distance model, {runs} runs per heuristic at an equal budget of {budget} evaluations counted by the "
             "harness; every run is measured against the proven optimum (LSA, certified by the dual check). "
             "Time ratios are left out where a time is at or below the clock's resolution. The sweep's full "
             "report is `report.md`.", "",
             "## Crossover", "", *crossover_sentences(table, budget), "",
             "## Success rate and mean gap against n", ""]
    header = ("| n | solver | runs | success (gap <= 1e-9) | mean gap | max gap | mean s | LSA proof s (solve + "
              "certificate) | time / LSA proof |")
    lines += [header, "|" + "---|" * 9]
    for _, r in table.iterrows():
        lines.append(f"| {int(r['n_uavs'])} | {r['solver']} | {int(r['runs'])} | {100 * r['success_rate']:.1f}% | "
                     f"{100 * r['gap_mean']:.3f}% | {100 * r['gap_max']:.3f}% | {r['seconds_mean']:.4f} | "
                     f"{r['lsa_seconds']:.4f} ({r['lsa_solve_s']:.4f} + {r['lsa_certificate_s']:.4f}) | "
                     f"{'-' if math.isnan(r['time_vs_lsa']) else format(r['time_vs_lsa'], '.1f')} |"
                     if not math.isnan(r["lsa_seconds"])
                     else f"| {int(r['n_uavs'])} | {r['solver']} | {int(r['runs'])} | ... |")
    lines += ["", "![mean gap](plots/scaling-gap.png)", "", "![success rate](plots/scaling-success.png)", ""]
    (folder / "scaling.md").write_text("\n".join(lines))
    return folder / "scaling.md"
