"""Exact solvers: the assignment solvers, the MILP engines per family, and the bottleneck and GAP provers."""
