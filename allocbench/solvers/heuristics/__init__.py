"""Heuristics under a counted budget: the paper's DE, memetic-de, the gap heuristics, the baselines, their kernels."""
