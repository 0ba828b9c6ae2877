"""The parent's audit of every stored run before a report uses it: its cost recomputed from the
harness's own data, its proof re-derived there, and its counts held to what the harness can count.
Nothing a worker sent is believed on its word (a solver may have changed its own process)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from allocbench.core.family import DEFAULT_FAMILY, get_family


def rescore(records: list[dict[str, Any]], matrices: dict[tuple[str, str], np.ndarray],
            data: dict[tuple[str, str], Any] | None = None) -> list[str]:
    """Recompute every stored run's cost from the harness's own data (in place): the family's
    objective, checked independently (:func:`allocbench.families.check_solution`); a stored cost
    that is not its assignment's cost is replaced, its proof dropped, and reported. Every claimed
    proof is recomputed too (:func:`proof_holds`); one that does not hold is dropped and reported."""
    from allocbench.families import ProblemData, check_solution  # the harness's data, not the worker's
    problems: list[str] = []
    verdicts: dict[tuple[Any, ...], bool] = {}
    for r in records:
        costs = matrices.get((r["instance"], r["model"]))
        if costs is None or not r.get("assignment"):
            continue
        family = (data or {}).get((r["instance"], r["model"])) or ProblemData(DEFAULT_FAMILY, costs)
        try:
            assignment = tuple(None if j is None else int(j) for j in r["assignment"])
            value = check_solution(family, assignment).cost
        except (TypeError, ValueError, IndexError):
            value = math.nan
        stored = r["cost"]
        if not (math.isfinite(value) and math.isfinite(stored) and abs(value - stored) <= 1e-9 * max(1.0, abs(value))
                or (not math.isfinite(value) and not math.isfinite(stored))):
            problems.append(f"{r['instance']} / {r['model']}: the stored cost {stored!r} of a {r['solver']} run is "
                            f"not the cost of its assignment ({value!r}); the run was not trusted")
            r["cost"], r["proven"] = (value if math.isfinite(value) else math.inf), False
            r["status"] = r["status"] if math.isfinite(value) else "error"
        if r["kind"] == "heuristic" and (why := count_inconsistency(r)):
            problems.append(f"{r['instance']} / {r['model']}: a {r['solver']} run (seed {r['seed']}) was not counted "
                            f"as the harness counts: {why}; the run was not trusted")
            r["cost"], r["proven"], r["status"] = math.inf, False, "error"
            r["message"] = f"its evaluation count or history was tampered with: {why}"
            continue
        if r["proven"] and not proof_holds(family, r, verdicts):
            problems.append(f"{r['instance']} / {r['model']}: a {r['solver']} run claims a proven optimum "
                            f"{stored!r}, but the proof recomputed by the harness on its own data does not hold; "
                            "the proof was dropped")
            r["proven"] = False
    return problems


def count_inconsistency(record: dict[str, Any]) -> str:
    """What is impossible in a heuristic run's counts as the harness keeps them ('' when nothing):
    more evaluations than the budget, the best found after the last evaluation, or a history whose
    evaluations go back or whose best-so-far rises (falls, for a maximised cost). (A solver reaches
    its problem's log; this is what the parent can check of it.)"""
    nfe, best_at = int(record.get("nfe") or 0), int(record.get("nfe_to_best") or 0)
    budget = record.get("budget")
    if budget is not None and nfe > int(budget):
        return f"{nfe} evaluations against a budget of {int(budget)}"
    if best_at > nfe:
        return f"its best was found at evaluation {best_at}, after its last ({nfe})"
    history = record.get("history") or []
    try:
        points = [(float(p[0]), float(p[1])) for p in history]
    except (TypeError, ValueError, IndexError):
        return "its history is not a list of (evaluations, best) points"
    sense = get_family(record.get("problem") or DEFAULT_FAMILY).sense  # -1: a maximised cost never falls
    for (e0, b0), (e1, b1) in zip(points, points[1:]):
        if e1 < e0:
            return f"its history goes back from evaluation {e0:g} to {e1:g}"
        if sense * b1 > sense * b0 + 1e-9 * max(1.0, abs(b0)):
            return f"its best-so-far {'rises' if sense > 0 else 'falls'} from {b0!r} to {b1!r} at evaluation {e1:g}"
    if points and points[-1][0] > nfe + 1e-6 * max(1, nfe):  # fractional charges are summed in floating point
        return f"its history reaches evaluation {points[-1][0]:g}, past its count ({nfe})"
    return ""


def proof_holds(family: Any, record: dict[str, Any], verdicts: dict[tuple[Any, ...], bool]) -> bool:
    """Whether a run's claimed proof holds on the harness's own data, recomputed here and not taken
    from the worker (a solver may have patched the certificate inside its process): the dual
    certificate (lap), the threshold certificate (bottleneck), or for gap the certified LP bound,
    rounded up for integral costs (a zero-gap engine claim is held to agreement between engines by :func:`optima`)."""
    assignment = tuple(None if j is None else int(j) for j in record["assignment"])
    key = (record["instance"], record["model"], assignment, record["kind"], record["status"])
    if key not in verdicts:
        verdicts[key] = bool(get_family(family.family).proof_holds(family, assignment, record["cost"],
                                                                   record["kind"], record["status"]))
    return verdicts[key]
