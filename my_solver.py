
import numpy as np

def sampler(problem, rng):
    """Random assignments until the harness stops it at the budget (it returns nothing)."""
    size = max(problem.n_uavs, problem.n_tasks)
    while True:
        perm = rng.permutation(size)[: problem.n_uavs]
        problem.evaluate(np.where(perm < problem.n_tasks, perm, -1))  # -1: this UAV stays idle

def nearest_free(problem, rng):
    """Each UAV in turn takes its nearest task still free; reads the matrix directly (marked)."""
    taken, assignment = set(), [None] * problem.n_uavs
    for i in rng.permutation(problem.n_uavs):
        free = [j for j in np.argsort(problem.costs[i]) if j not in taken and np.isfinite(problem.costs[i, j])]
        if free and len(taken) < problem.n_tasks:
            assignment[i] = int(free[0])
            taken.add(assignment[i])
    return assignment
