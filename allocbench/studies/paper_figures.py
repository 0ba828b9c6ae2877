"""The paper's figures against this sweep: the reference rows, the published solutions re-scored, and
the fast model's error against the exact one."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from allocbench.analysis.metrics import optimal_assignment, relative_gap
from allocbench.core.family import get_family
from allocbench.instances.instance_file import Instance
from allocbench.solvers.base import assignment_cost


def reference_rows(instances: dict[str, Instance], results: pd.DataFrame, summary: pd.DataFrame,
                   matrices: dict[tuple[str, str], np.ndarray], heuristic: str = "paper-de") -> pd.DataFrame:
    """The paper's figures beside the proven optimum and our own runs of ``heuristic``."""
    rows = []
    for name, inst in sorted(instances.items()):
        for ref in inst.paper_references:
            cell = summary[(summary["instance"] == name) & (summary["model"] == ref.model)
                           & (summary["solver"] == heuristic)]
            runs = results[(results["instance"] == name) & (results["model"] == ref.model)
                           & (results["solver"] == heuristic)]
            optimum = float(summary.loc[(summary["instance"] == name) & (summary["model"] == ref.model),
                                        "optimum"].min()) if (name, ref.model) in matrices else math.nan
            # the paper prints 4 decimals: a figure within 5e-5 of the optimum "is" the optimum
            paper_success = (sum(abs(v - optimum) <= 5e-5 for v in ref.values) / len(ref.values)
                             if ref.values and math.isfinite(optimum) else math.nan)
            paper_below = (sum(v < optimum - 5e-5 for v in ref.values) / len(ref.values)
                           if ref.values and math.isfinite(optimum) else math.nan)
            rows.append(dict(
                instance=name, model=ref.model, source=ref.source, optimum=optimum,
                paper_best=ref.best, paper_mean=ref.mean, paper_worst=ref.worst, paper_runs=ref.runs,
                paper_best_gap=relative_gap(ref.best, optimum) if ref.best is not None else math.nan,
                paper_best_below_optimum=bool(ref.best is not None and math.isfinite(optimum)
                                              and ref.best < optimum * (1 - 1e-9)),
                paper_success_rate=paper_success, paper_below_optimum_rate=paper_below,
                ours_runs=len(runs),
                ours_success_rate=float(cell["success_rate"].iloc[0]) if len(cell) else math.nan,
                ours_ci_low=float(cell["success_ci_low"].iloc[0]) if len(cell) else math.nan,
                ours_ci_high=float(cell["success_ci_high"].iloc[0]) if len(cell) else math.nan,
                ours_best=float(runs["cost"].min()) if len(runs) else math.nan,
                ours_mean=float(runs["cost"].mean()) if len(runs) else math.nan,
                ours_worst=float(runs["cost"].max()) if len(runs) else math.nan,
                ours_seconds=float(runs["seconds"].mean()) if len(runs) else math.nan,
                ours_gap_mean=float(cell["gap_mean"].iloc[0]) if len(cell) else math.nan,
                ours_gap_max=float(cell["gap_max"].iloc[0]) if len(cell) else math.nan))
    return pd.DataFrame(rows)


def rescored_solutions(instances: dict[str, Instance], matrices: dict[tuple[str, str], np.ndarray]) -> pd.DataFrame:
    """Each reported solution re-scored under every model we built for its instance, with the
    zones each of its flights enters (the design's crossing test)."""
    from allocbench.geometry.straight import crossing_counts, euclidean_matrix
    rows = []
    for name, inst in sorted(instances.items()):
        for ref in inst.paper_references:
            if ref.solution is None:
                continue
            assignment = tuple(None if t is None else t - 1 for t in ref.solution)
            pairs = [(i, j) for i, j in enumerate(assignment) if j is not None]
            crossings, entered, implied = [], 0, None
            if not inst.is_matrix and inst.n_zones:
                counts = crossing_counts(inst.uavs, inst.tasks, inst.zone_centers, inst.zone_radii)
                crossings = [f"UAV {i + 1} to task {j + 1} ({counts[i, j]})" for i, j in pairs if counts[i, j]]
                entered = int(sum(counts[i, j] for i, j in pairs))
                radii = inst.zone_radii
                if ref.best is not None and np.allclose(radii, radii[0]):
                    straight = assignment_cost(euclidean_matrix(inst.uavs, inst.tasks), assignment)
                    ratio = (ref.best - straight) / ((math.pi - 2) * radii[0])
                    implied = int(round(ratio)) if abs(ratio - round(ratio)) < 1e-3 else None
            for model in ("euclidean", "fast", "exact", "matrix"):
                costs = matrices.get((name, model))
                if costs is None:
                    continue
                value = assignment_cost(costs, assignment)
                matches = None if ref.best is None else bool(abs(value - ref.best) <= 1e-4 + 1e-8 * abs(ref.best))
                rows.append(dict(instance=name, source=ref.source,
                                 solution=" ".join("-" if t is None else str(t) for t in ref.solution),
                                 model=model, reported_model=ref.model, rescored=value, reported=ref.best,
                                 matches=matches, flights_entering_zones="; ".join(crossings) or "none",
                                 zone_entries=entered, implied_entries=implied))
    return pd.DataFrame(rows)


def model_error(instances: dict[str, Instance], results: pd.DataFrame,
                matrices: dict[tuple[str, str], np.ndarray]) -> pd.DataFrame:
    """How much the paper's fast model misleads the allocation, measured in exact flight length."""
    rows = []
    for name, inst in sorted(instances.items()):
        if inst.is_matrix or inst.n_zones == 0 or not get_family(inst.problem).paper:
            continue
        fast, exact = matrices.get((name, "fast")), matrices.get((name, "exact"))
        fast_assign = optimal_assignment(results, name, "fast")
        exact_assign = optimal_assignment(results, name, "exact")
        if fast is None or exact is None or fast_assign is None or exact_assign is None:
            continue
        exact_of_fast = assignment_cost(exact, fast_assign)
        exact_opt = assignment_cost(exact, exact_assign)
        fast_opt = assignment_cost(fast, fast_assign)
        reached = np.isfinite(exact)
        rows.append(dict(instance=name, n_zones=inst.n_zones, exact_optimum=exact_opt, fast_optimum=fast_opt,
                         exact_cost_of_fast_choice=exact_of_fast,
                         allocation_loss=relative_gap(exact_of_fast, exact_opt),
                         different_assignment=fast_assign != exact_assign,
                         fast_inflation=relative_gap(fast_opt, exact_opt),
                         pairs_fast_over_exact=float(np.mean(fast[reached] > exact[reached] + 1e-9))))
    return pd.DataFrame(rows)
