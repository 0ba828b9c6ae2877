"""Statistical comparisons of solvers: per cell against a reference solver, Holm-corrected over the table.

For each instance x model and each heuristic other than the reference, on the runs' final gaps and
successes:

* ``mann-whitney-u``: two-sided Mann-Whitney U test of the final gaps (a failed run counts as an
  infinite gap); effect = Vargha-Delaney A12, the probability that a run of the solver has a
  smaller gap than a run of the reference, ties counting half (0.5: no difference; A12 > 0.5: the
  solver tends to be better) [1]_. Its p-value is a permutation p-value (``method`` ``exact``
  where every split is enumerated, ``permutation`` over 9,999 seeded resamples otherwise) when a
  sample has fewer than :data:`ASYMPTOTIC_FROM` runs, where the normal approximation is wrong
  (with one run against 30 tied ones it gives p = 1.2e-7; no split of 31 runs can give less than
  1/31); from there on scipy's tie-corrected normal approximation (``asymptotic``);
* ``sign``: where one side is a *deterministic* solver (one run that is its whole distribution),
  the exact two-sided sign (binomial) test of the other side's gaps against that single value
  (ties dropped); effect = A12 as above;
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
import zlib

import numpy as np
import pandas as pd

from allocbench.analysis.columns import TEST_FIELDS

TEST_COLUMNS = list(TEST_FIELDS)
GAP_TESTS = ("mann-whitney-u", "sign")  # the per-cell test of the final gaps, whichever fits the samples
ASYMPTOTIC_FROM = 20  # runs per sample from which the normal approximation of U is used


def a12(smaller_is_better: np.ndarray, reference: np.ndarray) -> float:
    """Vargha-Delaney A12 of ``x`` over ``y`` for a measure where smaller is better:
    P(x < y) + 0.5 P(x = y), over all pairs."""
    x = np.asarray(smaller_is_better, dtype=float)[:, None]
    y = np.asarray(reference, dtype=float)[None, :]
    if x.size == 0 or y.size == 0:
        return math.nan
    return float(((x < y).sum() + 0.5 * (x == y).sum()) / (x.size * y.size))


def holm(p_values: np.ndarray) -> np.ndarray:
    """Holm's step-down adjusted p-values (statsmodels' ``multipletests``); NaN entries are left out
    and stay NaN."""
    from statsmodels.stats.multitest import multipletests
    p = np.asarray(p_values, dtype=float)
    out = np.full(p.shape, np.nan)
    keep = np.flatnonzero(~np.isnan(p))
    if keep.size:
        out[keep] = multipletests(p[keep], method="holm")[1]
    return out


#: the "large" effect whose power a null result is reported with: Cohen's d = 0.8, which for two
#: normal samples is A12 = Phi(0.8 / sqrt 2) = 0.71; for success rates, 0.25 against 0.75
LARGE_D = 0.8
LARGE_A12 = 0.714
LARGE_RATES = (0.25, 0.75)
ALPHA = 0.05
_RESAMPLES = 9_999


def least_p(test: str, method: str, n: int, m: int, usable: int | None = None) -> float:
    """The least two-sided p-value ``test`` can return with samples of ``n`` and ``m`` runs (for the
    sign test, ``usable`` untied runs): above the level, no outcome can be significant."""
    from scipy.stats import fisher_exact, norm
    if n < 1 or m < 1:
        return math.nan
    if test == "sign":
        k = m if usable is None else usable
        return min(1.0, 2.0 * 0.5 ** k) if k else 1.0
    if test == "fisher-exact":
        return float(fisher_exact([[n, 0], [0, m]])[1])
    if method.startswith("none"):
        return math.nan
    if method == "asymptotic":
        z = (n * m / 2.0) / math.sqrt(n * m * (n + m + 1) / 12.0)
        return float(2 * norm.sf(z))
    exact = min(1.0, 2.0 / math.comb(n + m, n))
    return max(exact, 2.0 / (_RESAMPLES + 1)) if method == "permutation" else exact


def power_large(test: str, n: int, m: int, usable: int | None = None) -> float:
    """Power at alpha = 0.05 to detect a large effect with these sample sizes: the rank-sum test
    through the t-test's power at d = 0.8 with the Wilcoxon test's asymptotic relative efficiency
    3/pi (statsmodels); the sign test exactly, for a share of 0.71 of the runs on one side; Fisher's
    test through the normal approximation for rates 0.25 against 0.75 (statsmodels)."""
    if n < 1 or m < 1:
        return math.nan
    if test == "sign":
        from scipy.stats import binom, binomtest
        k = m if usable is None else usable
        if k == 0:
            return 0.0
        reject = [x for x in range(k + 1) if binomtest(x, k, 0.5).pvalue <= ALPHA]
        return float(sum(binom.pmf(x, k, LARGE_A12) for x in reject))
    if test == "fisher-exact":
        from statsmodels.stats.power import NormalIndPower
        from statsmodels.stats.proportion import proportion_effectsize
        effect = abs(proportion_effectsize(*LARGE_RATES))
        return float(NormalIndPower().power(effect_size=effect, nobs1=n, alpha=ALPHA, ratio=m / n))
    if n + m < 3:
        return 0.0
    from statsmodels.stats.power import TTestIndPower
    are = 3.0 / math.pi
    return float(TTestIndPower().power(effect_size=LARGE_D, nobs1=max(n * are, 1.01), alpha=ALPHA, ratio=m / n))


def null_wording(p_holm: float, runs: int, reference_runs: int, power: float, alpha: float = ALPHA) -> str:
    """How a test that did not reject is worded: never "no better", but what was not detected with
    how many runs, and how likely a large effect would have been detected."""
    if math.isfinite(p_holm) and p_holm <= alpha:
        return "significant"
    if not math.isfinite(power):
        return f"not testable with {runs} against {reference_runs} runs"
    return (f"not detected with {runs} against {reference_runs} runs (power for a large effect, A12 = 0.71: "
            f"{power:.0%})")


def gap_test(gaps: np.ndarray, reference_gaps: np.ndarray, deterministic: tuple[bool, bool] = (False, False),
             rng: np.random.Generator | None = None) -> dict[str, object]:
    """The test of two samples of final gaps that fits them (see the module docstring)."""
    from scipy.stats import binomtest, mannwhitneyu, permutation_test
    effect = a12(gaps, reference_gaps)
    for single, other, flip in ((gaps, reference_gaps, False), (reference_gaps, gaps, True)):
        if len(single) == 1 and deterministic[1 if flip else 0] and len(other) > 1:
            below, above = int((other < single[0]).sum()), int((other > single[0]).sum())
            p = binomtest(below, below + above, 0.5).pvalue if below + above else 1.0
            # statistic: the runs in which the solver beats the other side (A12's numerator, ties dropped)
            return dict(test="sign", statistic=float(below if flip else above), p=float(p), effect=effect,
                        method="exact")
    if len(gaps) == 1 and len(reference_gaps) == 1:
        return dict(test="mann-whitney-u", statistic=math.nan, p=math.nan, effect=effect,
                    method="none: one run against one run")
    if np.array_equal(np.unique(gaps), np.unique(reference_gaps)) and len(np.unique(gaps)) == 1:
        return dict(test="mann-whitney-u", statistic=len(gaps) * len(reference_gaps) / 2.0, p=1.0, effect=effect,
                    method="exact")  # every run equal: every split gives the same U
    if min(len(gaps), len(reference_gaps)) >= ASYMPTOTIC_FROM:
        result = mannwhitneyu(gaps, reference_gaps, alternative="two-sided", method="asymptotic")
        return dict(test="mann-whitney-u", statistic=float(result.statistic), p=float(result.pvalue),
                    effect=effect, method="asymptotic")
    finite = np.concatenate([gaps, reference_gaps])
    finite = np.where(np.isfinite(finite), finite, np.finfo(float).max)  # inf (failed) ranks last, ties kept
    x, y = finite[:len(gaps)], finite[len(gaps):]

    def u_statistic(a: np.ndarray, b: np.ndarray, axis: int) -> np.ndarray:
        a, b = np.moveaxis(a, axis, -1)[..., :, None], np.moveaxis(b, axis, -1)[..., None, :]
        return (a > b).sum(axis=(-2, -1)) + 0.5 * (a == b).sum(axis=(-2, -1))
    if min(len(x), len(y)) == 1:  # every split of one run against n, enumerated: the least p is 2/(n+1) or so
        pooled = np.concatenate([x, y])
        single_first = len(x) == 1
        us = np.array([u_statistic(pooled[k:k + 1], np.delete(pooled, k), axis=0) for k in range(len(pooled))])
        if not single_first:
            us = (len(pooled) - 1) - us  # U of the n-sample against the single run
        centre = (len(pooled) - 1) / 2.0
        observed = us[0] if single_first else us[-1]
        return dict(test="mann-whitney-u", statistic=float(observed),
                    p=float(np.mean(np.abs(us - centre) >= abs(observed - centre) - 1e-12)), effect=effect,
                    method="exact")
    splits = math.comb(len(x) + len(y), len(x))
    result = permutation_test((x, y), u_statistic, permutation_type="independent", vectorized=True,
                              n_resamples=9_999, alternative="two-sided",
                              rng=rng if rng is not None else np.random.default_rng(0))
    return dict(test="mann-whitney-u", statistic=float(result.statistic), p=float(result.pvalue), effect=effect,
                method="exact" if splits <= 9_999 else "permutation")


def compare_samples(gaps: np.ndarray, wins: np.ndarray, reference_gaps: np.ndarray,
                    reference_wins: np.ndarray, deterministic: tuple[bool, bool] = (False, False),
                    rng: np.random.Generator | None = None,
                    measures: tuple[str, str] = ("gap", "success")) -> list[dict[str, object]]:
    """The two tests of one solver's runs against the reference's runs (before Holm): the test of
    the final values that fits the samples (:func:`gap_test`; NaN, an infeasible or failed run,
    ranks last) and Fisher's exact test of the binary outcome (success, or feasibility where no
    optimum is known: ``measures``). Each row says the least p-value its sizes allow and its power
    for a large effect. ``deterministic`` says of (solver, reference) whether one run is its whole
    distribution."""
    from scipy.stats import fisher_exact
    gaps = np.where(np.isnan(gaps), np.inf, np.asarray(gaps, dtype=float))
    reference_gaps = np.where(np.isnan(reference_gaps), np.inf, np.asarray(reference_gaps, dtype=float))
    wins, reference_wins = np.asarray(wins, dtype=bool), np.asarray(reference_wins, dtype=bool)
    n, m = len(gaps), len(reference_gaps)
    rows = []
    if n and m:
        row = gap_test(gaps, reference_gaps, deterministic, rng)
        usable = None
        if row["test"] == "sign":
            single, other = (gaps, reference_gaps) if n == 1 and deterministic[0] else (reference_gaps, gaps)
            usable = int((other != single[0]).sum())
        sizes = (n, m) if row["test"] != "sign" else (1, max(n, m))
        rows.append(dict(row, measure=measures[0], min_p=least_p(str(row["test"]), str(row["method"]), *sizes, usable),
                         power=power_large(str(row["test"]), *sizes, usable)))
    table = [[int(wins.sum()), len(wins) - int(wins.sum())],
             [int(reference_wins.sum()), len(reference_wins) - int(reference_wins.sum())]]
    odds, p = fisher_exact(table)
    rows.append(dict(test="fisher-exact", measure=measures[1], statistic=float(odds), p=float(p),
                     effect=float(wins.mean() - reference_wins.mean()) if n and m else math.nan, method="exact",
                     min_p=least_p("fisher-exact", "exact", n, m), power=power_large("fisher-exact", n, m)))
    return rows


def cell_stream(instance: str, model: str, solver: str, reference: str) -> np.random.Generator:
    """The permutation test's stream of one cell, seeded from its names: a table recomputes exactly."""
    return np.random.default_rng(zlib.crc32(f"{instance}/{model}/{solver}/{reference}".encode("utf-8", "replace")))


