"""Statistical comparisons of solvers: per cell against a reference solver, Holm-corrected over the table.

For each instance x model and each heuristic other than the reference, on the runs' final gaps and
successes:

* ``mann-whitney-u``: two-sided Mann-Whitney U test of the final gaps (a failed run counts as an
  infinite gap); effect = Vargha-Delaney A12, the probability that a run of the solver has a
  smaller gap than a run of the reference, ties counting half (0.5: no difference; A12 > 0.5: the
  solver tends to be better) [1]_;
* ``fisher-exact``: two-sided Fisher's exact test of the success counts; effect = the difference of
  success rates (solver minus reference).

Every p-value of the table is then adjusted together by Holm's step-down method [2]_ (``p_holm``),
so a reader can hold the whole table to one family-wise error rate.

References
----------
.. [1] A. Vargha and H. D. Delaney, "A critique and improvement of the CL common language effect
   size statistics of McGraw and Wong", J. Educ. Behav. Stat. 25(2) (2000), 101-132.
.. [2] S. Holm, "A simple sequentially rejective multiple test procedure", Scand. J. Stat. 6(2)
   (1979), 65-70.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

TEST_COLUMNS = ["instance", "model", "solver", "reference", "test", "statistic", "p", "p_holm", "effect",
                "runs", "reference_runs"]


def a12(smaller_is_better: np.ndarray, reference: np.ndarray) -> float:
    """Vargha-Delaney A12 of ``x`` over ``y`` for a measure where smaller is better:
    P(x < y) + 0.5 P(x = y), over all pairs."""
    x = np.asarray(smaller_is_better, dtype=float)[:, None]
    y = np.asarray(reference, dtype=float)[None, :]
    if x.size == 0 or y.size == 0:
        return math.nan
    return float(((x < y).sum() + 0.5 * (x == y).sum()) / (x.size * y.size))


def holm(p_values: np.ndarray) -> np.ndarray:
    """Holm's step-down adjusted p-values (NaN entries are left out and stay NaN)."""
    p = np.asarray(p_values, dtype=float)
    out = np.full(p.shape, np.nan)
    keep = np.flatnonzero(~np.isnan(p))
    if keep.size == 0:
        return out
    order = keep[np.argsort(p[keep], kind="stable")]
    m = len(order)
    adjusted = np.minimum(1.0, np.maximum.accumulate((m - np.arange(m)) * p[order]))
    out[order] = adjusted
    return out


def compare_samples(gaps: np.ndarray, wins: np.ndarray, reference_gaps: np.ndarray,
                    reference_wins: np.ndarray) -> list[dict[str, float]]:
    """The two tests of one solver's runs against the reference's runs (before Holm)."""
    from scipy.stats import fisher_exact, mannwhitneyu
    gaps = np.where(np.isnan(gaps), np.inf, gaps)
    reference_gaps = np.where(np.isnan(reference_gaps), np.inf, reference_gaps)
    rows = []
    if len(gaps) and len(reference_gaps):
        if np.array_equal(np.unique(gaps), np.unique(reference_gaps)) and len(np.unique(gaps)) == 1:
            statistic, p = len(gaps) * len(reference_gaps) / 2.0, 1.0  # all equal: no evidence either way
        else:
            result = mannwhitneyu(gaps, reference_gaps, alternative="two-sided")
            statistic, p = float(result.statistic), float(result.pvalue)
        rows.append(dict(test="mann-whitney-u", statistic=statistic, p=p, effect=a12(gaps, reference_gaps)))
    table = [[int(wins.sum()), len(wins) - int(wins.sum())],
             [int(reference_wins.sum()), len(reference_wins) - int(reference_wins.sum())]]
    odds, p = fisher_exact(table)
    rows.append(dict(test="fisher-exact", statistic=float(odds), p=float(p),
                     effect=float(wins.mean() - reference_wins.mean()) if len(wins) and len(reference_wins)
                     else math.nan))
    return rows


def cell_tests(results: pd.DataFrame, reference: str = "paper-de") -> pd.DataFrame:
    """Every heuristic against ``reference`` in every instance x model where both ran (tests.csv)."""
    ran = results[(results["kind"] == "heuristic") & (results["status"] != "skipped")]
    rows = []
    for (name, model), cell in ran.groupby(["instance", "model"], sort=True):
        base = cell[cell["solver"] == reference]
        if base.empty:
            continue
        base_gaps, base_wins = base["gap"].to_numpy(float), base["success"].to_numpy(bool)
        for solver, runs in cell.groupby("solver", sort=True):
            if solver == reference:
                continue
            for test in compare_samples(runs["gap"].to_numpy(float), runs["success"].to_numpy(bool),
                                        base_gaps, base_wins):
                rows.append(dict(instance=name, model=model, solver=solver, reference=reference, **test,
                                 runs=len(runs), reference_runs=len(base)))
    frame = pd.DataFrame(rows, columns=[c for c in TEST_COLUMNS if c != "p_holm"])
    frame.insert(TEST_COLUMNS.index("p_holm"), "p_holm", holm(frame["p"].to_numpy(float)) if len(frame) else [])
    return frame[TEST_COLUMNS]
