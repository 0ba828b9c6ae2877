"""Figures of anytime performance (cocopp-style ECDFs, ERT against n, log-gap convergence bands,
performance profiles, a critical-difference diagram), drawn from :mod:`allocbench.analysis.profiles` results."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from allocbench.analysis.profiles import GAP_FLOOR, Band, EcdfPanel, RankTest
from allocbench.report.plots import _pyplot, plain, save_figure, solver_color

DPI = 150


def palette(solvers: list[str]) -> dict[str, str]:
    """One colour per solver, keyed by its name (:func:`solver_color`)."""
    return {s: solver_color(s) for s in solvers}


def _colors(solvers: list[str], colors: dict[str, str] | None) -> dict[str, str]:
    return colors if colors is not None and all(s in colors for s in solvers) else palette(solvers)


def _save(fig, path: Path, tight: bool = False) -> None:
    save_figure(fig, path, None if tight else (0.12, 0.97, 0.88, 0.13), dpi=DPI)


def _legend_outside(ax, fontsize: float = 6) -> None:
    """The legend beside the axes, never over the data."""
    ax.legend(fontsize=fontsize, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0, frameon=False)


def _ecdf_axes(ax, panel: EcdfPanel, colors: dict[str, str], legend: bool) -> None:
    top = max([b for b in panel.budget.values() if np.isfinite(b)] + [10.0])
    start = min([float(x[0]) for x, _ in panel.curves.values() if x.size] + [1.0])
    for solver, (x, y) in sorted(panel.curves.items()):
        end = panel.budget[solver]
        xs = np.concatenate([[start], x, [max(end, start)]])
        ys = np.concatenate([[0.0], y, [y[-1] if y.size else 0.0]])
        ax.step(xs, ys, where="post", color=colors[solver], lw=1.4, label=solver)
        ax.plot([max(end, start)], [ys[-1]], marker="x", color=colors[solver], ms=6)  # the end of its budget
    ax.set_xscale("log")
    ax.set_xlim(start * 0.7, top * 1.3)
    ax.set_ylim(-0.02, 1.02)
    ax.set_title(plain(f"{panel.title} ({panel.cells} instance x models)"), fontsize=8)
    ax.set_xlabel("cost evaluations / dimension (log; sizes are mixed)" if panel.per_dimension
                  else "cost evaluations (log)", fontsize=7)
    ax.set_ylabel("fraction of (run, target) pairs reached", fontsize=7)
    ax.grid(alpha=0.3, lw=0.5)
    ax.tick_params(labelsize=6)
    if legend:
        _legend_outside(ax)


def ecdf(panel: EcdfPanel, path: Path, colors: dict[str, str] | None = None) -> None:
    """The suite-wide ECDF over the gap targets 1e-1 ... 1e-8 and optimal (cocopp's headline plot)."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    _ecdf_axes(ax, panel, _colors(list(panel.curves), colors), legend=True)
    ax.set_title(f"ECDF over relative-gap targets 1e-1 ... 1e-8 and optimal\n{plain(panel.title)} "
                 f"({panel.cells} instance x models)", fontsize=8)
    _save(fig, path, tight=True)


def ecdf_grid(panels: list[EcdfPanel], path: Path, colors: dict[str, str] | None = None) -> None:
    """One ECDF panel per source and size."""
    plt = _pyplot()
    cols = min(3, len(panels))
    rows = math.ceil(len(panels) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.6 * cols, 2.9 * rows), squeeze=False)
    colors = _colors(sorted({s for p in panels for s in p.curves}), colors)
    for k, panel in enumerate(panels):
        _ecdf_axes(axes[k // cols][k % cols], panel, colors, legend=True)
    for k in range(len(panels), rows * cols):
        axes[k // cols][k % cols].axis("off")
    _save(fig, path, tight=True)


def ert_against_n(ert: pd.DataFrame, source: str, path: Path, targets: list[str],
                  colors: dict[str, str] | None = None) -> None:
    """ERT (log) against n per solver, one panel per target, with bootstrap 95% intervals; a target a
    solver never reached is drawn as a hollow triangle on the top edge, labelled in the legend."""
    plt = _pyplot()
    mine = ert[ert["source"] == source]
    targets = [t for t in targets if t in set(mine["target"])]
    fig, axes = plt.subplots(1, len(targets), figsize=(3.3 * len(targets), 3.2), squeeze=False)
    colors = _colors(sorted(set(mine["solver"])), colors)
    finite = mine.loc[np.isfinite(mine["ert"]), ["ert", "ci_high"]].to_numpy(float)
    finite = finite[np.isfinite(finite)]
    top = float(finite.max()) * 3 if finite.size else 10.0
    bottom = max(0.5, float(finite.min()) / 3) if finite.size else 0.5
    sizes = sorted(set(mine["n_uavs"]))
    for ax, target in zip(axes[0], targets):
        for solver, rows in mine[mine["target"] == target].groupby("solver", sort=True):
            rows = rows.sort_values("n_uavs")
            ok = np.isfinite(rows["ert"].to_numpy(float))
            n = rows["n_uavs"].to_numpy(float)
            ert_v = rows["ert"].to_numpy(float)
            low = rows["ci_low"].to_numpy(float)
            high = np.minimum(rows["ci_high"].to_numpy(float), top)
            ax.errorbar(n[ok], ert_v[ok], yerr=[ert_v[ok] - low[ok], high[ok] - ert_v[ok]], marker="o", ms=4,
                        capsize=3, lw=1.2, color=colors[solver], label=solver)
            if (~ok).any():
                ax.plot(n[~ok], np.full((~ok).sum(), top / 1.15), marker="^", ls="none", mfc="none",
                        color=colors[solver], ms=7, label=f"{solver}: never reached")
        ax.set_yscale("log")
        ax.set_ylim(bottom, top)
        ax.set_xticks(sizes)
        ax.set_title(plain(f"{source}: target {target}"), fontsize=8)
        ax.set_xlabel("n (UAVs = tasks)", fontsize=7)
        ax.set_ylabel("ERT (cost evaluations, log)", fontsize=7)
        ax.grid(alpha=0.3, lw=0.5)
        ax.tick_params(labelsize=6)
        _legend_outside(ax, 5.5)
    _save(fig, path, tight=True)


def gap_convergence(bands: dict[str, Band], path: Path, title: str, colors: dict[str, str] | None = None) -> None:
    """Best-so-far relative gap (log) against evaluations (log): per solver the median over its runs
    (line) and the interquartile band; the floor is the optimum."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.0, 4.0))
    colors = _colors(list(bands), colors)
    for solver, band in sorted(bands.items()):
        within = band.evals <= band.spend  # a curve ends where its runs' budget did
        shown = np.isfinite(band.median) & within
        label = f"{solver} (median of {band.runs}, quartiles shaded)"
        if not (np.isfinite(band.q25) & within).any():  # no feasible run: named, not drawn empty
            ax.plot([], [], color=colors[solver], lw=0, marker="x", label=f"{solver}: no feasible run in {band.runs}")
            continue
        if not shown.any():
            label = f"{solver} (median of {band.runs}: no feasible result; best quartile shaded)"
        ax.plot(band.evals[shown], band.median[shown], color=colors[solver], lw=1.6, label=label,
                marker="o" if shown.sum() == 1 else None)
        upper = np.where(np.isfinite(band.q75) & within, band.q75, np.nan)
        lower = np.where(np.isfinite(band.q25) & within, band.q25, np.nan)
        ax.fill_between(band.evals, lower, upper, color=colors[solver], alpha=0.18, lw=0)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_ylim(GAP_FLOOR / 3, None)
    ax.axhline(GAP_FLOOR, color="black", ls="--", lw=0.8)
    ax.annotate("optimal (gap <= 1e-9 drawn at 1e-10)", (1, GAP_FLOOR), textcoords="offset points",
                xytext=(3, 3), fontsize=6)
    ax.set_title(plain(title), fontsize=9)
    ax.set_xlabel("cost evaluations (log)", fontsize=8)
    ax.set_ylabel("best-so-far relative gap to the proven optimum (log)", fontsize=8)
    ax.grid(alpha=0.3, lw=0.5)
    ax.tick_params(labelsize=7)
    _legend_outside(ax)
    _save(fig, path, tight=True)


def performance_profiles(curves: dict[str, dict[str, tuple[np.ndarray, np.ndarray]]], cells: int, path: Path,
                         colors: dict[str, str] | None = None) -> None:
    """Dolan-More profiles: per measure, the share of instance x models on which a solver is within a
    factor tau of the best solver there."""
    plt = _pyplot()
    fig, axes = plt.subplots(1, len(curves), figsize=(3.6 * len(curves), 3.3), squeeze=False)
    colors = _colors(sorted({s for c in curves.values() for s in c}), colors)
    for ax, (measure, by_solver) in zip(axes[0], curves.items()):
        finite = [float(x.max()) for x, _ in by_solver.values() if x.size]
        right = max(finite + [1.0]) * 1.5 if max(finite + [1.0]) > 1 else 2.0
        for solver, (x, y) in sorted(by_solver.items()):
            xs = np.concatenate([[1.0], x, [right]])
            ys = np.concatenate([[0.0], y, [y[-1] if y.size else 0.0]])
            ax.step(xs, ys, where="post", color=colors[solver], lw=1.4, label=solver)
        log = right > 10  # a narrow range of ratios reads better on a linear axis
        if log:
            ax.set_xscale("log")
        ax.set_xlim(1, right)
        ax.set_ylim(-0.02, 1.02)
        ax.set_title(f"performance profile: {measure}\n({cells} instance x models)", fontsize=8)
        ax.set_xlabel("tau: within this factor of the best solver" + (" (log)" if log else ""), fontsize=7)
        ax.set_ylabel("fraction of instance x models", fontsize=7)
        ax.grid(alpha=0.3, lw=0.5)
        ax.tick_params(labelsize=6)
        _legend_outside(ax)
    _save(fig, path, tight=True)


def critical_difference(test: RankTest, path: Path, colors: dict[str, str] | None = None) -> None:
    """Demsar's critical-difference diagram (scikit-posthocs): mean ranks, with solvers joined by a bar
    when Nemenyi's test does not separate them at alpha = 0.05."""
    import scikit_posthocs as sp
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 1.4 + 0.3 * len(test.solvers)))
    sp.critical_difference_diagram(pd.Series(test.mean_ranks), test.nemenyi_p, ax=ax, alpha=0.05,
                                   color_palette=_colors(test.solvers, colors))
    ax.set_title(f"mean rank (1 = smallest mean final gap) over {test.blocks} instance x models\n"
                 f"Friedman p = {test.p:.3g}; a bar joins solvers Nemenyi does not separate at alpha = 0.05",
                 fontsize=8)
    _save(fig, path, tight=True)
