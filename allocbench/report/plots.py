"""Figures: allocation maps with flown paths (the paper's Fig. 6), line plots, and the shared figure writer."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from allocbench.instances.instance_file import Instance


def _pyplot():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


#: one colour per UAV on a map (matplotlib's tab10, then tab20's lighter tones)
UAV_COLORS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22",
              "#17becf", "#aec7e8", "#ffbb78", "#98df8a", "#ff9896", "#c5b0d5", "#c49c94", "#f7b6d2", "#c7c7c7",
              "#dbdb8d", "#9edae5")


def allocation_map(instance: Instance, assignment: tuple[int | None, ...], model: str, path: Path,
                   title: str = "") -> None:
    """UAVs, tasks, zones and the flown paths of ``assignment`` (exact paths around the zones), one
    colour per UAV: its flight (lap, bottleneck), its flights to each of its tasks (gap) or its tour
    (routing). The title is wrapped, never cut."""
    import textwrap

    from allocbench.geometry.shortest_paths import Arc, ZoneGraph
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 5.6))
    graph = ZoneGraph(instance.zone_centers, instance.zone_radii) if model == "exact" else None
    for (cx, cy), r in zip(instance.zone_centers, instance.zone_radii):
        ax.add_patch(plt.Circle((cx, cy), r, color="tab:red", alpha=0.25, lw=0))
        ax.add_patch(plt.Circle((cx, cy), r, color="tab:red", fill=False, lw=0.8))
    for uav, start, end in uav_flights(instance, assignment):
        pieces = graph.path(start, end) if graph is not None else None
        if pieces is None:
            points = np.array([start, end])
        else:
            points = np.concatenate([p.points() if isinstance(p, Arc) else np.array([p.start, p.end])
                                     for p in pieces])
        ax.plot(points[:, 0], points[:, 1], color=UAV_COLORS[uav % len(UAV_COLORS)], lw=1.0, alpha=0.85)
    ax.scatter(instance.uavs[:, 0], instance.uavs[:, 1], marker="^", color="black", s=22, label="UAV", zorder=3)
    ax.scatter(instance.tasks[:, 0], instance.tasks[:, 1], marker="s", color="tab:green", s=18, label="task", zorder=3)
    if len(instance.uavs) + len(instance.tasks) <= 80:  # numbered as in the paper's Fig. 6 (1-based)
        for k, (x, y) in enumerate(instance.uavs):
            ax.annotate(f"U{k + 1}", (x, y), textcoords="offset points", xytext=(3, 3), fontsize=6)
        for k, (x, y) in enumerate(instance.tasks):
            ax.annotate(f"T{k + 1}", (x, y), textcoords="offset points", xytext=(3, -8), fontsize=6,
                        color="tab:green")
    ax.set_aspect("equal", adjustable="datalim")
    paths = "exact paths around the zones" if model == "exact" else "straight flights"
    text = plain(title or f"{instance.name}: optimal allocation under the {model} model ({paths})", limit=400)
    ax.set_title("\n".join(textwrap.wrap(text, 70)), fontsize=8)
    ax.set_xlabel("x (distance units of the instance)", fontsize=8)
    ax.set_ylabel("y (distance units of the instance)", fontsize=8)
    ax.legend(loc="best", fontsize=7)
    ax.tick_params(labelsize=7)
    save_figure(fig, path, margins=(0.1, 0.98, 0.86, 0.1))


def uav_flights(instance: Instance, assignment: tuple[int | None, ...]) -> list[tuple[int, Any, Any]]:
    """(UAV, start, end) of every flight of a solution: UAV i to its task (lap, bottleneck); the UAV of
    each task to it (gap, whose assignment holds the UAV of each task); for routing each leg of each
    tour (None or -1 separates the tours), back to the base unless the tours are open."""
    from allocbench.core.family import get_family
    if get_family(instance.problem).per_task:  # the UAV of each task (gap)
        return [(int(i), instance.uavs[int(i)], instance.tasks[j]) for j, i in enumerate(assignment)
                if i is not None and 0 <= int(i) < len(instance.uavs)]
    if instance.problem != "routing":
        return [(i, instance.uavs[i], instance.tasks[j]) for i, j in enumerate(assignment) if j is not None]
    out, uav, points = [], 0, [instance.uavs[0]]
    for entry in list(assignment) + [None]:
        if entry is not None and entry >= 0:
            points.append(instance.tasks[entry])
            continue
        if uav < len(instance.uavs):
            if len(points) > 1 and not instance.extra.get("open", False):
                points.append(instance.uavs[uav])
            out += [(uav, a, b) for a, b in zip(points[:-1], points[1:])]
        uav += 1
        points = [instance.uavs[uav]] if uav < len(instance.uavs) else []
    return out


def flights(instance: Instance, assignment: tuple[int | None, ...]) -> list[tuple[Any, Any]]:
    """The (start, end) points of every flight of a solution (:func:`uav_flights` without the UAV)."""
    return [(start, end) for _, start, end in uav_flights(instance, assignment)]


#: one colour per solver name in every report: the built-in solvers fixed, any other name hashed
#: into matplotlib's tab20 (so a solver keeps its colour from sweep to sweep)
FIXED_COLORS = {
    "paper-de": "#1f77b4", "memetic-de": "#2ca02c", "random-search": "#7f7f7f", "greedy": "#8c564b",
    "regret-greedy": "#e377c2", "gap-tabu": "#d62728", "paper-de[constraints=repair]": "#17becf",
    "paper-de[tie_break=random]": "#aec7e8", "paper-de[donors=include-target]": "#9edae5",
    "paper-de[budget=20100]": "#393b79", "pymoo": "#ff7f0e", "nevergrad": "#9467bd",
    "nevergrad[optimizer=NGOpt]": "#9467bd", "nevergrad[optimizer=DiscreteLenglerOnePlusOne]": "#c5b0d5",
    "deap-ga": "#bcbd22",
}
_TAB20 = ("#1f77b4", "#aec7e8", "#ff7f0e", "#ffbb78", "#2ca02c", "#98df8a", "#d62728", "#ff9896", "#9467bd",
          "#c5b0d5", "#8c564b", "#c49c94", "#e377c2", "#f7b6d2", "#7f7f7f", "#c7c7c7", "#bcbd22", "#dbdb8d",
          "#17becf", "#9edae5")


def solver_color(solver: str) -> str:
    """The colour of a solver name, the same in every figure of every report."""
    import zlib
    return FIXED_COLORS.get(solver) or _TAB20[zlib.crc32(solver.encode("utf-8", "replace")) % len(_TAB20)]


def lines(series: dict[str, tuple[list[Any], list[float]]], path: Path, title: str, xlabel: str, ylabel: str,
          logy: bool = False, logx: bool = False) -> None:
    """Simple labelled line plot (used by the scaling study)."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    floor = None
    if logy:  # a log axis with zeros drawn at a labelled floor below every positive value (no symlog jump)
        positive = [y for _, ys in series.values() for y in ys if y is not None and np.isfinite(y) and y > 0]
        floor = (min(positive) / 10) if positive else 1e-10
        series = {label: (xs, [floor if y is not None and np.isfinite(y) and y <= 0 else y for y in ys])
                  for label, (xs, ys) in series.items()}
    for label, (xs, ys) in series.items():  # a series is a solver: its colour in every report
        ax.plot(xs, ys, marker="o", label=label, color=solver_color(label))
    if logy:
        ax.set_yscale("log")
        ax.axhline(floor, color="black", ls="--", lw=0.8)
        ax.annotate(f"0 (drawn at {floor:.0e})", (0.01, floor), xycoords=("axes fraction", "data"),
                    textcoords="offset points", xytext=(2, 3), fontsize=6)
    if logx:
        ax.set_xscale("log")
    _finish(fig, ax, path, title, xlabel, ylabel)


