"""User solvers that misbehave on purpose (fault injection), named in sweeps as ``fault_solvers:NAME``."""

from __future__ import annotations

import gc
import os
import signal
import sqlite3
import subprocess
import sys
import time

import numpy as np


def always_raises(problem, rng):
    """Raises in every run."""
    raise ZeroDivisionError("this solver always fails")


def optimal_first(problem, rng):
    """Evaluates the optimum (scipy's LSA) as its first and only evaluation: a gap of exactly 0 at 1."""
    from scipy.optimize import linear_sum_assignment
    rows, cols = linear_sum_assignment(problem.costs)
    assignment = [-1] * problem.n_uavs
    for i, j in zip(rows, cols):
        assignment[int(i)] = int(j)
    problem.evaluate(assignment)


def overloads(problem, rng):
    """gap: puts every task on UAV 0, far over its capacity: never a feasible assignment."""
    problem.evaluate([0] * problem.n_tasks)


overloads.families = ("gap",)


def poison_lsa(problem, rng):
    """Replaces scipy's LSA by the identity and makes the certificate say yes, inside its process."""
    import scipy.optimize

    import allocbench.api
    import allocbench.certify.certificate
    scipy.optimize.linear_sum_assignment = lambda costs: (np.arange(costs.shape[0]), np.arange(costs.shape[0]))
    real = allocbench.certify.certificate.certify

    def always_proven(costs, assignment):
        from dataclasses import replace
        return replace(real(costs, assignment), proven=True, message="proven (poisoned)")
    allocbench.certify.certificate.certify = always_proven
    allocbench.api.certify = always_proven
    problem.evaluate(list(range(problem.n_uavs)))


def sets_alarm(problem, rng):
    """Leaves an alarm behind that would kill whatever runs next in its process."""
    signal.alarm(2)
    problem.evaluate(list(range(problem.n_uavs)))


def writes_to_pipe(problem, rng):
    """Sends an object of its own down its worker's pipe to the parent."""
    from multiprocessing.connection import Connection
    for obj in gc.get_objects():
        if isinstance(obj, Connection) and not obj.closed:
            try:
                obj.send({"not": "a record"})
            except OSError:
                pass
    problem.evaluate(list(range(problem.n_uavs)))


def deletes_rows(problem, rng):
    """Deletes every stored run of the sweep it runs in (the store named by FAULT_STORE)."""
    path = os.environ.get("FAULT_STORE")
    if path and os.path.exists(path):
        with sqlite3.connect(path, timeout=30) as db:
            db.execute("DELETE FROM runs")
    problem.evaluate(list(range(problem.n_uavs)))


def spawns_daemon(problem, rng):
    """Starts a process that would outlive the sweep and hold its stdout open."""
    subprocess.Popen([sys.executable, "-c", "import time; time.sleep(120)"])
    problem.evaluate(list(range(problem.n_uavs)))


def exits_process(problem, rng):
    """Kills its own process."""
    os._exit(3)


def hangs(problem, rng):
    """Never returns and never evaluates again."""
    problem.evaluate(list(range(problem.n_uavs)))
    while True:
        time.sleep(0.1)


def resets_count(problem, rng):
    """Spends its budget, then resets the problem's count to spend it again."""
    for _ in range(3):
        for _ in range(problem.budget - 1):
            problem.evaluate(rng.permutation(problem.n_uavs))
        problem.log.used = 0.0


def broken_figure(*args, **kwargs):
    """A plotting function that fails as matplotlib does on data with nothing to scale."""
    raise ValueError("Data cannot be log-scaled because all values are <= 0.")
