"""The ``lap`` family: each UAV at most one task, each task at most one UAV, ``min(n_uavs, n_tasks)``
pairs; minimise the total flight length. ``assignment[i]`` is the task of UAV i (None: idle).

The one-to-one assignment code here (its check, its counted evaluation) serves ``bottleneck`` too,
which scores the same assignments by their longest flight.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from allocbench.core.cost_arrays import InfeasibleError, check_cost_matrix
from allocbench.core.family import Checked, Family, ProblemData, Verdict


def check_one_to_one(data: ProblemData, entries: Sequence[Any], peak: bool = False) -> Checked:
    """Feasibility and cost of a one-to-one assignment, recomputed from the data alone (no solver
    code): the total, or with ``peak`` the longest flight (its total beside it)."""
    if len(entries) != data.n_uavs:
        return Checked(False, math.inf, math.inf, f"it has {len(entries)} entries, expected one per UAV "
                                                   f"({data.n_uavs})", malformed=True)
    served = [(i, j) for i, j in enumerate(entries) if j is not None]
    tasks = [j for _, j in served]
    for j in tasks:
        if isinstance(j, (bool, np.bool_)) or not isinstance(j, (int, np.integer)):
            return Checked(False, math.inf, math.inf, f"an entry is not a task index ({j!r})", malformed=True)
        if not 0 <= j < data.n_tasks:
            return Checked(False, math.inf, math.inf, f"task {int(j)} does not exist", malformed=True)
    if len(set(tasks)) != len(tasks):
        return Checked(False, math.inf, math.inf, "a task is given to two UAVs", malformed=True)
    if len(tasks) != min(data.shape):
        return Checked(False, math.inf, math.inf, f"it serves {len(tasks)} pairs, expected {min(data.shape)}",
                       malformed=True)
    flights = [float(data.costs[i, j]) for i, j in served]
    if not all(math.isfinite(f) for f in flights):
        return Checked(False, math.inf, math.inf, "the assignment uses a forbidden pair")
    total = float(np.sum(flights))  # numpy's pairwise sum, as the harness's assignment_cost
    cost = max(flights) if peak and flights else total
    return Checked(True, cost, total)


class OneToOneEvaluator:
    """The counted evaluation of one-to-one assignments (rows of task indices, -1 for idle): the
    total, or with ``peak`` the longest flight, with the total beside it for the tie-break."""

    def __init__(self, costs: NDArray[np.float64], peak: bool = False) -> None:
        n_uavs, n_tasks = costs.shape
        finite = np.isfinite(costs)
        largest = float(np.abs(costs[finite]).max()) if finite.any() else 1.0
        self.n_pairs = min(n_uavs, n_tasks)
        self.penalty = 1.0 + 2.0 * self.n_pairs * max(largest, 1.0)
        # column n_tasks (index -1) is "idle": it costs nothing
        self.lookup: NDArray[np.float64] = np.zeros((n_uavs, n_tasks + 1))
        self.lookup[:, :n_tasks] = np.where(finite, costs, self.penalty)
        self.peak = peak
        self.kernel_tables: tuple[NDArray[np.float64], bool] | None = (self.lookup, peak)
        self._shape = (n_uavs, n_tasks)
        self._rows = np.arange(n_uavs)
        self._offsets: dict[int, NDArray[np.int64]] = {}

    def validate(self, tasks: NDArray[np.int64]) -> None:
        """Every row a one-to-one assignment: tasks in range, none twice, ``n_pairs`` served."""
        n_uavs, n_tasks = self._shape
        low, high = int(tasks.min()), int(tasks.max())
        if low < -1 or high >= n_tasks:
            bad = low if low < -1 else high
            raise ValueError(f"assignment holds task {bad}, outside 0..{n_tasks - 1} (or -1 for idle)")
        width = n_tasks + 1  # column n_tasks counts the idle UAVs (-1 wraps to it)
        offsets = self._offsets.get(len(tasks))
        if offsets is None:
            offsets = self._offsets[len(tasks)] = np.arange(len(tasks))[:, None] * width
        flat = ((tasks + width) % width + offsets).ravel() if low < 0 else (tasks + offsets).ravel()
        counts = np.bincount(flat, minlength=len(tasks) * width).reshape(len(tasks), width)
        if counts[:, :n_tasks].max() > 1:
            raise ValueError("an assignment gives one task to two UAVs")
        served = n_uavs - counts[:, n_tasks]
        if (served != self.n_pairs).any():
            raise ValueError(f"an assignment serves {int(served[served != self.n_pairs][0])} pairs, "
                             f"expected {self.n_pairs}")

    def score(self, batch: NDArray[np.int64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(value, total) of each row of a validated batch."""
        picked = self.lookup[self._rows, batch]
        totals = picked.sum(axis=1)
        if self.peak:
            idle = batch < 0
            peaks = np.where(idle, -np.inf, picked).max(axis=1) if idle.any() else picked.max(axis=1)
            return peaks, totals
        return totals, totals