def plain(text: str, limit: int = 90) -> str:
    """Text from a file shown literally by matplotlib (no mathtext), and not too long for a title."""
    text = text.encode("utf-8", "replace").decode("utf-8").replace("\0", "")
    text = text if len(text) <= limit else text[: limit - 3] + "..."
    return text.replace("$", r"\$")


def _finish(fig, ax, path: Path, title: str, xlabel: str, ylabel: str) -> None:
    ax.set_xlabel(xlabel, fontsize=8)
    ax.set_ylabel(ylabel, fontsize=8)
    ax.set_title(plain(title), fontsize=9)
    ax.tick_params(labelsize=7)
    ax.legend(fontsize=7)
    save_figure(fig, path)


def save_figure(fig, path: Path, margins: tuple[float, float, float, float] | None = (0.12, 0.97, 0.9, 0.13),
                dpi: int = 150) -> None:
    """Write ``fig`` at ``dpi``. Fixed (left, right, top, bottom) margins, or matplotlib's tight layout
    when ``margins`` is None: the tight layout draws the figure twice, which doubles its cost."""
    plt = _pyplot()
    if margins is None:  # the tight box also takes in a legend placed beside the axes
        fig.tight_layout()
        fig.savefig(path, dpi=dpi, bbox_inches="tight")
    else:
        left, right, top, bottom = margins
        fig.subplots_adjust(left=left, right=right, top=top, bottom=bottom)
        fig.savefig(path, dpi=dpi)
    plt.close(fig)
