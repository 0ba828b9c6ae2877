"""The columns of results.csv, summary.csv and tests.csv, each with its type and meaning, written once:
the frames take their column order from here, and the README's column lists are generated from it."""

from __future__ import annotations

#: results.csv: one row per run (and per skipped solver x cell). Types: ``int`` columns are written
#: as integers (empty where there is no value), ``flag`` columns as True/False (empty where the
#: question has no answer), ``float`` columns may be empty (NaN).
RESULT_FIELDS: dict[str, tuple[str, str]] = {
    "instance": ("text", "the instance's name"),
    "model": ("text", "the distance model (`euclidean`, `fast`, `exact`, `matrix`)"),
    "solver": ("text", "the solver, with its parameters when not the defaults (`paper-de[constraints=repair]`)"),
    "seed": ("int", "the run's seed, from `numpy.random.SeedSequence` keyed by the names; `solve --seed` takes it"),
    "cost": ("float", "the checked cost of the run's assignment on the family's objective (empty if none)"),
    "optimum": ("float", "the cell's proven optimum (empty where no engine proved one)"),
    "gap": ("float", "(cost - optimum) / |optimum| of a feasible run; empty for an infeasible, failed or "
                     "skipped run, or without an optimum"),
    "success": ("flag", "cost within 1e-9 (relative) of the optimum; empty for a skipped run and where "
                        "there is no proven optimum"),
    "nfe": ("int", "evaluations the run used, counted by the harness (declared fractional charges rounded up)"),
    "nfe_to_best": ("int", "evaluations when the run's final best (ties broken as the family breaks them) "
                           "was first found"),
    "seconds": ("float", "the run's wall time"),
    "status": ("text", "`optimal`, `feasible`, `time_limit`, `budget`, `no_feasible`, `error`, `crashed`, "
                       "`skipped`, ..."),
    "message": ("text", "the solver's or the harness's message (the reason for a skip or failure)"),
    "kind": ("text", "`exact` or `heuristic`"),
    "repetition": ("int", "0-based run number within its cell"),
    "proven": ("flag", "an exact run whose optimum was certified by code that trusts no solver"),
    "assignment": ("text", "the assignment (0-based; lap/bottleneck: task of each UAV, gap: UAV of each "
                           "task; `-` for none)"),
    "failed": ("flag", "the run produced no usable assignment (an error status or no finite cost)"),
    "read_costs": ("flag", "the solver read the matrix directly (work not counted as evaluations)"),
    "budget": ("int", "the run's evaluation budget"),
    "run_key": ("text", "the store key: hash of the data and settings that decide the result"),
    "instance_hash": ("text", "hash of the instance file"),
    "code_id": ("text", "hash of the code that made the run (a stored run is reused only when it matches)"),
    "certificate_s": ("float", "seconds the optimality certificate took (exact runs)"),
    "problem": ("text", "the problem family: `lap`, `gap` or `bottleneck`"),
    "total": ("float", "bottleneck: the run's total cost (the tie-break); else empty"),
    "best_known": ("float", "gap: the least feasible cost any run of the sweep found in the cell"),
    "lower_bound": ("float", "gap: the certified lower bound (LP relaxation, checked from its dual)"),
    "gap_at_most": ("float", "gap: (cost - lower_bound) / lower_bound, an upper bound on the run's gap; "
                             "the figure to read where there is no optimum"),
    "nfe_to_optimum": ("int", "evaluations when the run first reached the optimum on the family's primary "
                              "objective (empty if it never did); ERT is computed from it"),
    "feasible": ("flag", "the run's assignment meets every constraint (gap: the capacities); empty for a "
                         "skipped run"),
}

