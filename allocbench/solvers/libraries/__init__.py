"""Adapters that run the optimizers of other libraries (pymoo, nevergrad, DEAP) as counted solvers."""
