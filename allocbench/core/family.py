"""A problem family as a value: the functions a family-blind core calls, and the registry of families.

A family says how its data comes from an instance, how a solution is validated, scored and compared,
how a result is checked by code that trusts no solver, and how an optimum is certified. lap, gap and
bottleneck are one module each (:mod:`allocbench.families`); a user registers their own exactly as
a built-in one, with :func:`register_family`, and it runs through ``solve``, a sweep and the report.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

DEFAULT_FAMILY = "lap"  # the problem of an instance or a call that names none
CAPACITY_RTOL = 1e-9  # a load may exceed its capacity by this share (at least 1e-9 absolute): rounding


@dataclass(frozen=True)
class ProblemData:
    """A family and its arrays: ``costs`` (n_uavs x n_tasks, inf = forbidden); for gap also
    ``weights`` (n_uavs x n_tasks) and ``capacities`` (n_uavs); ``extra`` is a family's own
    frozen data beyond them (routing: every leg, the limits and the objective)."""

    family: str
    costs: NDArray[np.float64]
    weights: NDArray[np.float64] | None = None
    capacities: NDArray[np.float64] | None = None
    extra: Any = None

    @property
    def n_uavs(self) -> int:
        return int(self.costs.shape[0])

    @property
    def n_tasks(self) -> int:
        return int(self.costs.shape[1])

    @property
    def length(self) -> int:
        """Entries of an assignment: one per task (gap), one per UAV, or as the family says."""
        return entries(get_family(self.family), self.n_uavs, self.n_tasks)

    @property
    def shape(self) -> tuple[int, int]:
        return self.n_uavs, self.n_tasks


@dataclass(frozen=True)
class Checked:
    """What a family's independent check found: feasible or why not, the family's cost, and the total.
    ``malformed`` marks an answer that is not an assignment of the family's shape at all (a wrong
    length, an index out of range, a task twice), as opposed to one that breaks a constraint."""

    feasible: bool
    cost: float
    total: float
    why: str = ""
    malformed: bool = False


@dataclass(frozen=True)
class Verdict:
    """A family's certification of a checked solution: proven or not, in words, and its lower bound."""

    proven: bool
    message: str
    lower_bound: float = float("nan")