#: summary.csv: one row per instance x model x solver that ran.
SUMMARY_FIELDS: dict[str, tuple[str, str]] = {
    "instance": ("text", "the instance's name"),
    "model": ("text", "the distance model"),
    "solver": ("text", "the solver"),
    "runs": ("int", "runs in the cell"),
    "success_rate": ("float", "share of runs that reached the proven optimum; empty without one"),
    "success_ci_low": ("float", "Wilson 95% interval of the success rate, low end"),
    "success_ci_high": ("float", "Wilson 95% interval of the success rate, high end"),
    "gap_mean": ("float", "mean gap over the feasible runs"),
    "gap_median": ("float", "median gap over the feasible runs"),
    "gap_max": ("float", "largest gap over the feasible runs"),
    "ert_nfe": ("float", "COCO's expected running time: evaluations summed over all runs (to the first hit "
                         "of the optimum, or all spent) per success; inf without a success"),
    "seconds_mean": ("float", "mean wall time of a run"),
    "kind": ("text", "`exact` or `heuristic`"),
    "optimum": ("float", "the proven optimum (empty where none)"),
    "n_uavs": ("int", "UAVs of the instance"),
    "n_tasks": ("int", "tasks of the instance"),
    "n_zones": ("int", "no-fly zones of the instance"),
    "failed": ("int", "runs that produced no usable assignment"),
    "gap_mean_ci_low": ("float", "bootstrap 95% interval of the mean gap, low end (seeded by the cell's name)"),
    "gap_mean_ci_high": ("float", "bootstrap 95% interval of the mean gap, high end"),
    "gap_median_ci_low": ("float", "bootstrap 95% interval of the median gap, low end"),
    "gap_median_ci_high": ("float", "bootstrap 95% interval of the median gap, high end"),
    "ert_ci_low": ("float", "bootstrap 95% interval of the ERT, low end"),
    "ert_ci_high": ("float", "bootstrap 95% interval of the ERT, high end"),
    "problem": ("text", "the problem family"),
    "best_known": ("float", "gap: the least feasible cost of the cell's instance x model in the sweep"),
    "lower_bound": ("float", "gap: the certified lower bound"),
    "gap_at_most_mean": ("float", "gap: mean of the feasible runs' `gap_at_most`"),
    "time_limited": ("int", "runs stopped by the time limit"),
    "feasible": ("int", "runs whose assignment meets every constraint"),
}

#: tests.csv: one row per statistical test.
TEST_FIELDS: dict[str, tuple[str, str]] = {
    "instance": ("text", "the instance, or `(all)` / `(all gap)` for a test across instances"),
    "model": ("text", "the model, or `(all)`"),
    "solver": ("text", "the solver tested (a Friedman row lists them all)"),
    "reference": ("text", "the solver it is tested against (`--reference`, default `paper-de`)"),
    "test": ("text", "`mann-whitney-u` or `sign` (final gaps; final costs where there is no optimum), "
                     "`fisher-exact` (successes; feasible runs where there is no optimum), `friedman`, `nemenyi`"),
    "statistic": ("float", "the test's statistic (U, runs beating the single value, odds ratio, chi-square, q)"),
    "p": ("float", "the two-sided p-value"),
    "p_holm": ("float", "Holm's adjusted p over the per-cell rows (statsmodels' multipletests)"),
    "effect": ("float", "A12 (chance a run of the solver is better), the difference of rates, Kendall's W, or the "
                        "signed mean-rank difference"),
    "runs": ("int", "runs of the solver (blocks for a Friedman or Nemenyi row)"),
    "reference_runs": ("int", "runs of the reference (solvers for a Friedman row)"),
    "method": ("text", "`exact`, `permutation`, `asymptotic`, or `none: ...` (why no p-value)"),
    "measure": ("text", "what was tested: `gap`, `success`, `cost` (no optimum), `feasible` (no optimum), "
                        "`mean gap` (across instances)"),
    "min_p": ("float", "the least p-value this test can give with these sample sizes: where it is above the "
                       "level, no outcome could be significant"),
    "power": ("float", "power of the test at alpha = 0.05 for a large effect (A12 = 0.71, Cohen's d = 0.8; "
                       "a difference of 0.5 in rates for Fisher's test), from the sample sizes"),
}


def columns_markdown(fields: dict[str, tuple[str, str]]) -> str:
    """A Markdown table of ``fields``: the README's column documentation is this text."""
    lines = ["| column | type | meaning |", "|---|---|---|"]
    lines += [f"| `{name}` | {kind} | {meaning.replace('|', chr(92) + '|')} |" for name, (kind,
                                                                                          meaning) in fields.items()]
    return "\n".join(lines)



TABLES = {"results": RESULT_FIELDS, "summary": SUMMARY_FIELDS, "tests": TEST_FIELDS}


def readme_with_columns(text: str) -> str:
    """``text`` with each ``<!-- columns:NAME -->`` ... ``<!-- /columns:NAME -->`` block replaced by
    the generated table of that file's columns."""
    import re
    for name, fields in TABLES.items():
        pattern = re.compile(rf"(<!-- columns:{name} -->\n).*?(<!-- /columns:{name} -->)", re.S)
        text = pattern.sub(lambda m, f=fields: m.group(1) + columns_markdown(f) + "\n" + m.group(2), text)
    return text


if __name__ == "__main__":  # python -m allocbench.analysis.columns README.md: regenerate its column tables
    import sys
    from pathlib import Path
    target = Path(sys.argv[1] if len(sys.argv) > 1 else "README.md")
    target.write_text(readme_with_columns(target.read_text()))
