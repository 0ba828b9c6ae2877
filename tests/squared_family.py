"""A problem family registered from outside the package, as a user would: lap with squared costs.

The objective is sum_i c_{i, sigma(i)}^2 over a one-to-one assignment sigma (penalising long flights
more than short ones). It is built from the public parts (``allocbench.Family``, the one-to-one
check and counted evaluation of ``allocbench.families.lap``), registered with
``allocbench.register_family`` at import, and comes with two solvers of its own, named in sweeps
``squared-lsa`` (registered, exact) and ``squared_family:sampler`` (a callable, counted).
"""

from __future__ import annotations

import numpy as np

import allocbench
import allocbench.solvers
from allocbench.certify.certificate import certify as dual_certificate
from allocbench.families import as_data
from allocbench.families.lap import OneToOneEvaluator, check_one_to_one

NAME = "lap-squared"


def _squared(data: allocbench.ProblemData) -> allocbench.ProblemData:
    return allocbench.ProblemData(NAME, np.square(data.costs))


def check(data, entries):
    """Feasibility from lap's check; the cost is the sum of squared flights, recomputed here."""
    plain = check_one_to_one(data, entries)
    if not plain.feasible:
        return plain
    flights = np.array([data.costs[i, j] for i, j in enumerate(entries) if j is not None])
    total = float(np.sum(flights ** 2))
    return allocbench.Checked(True, total, total)


def certify(data, assignment, cost, kind, status, multipliers=()):
    """LAP's dual certificate on the squared matrix: the squared objective is a lap there."""
    certificate = dual_certificate(np.square(data.costs), assignment)
    return allocbench.Verdict(certificate.proven, f"squared costs: {certificate.message}")


FAMILY = allocbench.register_family(allocbench.Family(
    name=NAME, per_task=False, default_exact="squared-lsa", cost_words="sum of squared flights",
    evidence="a dual certificate on the squared costs (lap-squared)",
    summary="One-to-one assignments as in lap; the cost is the sum of the squared flight lengths. An optimum is "
            "**proven** by lap's dual certificate on the squared matrix.",
    from_arrays=lambda costs, weights=None, capacities=None: allocbench.ProblemData(NAME, as_data(costs).costs),
    from_instance=lambda instance, costs, model: allocbench.ProblemData(NAME, costs),
    check=check, evaluator=lambda data, costs: OneToOneEvaluator(np.square(costs)),
    certify=certify,
    proof_holds=lambda data, assignment, cost, kind, status: certify(data, assignment, cost, kind, status).proven,
    unreachable=allocbench.get_family("lap").unreachable))


@allocbench.solvers.register("squared-lsa", "exact", "scipy's LSA on the squared costs", families=(NAME,))
def exact_squared(problem, rng):
    """scipy's LSA on the squared costs (reads the matrix: an exact solver)."""
    from scipy.optimize import linear_sum_assignment
    rows, cols = linear_sum_assignment(np.square(problem.costs))
    assignment = [None] * problem.n_uavs
    for i, j in zip(rows, cols):
        assignment[int(i)] = int(j)
    return allocbench.SolveResult(assignment=tuple(assignment), cost=float("nan"), status="optimal")


def sampler(problem, rng):
    """Random one-to-one assignments through the counted evaluate until the budget stops it."""
    size = max(problem.n_uavs, problem.n_tasks)
    while True:
        perm = rng.permutation(size)[: problem.n_uavs]
        problem.evaluate(np.where(perm < problem.n_tasks, perm, -1))


sampler.families = (NAME,)
