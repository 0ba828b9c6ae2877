"""The ``bottleneck`` family: the one-to-one assignments of lap; minimise the longest single flight,
and among those the total, so the optimum is unique in value. ``cost`` is the longest flight,
``total`` the sum."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from allocbench.core.family import Checked, Family, ProblemData, Verdict
from allocbench.families.lap import OneToOneEvaluator, check_one_to_one, unreachable
from allocbench.families.lap import from_arrays as one_to_one_data


def from_arrays(costs: Any, weights: Any = None, capacities: Any = None) -> ProblemData:
    """bottleneck's data: a validated cost matrix with a complete assignment, as lap's."""
    return one_to_one_data(costs, weights, capacities, "bottleneck")


def check(data: ProblemData, entries: Sequence[Any]) -> Checked:
    """The longest flight of a one-to-one assignment, its total beside it (no solver code)."""
    return check_one_to_one(data, entries, peak=True)


def certify(data: ProblemData, assignment: tuple[int | None, ...], cost: float, kind: str, status: str,
            multipliers: Sequence[float] = ()) -> Verdict:
    """The threshold certificate (Koenig cover below the longest flight, dual certificate at it)."""
    from allocbench.certify.family_evidence import certify_bottleneck
    evidence = certify_bottleneck(data.costs, assignment)
    return Verdict(evidence.proven, evidence.message)


def proof_holds(data: ProblemData, assignment: tuple[int | None, ...], cost: float, kind: str,
                status: str) -> bool:
    """The threshold certificate, recomputed on the harness's own data."""
    from allocbench.certify.family_evidence import certify_bottleneck
    return bool(certify_bottleneck(data.costs, assignment).proven)


FAMILY = Family(
    name="bottleneck", per_task=False, default_exact="bottleneck-threshold", cost_words="longest flight",
    ties_by_total=True, shown=(("total", "total flight length"),),
    evidence="a threshold certificate (bottleneck)",
    summary=("The same one-to-one assignments as lap; the cost is the longest single flight (the time until "
             "the last UAV arrives when all fly at once), ties broken by the least total. An optimum is "
             "**proven** by the threshold certificate: a set of rows and columns covering every pair "
             "shorter than the longest flight with fewer lines than pairs to serve (Koenig: no complete "
             "assignment is shorter), and the dual certificate of the least total among the pairs no "
             "longer; both checked without any solver. The MILPs (min-max, then least total) cross-check it."),
    from_arrays=from_arrays,
    from_instance=lambda instance, costs, model: ProblemData("bottleneck", costs),
    check=check, evaluator=lambda data, costs: OneToOneEvaluator(costs, peak=True),
    certify=certify, proof_holds=proof_holds, unreachable=unreachable)
