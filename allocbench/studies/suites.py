"""The suites of `allocbench run --suite`: which solvers and engines a sweep runs when `--solvers` is not
given. ``main`` is the main job (minutes on a laptop); the studies it leaves out are suites of their own,
each with its own committed report and the command that makes it, so nothing is dropped silently."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

# the committed study commands (the README and each report name them)
ENGINES_COMMAND = ("allocbench run --instances instances/ data/gap-large data/routing-frontier --suite engines "
                   "--out reports/engines")
GAP_LARGE_COMMAND = "allocbench run --instances data/gap-large --out reports/gap-large"
WALL_TIME_COMMAND = ("allocbench run --instances instances/routing data/routing-frontier --suite wall-time "
                     "--out reports/wall-time")


@dataclass(frozen=True)
class Suite:
    """A named choice of solvers for a sweep.

    ``solvers`` (None: every registered solver without extra requirements) less ``without``;
    ``engines`` maps a family to the only exact solvers run on its problems (a family not named gets
    every exact solver that solves it); ``only_exact`` keeps exact solvers alone; ``time_limit_s`` is
    each run's limit unless `--time-limit` says otherwise; on the instances ``engines_left_out`` no
    exact solver runs; ``moved`` says, one line each, what the suite leaves to which command (the
    report prints it)."""

    name: str
    summary: str
    solvers: tuple[str, ...] | None = None
    without: tuple[str, ...] = ()
    engines: Mapping[str, tuple[str, ...]] | None = None
    only_exact: bool = False
    time_limit_s: float = 30.0  # each run's time limit when `run --time-limit` is not given
    engines_left_out: tuple[str, ...] = ()  # instances whose exact runs the suite leaves to the engines suite
    moved: tuple[str, ...] = ()

    def solver_names(self, registry: Mapping[str, object], default: Sequence[str]) -> list[str]:
        """The suite's solver labels, from the registry's default list."""
        names = list(self.solvers) if self.solvers is not None else list(default)
        if self.only_exact:
            names = [n for n in names if getattr(registry.get(n), "kind", "") == "exact"]
        return [n for n in names if n not in self.without]


MAIN = Suite(
    name="main",
    summary="the main job: every family's heuristics and the engine of each family that proves the most",
    without=("pyvrp", "ortools-routing"),
    # lap's and bottleneck's engines cost milliseconds: all of them run and must agree; gap and routing run
    # the engine that proves every cell any engine proves within 30 s (reports/engines shows the others)
    engines={"gap": ("gap-lagrange",), "routing": ("cpsat",), "routing-prize": ("cpsat",)},
    # 60 s: the one engine per family shares the machine with the heuristics' runs, and CP-SAT took 15-27 s
    # on the 5 x 20 total instance there (30 s was not always enough); no engine closes mTSPLib's eil51 and
    # eil76 (m = 2) within minutes (benchmarks/README.md), so their attempts are the engines suite's
    time_limit_s=60.0,
    engines_left_out=("eil51-m2", "eil76-m2"),
    moved=(
        "CP-SAT's attempts on mTSPLib's eil51 and eil76 with 2 salesmen, which no engine closes within minutes "
        "(the heuristics here are measured against the best known and the published optimum): "
        f"`{ENGINES_COMMAND}` (reports/engines)",
        "the cross-check engines on gap (cpsat, milp-cvxpy, milp-ortools) and routing (milp-cvxpy, "
        f"milp-ortools), each at its 30 s limit on every instance: `{ENGINES_COMMAND}` (reports/engines)",
        "the uncounted routing references, PyVRP (1 s a run, and its wall-time ladder of 0.03, 0.1 and 0.3 s) and "
        "OR-Tools routing (2 s), against the counted heuristics, with the random prize instances of "
        f"data/routing-frontier: `{WALL_TIME_COMMAND}` (reports/wall-time)",
        f"the random 20 x 200 gap instance, which no engine closes within 30 s: `{GAP_LARGE_COMMAND}` "
        "(reports/gap-large)",
        "the scaling study up to n = 10,000: `allocbench scaling ...` (reports/scaling/scaling.md names the command)",
    ),
)

ENGINES = Suite(
    name="engines",
    summary="every exact engine of every family on every instance, at the time limit: the cross-checks",
    only_exact=True,
)

WALL_TIME = Suite(
    name="wall-time",
    summary="routing: PyVRP at a ladder of wall times beside the counted heuristics and CP-SAT's optima",
    engines={"routing": ("cpsat",), "routing-prize": ("cpsat",)},
)

SUITES = {suite.name: suite for suite in (MAIN, ENGINES, WALL_TIME)}


def get_suite(name: str) -> Suite:
    """The suite called ``name``; an unknown name is a ValueError listing the known ones."""
    try:
        return SUITES[name]
    except KeyError:
        raise ValueError(f"unknown suite {name!r} (choose from {', '.join(SUITES)})") from None