class Evaluator(Protocol):
    """How a counted problem scores a batch of assignments (one per row); built once per problem.

    ``penalty`` is what a forbidden pair costs; every infeasible value lies above
    ``(penalty - 1) / 2`` and every feasible one at or below it. ``kernel_tables`` is the
    ``(lookup, peak)`` pair the compiled counter of :mod:`allocbench.core.counted_kernel` reads, or None
    where the family has no compiled counter."""

    @property
    def penalty(self) -> float: ...

    @property
    def kernel_tables(self) -> tuple[NDArray[np.float64], bool] | None: ...

    def validate(self, batch: NDArray[np.int64]) -> None: ...

    def score(self, batch: NDArray[np.int64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]: ...


@dataclass(frozen=True)
class FieldGenerator:
    """How ``allocbench generate`` adds a family's own fields to a generated layout: ``check(options)``
    refuses bad options (ValueError naming the flag), ``fields(doc, instance, rng, side, options)``
    adds the fields, their parameters and words to the document."""

    check: Callable[[Mapping[str, Any]], None]
    fields: Callable[[dict[str, Any], Any, np.random.Generator, float, Mapping[str, Any]], None]


def always_reachable(instance: Any, model: str, costs: NDArray[np.float64]) -> str | None:
    """For a family whose every instance has a solution once its data loads (gap: a UAV may stay
    idle, and a task no UAV can fly is refused when its data is made)."""
    return None


@dataclass(frozen=True)
class Family:
    """One problem family: its words and the functions the core calls. Minimisation unless ``maximise``.

    Attributes
    ----------
    name : str
        The ``problem`` of an instance file and of every record.
    summary : str
        The model and what "proven" means for it (the report's family section opens with it).
    evidence : str
        The evidence of a proof in a few words, for the report's opening ("a dual certificate (lap)").
    cost_words : str
        How its cost reads ("total cost", "longest flight").
    default_exact : str
        The registry name of the exact solver ``solve`` uses by default.
    per_task : bool
        An assignment holds the UAV of each task (True) or the task of each UAV, -1/None for idle.
    from_arrays : callable
        ``(costs, weights, capacities) -> ProblemData``: the family's data from raw arrays,
        validated (ValueError naming the array; InfeasibleError when nothing is feasible).
    from_instance : callable
        ``(instance, costs, model) -> ProblemData``: its data from an instance and the cost matrix
        of one distance model (ValueError ``FILE: field: problem`` where the instance cannot be flown).
    check : callable
        ``(data, entries) -> Checked``: feasibility and cost recomputed from the data alone, sharing
        no code with any solver; every result is scored by it.
    evaluator : callable
        ``(data, costs) -> Evaluator`` for the counted :class:`allocbench.core.problem.Problem`.
    certify : callable
        ``(data, assignment, cost, kind, status, multipliers) -> Verdict``: whether a checked
        solution is proven optimal by evidence the harness computes itself.
    proof_holds : callable
        ``(data, assignment, cost, kind, status) -> bool``: the audit's recomputation of a stored
        run's claimed proof on the parent's own data.
    polynomial : bool
        Its default exact solver runs in polynomial time, so ``solve`` may compute an optimum to
        show beside a heuristic's cost (gap: NP-hard, it shows the certified bound instead).
    bounded : bool
        Its results carry a certified lower bound; where no engine closes an instance the report
        shows the best known cost and the bound, and heuristic gaps are "at most" figures.
    proof_by_agreement : bool
        An exact engine's zero-gap "optimal" is a proof once the independent check accepts it and
        every engine that claims an optimum there agrees (gap); otherwise only certificates prove.
    shown : tuple of (field, label)
        :class:`allocbench.SolveResult` fields ``solve`` shows beside the cost (bottleneck's
        ``total``, gap's ``lower_bound``), as a JSON key and a labelled line.
    arrays : tuple of str
        The :class:`ProblemData` arrays it needs beyond ``costs`` (gap: weights and capacities).
    instance_keys : mapping
        Its own top-level instance keys, each ``"coordinate"`` or ``"matrix-only"`` (the layout
        it belongs to); any other family's instance holding one is refused, naming the key.
    parse_instance : callable, optional
        ``(checker, document, costs, uavs, tasks) -> dict`` of its validated fields (one-line
        errors through ``checker.fail(key, problem)``).
    paper : bool
        The paper's own problem: its instances' references are the paper's figures.
    warm_certificate : bool
        Its certificate has a compiled kernel (lap's, from
        :data:`allocbench.certify.certificate.COMPILED_FROM` tasks) that a sweep compiles before its runs.
    sample : callable, optional
        ``rng -> dict`` of ``solve`` keywords: a small feasible problem on which a compiled
        solver's kernels are compiled before a timed run (default: a 6 x 6 cost matrix).
    unreachable : callable
        ``(instance, model, costs) -> str | None``: a one-line ``FILE: FIELD[i]: problem`` when the
        instance has no solution under ``model`` (lap: no complete assignment), else None.
    generate : FieldGenerator, optional
        The family's own generated fields (gap: services and ranges).
    ties_by_total : bool
        Among equal costs the lower total is better (bottleneck's tie-break).
    round_trip : bool
        On a coordinate instance a pair's cost is the round trip from the base (twice the one way).
    may_find_nothing : bool
        A heuristic may end with no feasible solution (an outcome, ``no_feasible``, not a failure).
    qualifier : str
        What prefixes the family's sources and headings in the report ("" for the paper's lap).
    solution_length : callable, optional
        ``(n_uavs, n_tasks) -> int``: the entries of a solution where they are neither one per task
        nor one per UAV (routing: ``n_tasks + n_uavs``, its tours separated by ``-1``).
    legs : bool
        Its data is made from every leg (:func:`allocbench.leg_matrix`, bases then tasks) rather
        than the base-to-task matrix: ``from_instance`` receives that square matrix.
    engine_bounds : bool
        Where its certificate computes no bound, the bound an exact engine reports is shown (as the
        engine's claim, in words), so an unclosed instance shows its best known value and bound.
    bound_words : str
        What its results' ``lower_bound`` is, in the report's words.
    maximise : bool
        Its cost is maximised (routing's collected prize): the best is the largest, a gap is
        ``(optimum - cost) / optimum``, success is ``cost >= optimum (1 - 1e-9)`` and a result's
        ``lower_bound`` field holds the engines' *upper* bound. Its counted evaluator returns the
        negated cost (a solver minimises what it evaluates); the harness records the cost itself.
    objective_of : str
        The family whose instances this one's data comes from, for one of its objectives
        (``routing-prize``: routing's ``prize``); such a family is never named by an instance file
        or ``--problem`` (:func:`problem_names` leaves it out), only by data and records.
    """

    name: str
    summary: str
    evidence: str
    cost_words: str
    default_exact: str
    per_task: bool
    from_arrays: Callable[[Any, Any, Any], ProblemData]
    from_instance: Callable[[Any, NDArray[np.float64], str], ProblemData]
    check: Callable[[ProblemData, Sequence[Any]], Checked]
    evaluator: Callable[[ProblemData, NDArray[np.float64]], Evaluator]
    certify: Callable[..., Verdict]
    proof_holds: Callable[..., bool]
    arrays: tuple[str, ...] = ()
    polynomial: bool = True
    bounded: bool = False
    proof_by_agreement: bool = False
    shown: tuple[tuple[str, str], ...] = ()
    instance_keys: Mapping[str, str] = field(default_factory=dict)
    parse_instance: Callable[..., dict[str, Any]] | None = None
    paper: bool = False
    warm_certificate: bool = False
    sample: Callable[[np.random.Generator], dict[str, Any]] | None = None
    unreachable: Callable[[Any, str, NDArray[np.float64]], str | None] = always_reachable
    generate: FieldGenerator | None = None
    ties_by_total: bool = False
    round_trip: bool = False
    may_find_nothing: bool = False
    qualifier: str | None = None
    solution_length: Callable[[int, int], int] | None = None
    legs: bool = False
    engine_bounds: bool = False
    bound_words: str = "certified lower bound"
    maximise: bool = False
    objective_of: str = ""

    @property
    def sense(self) -> float:
        """+1 where the cost is minimised, -1 where it is maximised: ``sense * cost`` is always minimised."""
        return -1.0 if self.maximise else 1.0

    @property
    def prefix(self) -> str:
        """The family's name before a source or a heading ("" for lap, "gap " for gap)."""
        qualifier = self.name if self.qualifier is None else self.qualifier
        return f"{qualifier} " if qualifier else ""


_REGISTRY: dict[str, Family] = {}


def register_family(family: Family) -> Family:
    """Add a family to the registry (ValueError on a name already taken); returns it."""
    if not isinstance(family, Family):
        raise TypeError(f"register_family takes a Family, got {type(family).__name__}")
    if not family.name or not family.name.replace("-", "").replace("_", "").isalnum():
        raise ValueError(f"a family name is letters, digits, '-' or '_', got {family.name!r}")
    if family.name in _REGISTRY:
        raise ValueError(f"a problem family named {family.name!r} is already registered")
    _REGISTRY[family.name] = family
    return family


def get_family(name: str) -> Family:
    """The registered family called ``name`` (ValueError listing the known ones otherwise)."""
    try:
        return _REGISTRY[name]
    except (KeyError, TypeError):
        raise ValueError(f"unknown problem {name!r} (expected one of {', '.join(family_names())})") from None


def family_names() -> tuple[str, ...]:
    """The registered families, built-in ones first, in registration order."""
    return tuple(_REGISTRY)


def problem_names() -> tuple[str, ...]:
    """The families an instance file's ``problem`` (or ``--problem``) can name: all but those that
    are another family's objective (routing-prize, written ``problem: routing, objective: prize``)."""
    return tuple(name for name, family in _REGISTRY.items() if not family.objective_of)


def entries(family: Family, n_uavs: int, n_tasks: int) -> int:
    """Entries of an assignment of ``family``: one per task, one per UAV, or its own length."""
    if family.solution_length is not None:
        return family.solution_length(n_uavs, n_tasks)
    return n_tasks if family.per_task else n_uavs
