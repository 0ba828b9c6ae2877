"""allocbench: benchmark heuristics for multi-UAV task allocation against proven optima."""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.2.0"

# Where each public name lives. They load on first use, so `allocbench matrix` does not pay for the
# solvers' imports (scipy.optimize, the registry) it never calls.
_PUBLIC = {"solve": "api", "cost_matrix": "instances.cost_matrix", "leg_matrix": "instances.cost_matrix",
           "ProblemData": "core.family", "problem_data": "families", "Family": "core.family",
           "register_family": "core.family", "get_family": "core.family", "Checked": "core.family",
           "Verdict": "core.family", "check_solution": "families", "Instance": "instances.instance_file",
           "InstanceError": "instances.instance_file", "load_instance": "instances.instance_file",
           "BudgetExhausted": "core.problem", "Problem": "core.problem",
           "SOLVERS": "solvers", "AssignmentProblem": "solvers", "SolveResult": "solvers"}
__all__ = sorted([*_PUBLIC, "__version__"])

from allocbench import families as _families  # noqa: E402,F401 - registers the built-in families (light: numpy only)


def __getattr__(name: str) -> Any:
    if name in _PUBLIC:
        value = getattr(importlib.import_module(f".{_PUBLIC[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'allocbench' has no attribute {name!r}")


def __dir__() -> list[str]:
    return __all__
