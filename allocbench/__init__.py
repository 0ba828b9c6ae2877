"""allocbench: benchmark heuristics for multi-UAV task allocation against proven optima."""

from __future__ import annotations

from .api import solve
from .distance import cost_matrix
from .families import ProblemData, problem_data
from .instance import Instance, InstanceError, load_instance
from .problem import BudgetExhausted, Problem
from .solvers import SOLVERS, AssignmentProblem, SolveResult

__version__ = "0.2.0"
__all__ = ["SOLVERS", "AssignmentProblem", "BudgetExhausted", "Instance", "InstanceError", "Problem", "SolveResult",
           "ProblemData", "__version__", "cost_matrix", "load_instance", "problem_data", "solve"]