def from_arrays(costs: Any, weights: Any = None, capacities: Any = None, name: str = "lap") -> ProblemData:
    """A one-to-one family's data: a validated cost matrix with a complete assignment."""
    if weights is not None or capacities is not None:
        raise ValueError(f"weights and capacities belong to problem 'gap', not {name!r}")
    return ProblemData(name, check_cost_matrix(costs))


def cheaper_assignment(costs: NDArray[np.float64], cost: float) -> float | None:
    """The cost of a strictly cheaper assignment than ``cost`` (scipy's LSA, re-scored here), or None.

    Settles "not optimal" for a heuristic's answer at the price of one LSA solve, where the
    Bellman-Ford certificate would need up to n rounds to find the negative cycle. "Optimal" is
    still only ever said by the independent certificate.
    """
    from scipy.optimize import linear_sum_assignment
    try:
        rows, cols = linear_sum_assignment(costs)
    except ValueError:
        return None
    witness = float(costs[rows, cols].sum())
    if math.isfinite(witness) and witness < cost - 1e-9 * max(1.0, abs(cost)):
        return witness
    return None


def certify(data: ProblemData, assignment: tuple[int | None, ...], cost: float, kind: str, status: str,
            multipliers: Sequence[float] = ()) -> Verdict:
    """The dual certificate (:mod:`allocbench.certify.certificate`); for a heuristic's answer one LSA solve
    first settles "not optimal" when a cheaper assignment exists."""
    from allocbench.certify.certificate import certify as dual_certificate
    witness = cheaper_assignment(data.costs, cost) if kind == "heuristic" else None
    if witness is not None:
        return Verdict(False, f"not optimal: an assignment of cost {witness:.10g} exists")
    certificate = dual_certificate(data.costs, assignment)
    return Verdict(certificate.proven, certificate.message)


def proof_holds(data: ProblemData, assignment: tuple[int | None, ...], cost: float, kind: str,
                status: str) -> bool:
    """The dual certificate, recomputed on the harness's own data."""
    from allocbench.certify.certificate import certify as dual_certificate
    return bool(dual_certificate(data.costs, assignment).proven)


def unreachable(instance: Any, model: str, costs: NDArray[np.float64]) -> str | None:
    """A one-line ``FILE: FIELD[index]: problem`` if no complete assignment exists, else None."""
    try:
        check_cost_matrix(costs)
    except InfeasibleError as exc:
        finite = np.isfinite(costs)
        if costs.shape[0] >= costs.shape[1] and (~finite.any(axis=0)).any():
            j = int(np.flatnonzero(~finite.any(axis=0))[0])
            return f"{instance.path}: tasks[{j}]: no UAV can reach this task under model {model!r}"
        if costs.shape[0] < costs.shape[1] and (~finite.any(axis=1)).any():
            i = int(np.flatnonzero(~finite.any(axis=1))[0])
            return f"{instance.path}: uavs[{i}]: this UAV can reach no task under model {model!r}"
        return f"{instance.path}: costs: {exc} under model {model!r}"
    return None


FAMILY = Family(
    name="lap", per_task=False, default_exact="lsa", cost_words="cost", qualifier="", paper=True, warm_certificate=True,
    evidence="a dual certificate (lap)",
    summary=("Each UAV flies at most one task and each task is flown by at most one UAV, min(n_uavs, n_tasks) "
             "pairs; the cost is the total flight length (the paper's problem). An optimum is **proven** by "
             "the dual certificate: potentials checked without any solver."),
    from_arrays=from_arrays, from_instance=lambda instance, costs, model: ProblemData("lap", costs),
    check=check_one_to_one, evaluator=lambda data, costs: OneToOneEvaluator(costs),
    certify=certify, proof_holds=proof_holds, unreachable=unreachable)