def _deterministic(label: str) -> bool:
    """Whether a solver's one run is its whole distribution (a registered deterministic heuristic)."""
    from allocbench.solvers import registered
    spec = registered(label)
    return spec is not None and spec.deterministic


def cell_tests(results: pd.DataFrame, reference: str = "paper-de") -> pd.DataFrame:
    """Every heuristic against ``reference`` in every instance x model where both ran (tests.csv).

    With a proven optimum: the final gaps and the successes. Without one there is no gap and no
    success to test, so the tests are of what is known: the final costs (an infeasible run ranks
    last; a maximised cost is tested negated, so that lower is better throughout) and the feasible runs."""
    from allocbench.analysis.metrics import flags, sense_of
    ran = results[(results["kind"] == "heuristic") & (results["status"] != "skipped")]
    rows = []
    for (name, model), cell in ran.groupby(["instance", "model"], sort=True):
        base = cell[cell["solver"] == reference]
        if base.empty:
            continue
        proven = bool(np.isfinite(cell["optimum"].astype(float)).all())
        value, outcome = ("gap", "success") if proven else ("cost", "feasible")
        # a gap is smaller the better in either sense; a maximised cost (a prize) is tested negated
        sign = 1.0 if proven else sense_of(cell["problem"].iloc[0])

        def sample(runs: pd.DataFrame) -> tuple[np.ndarray, np.ndarray]:
            values = sign * runs[value].to_numpy(float, na_value=np.nan)
            values = np.where(flags(runs["feasible"]), values, np.nan)  # an infeasible run ranks last
            return values, flags(runs[outcome])
        base_values, base_wins = sample(base)
        for solver, runs in cell.groupby("solver", sort=True):
            if solver == reference:
                continue
            rng = cell_stream(str(name), str(model), str(solver), reference)
            values, wins = sample(runs)
            for test in compare_samples(values, wins, base_values, base_wins,
                                        (_deterministic(solver), _deterministic(reference)), rng, (value, outcome)):
                rows.append(dict(instance=name, model=model, solver=solver, reference=reference, **test,
                                 runs=len(runs), reference_runs=len(base)))
    frame = pd.DataFrame(rows, columns=[c for c in TEST_COLUMNS if c != "p_holm"])
    frame.insert(TEST_COLUMNS.index("p_holm"), "p_holm", holm(frame["p"].to_numpy(float)) if len(frame) else [])
    return frame[TEST_COLUMNS]
