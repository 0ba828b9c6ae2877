"""The harness's counted evaluation, compiled (numba), for solvers whose loop is compiled.

:func:`count_batch` does to a batch of lap or bottleneck assignments what
:meth:`allocbench.core.problem.Problem.evaluate_many` does: the clock, the budget, the same validation,
the same scores (the lookup table with the penalty for a forbidden pair), the count, and every
best-so-far improvement recorded in evaluation order with its time. The arrays it works on belong to
the problem: :meth:`Problem.compiled_counter` makes them from the run's log and writes them back,
so what a compiled solver spent and found is the harness's own record, as in the Python path.

A row is summed as numpy sums it (:func:`_pairwise_sum`), so every value is bit for bit the one
``evaluate_many`` returns: a heuristic compares equal-cost assignments the same way on both paths.

numba's cache does not see a change to this file from the solver kernels that call it: after editing
it, delete the ``*.nbi``/``*.nbc`` files under ``allocbench/solvers/__pycache__``.
"""

from __future__ import annotations

import time

import numpy as np
from numba import njit, objmode

# slots of the float64 state array
USED, BUDGET, TOLERANCE, BEST_VALUE, BEST_TOTAL, BEST_COST, NFE_TO_BEST, FEASIBLE_LIMIT, DEADLINE, STARTED = range(10)
BOTTLENECK, STATUS, N_HISTORY, ERROR_VALUE, N_PAIRS, STAMP, BEST_CHANGED, CAPACITY, LOG_CAPACITY = range(10, 19)
STATE_SIZE = 19
# STATUS values
RUNNING, EXHAUSTED, TIME_UP, INVALID_RANGE, INVALID_TWICE, INVALID_SERVED, OVER_CAPACITY = range(7)


@njit(cache=True)
def _now():  # pragma: no cover - compiled
    with objmode(now="float64"):
        now = time.perf_counter()
    return now


@njit(cache=True)
def _improves(value, best):  # pragma: no cover - compiled
    """problem._improves: better by more than 1e-12 relative."""
    return value < best - 1e-12 * max(1.0, abs(value))


@njit(cache=True)
def _block_sum(a, lo, n):  # pragma: no cover - compiled
    """numpy's pairwise_sum below its block size (128): eight accumulators, or a plain loop under 8."""
    if n < 8:
        res = 0.0
        for i in range(n):
            res += a[lo + i]
        return res
    r0, r1, r2, r3 = a[lo], a[lo + 1], a[lo + 2], a[lo + 3]
    r4, r5, r6, r7 = a[lo + 4], a[lo + 5], a[lo + 6], a[lo + 7]
    i = 8
    while i < n - (n % 8):
        r0 += a[lo + i]
        r1 += a[lo + i + 1]
        r2 += a[lo + i + 2]
        r3 += a[lo + i + 3]
        r4 += a[lo + i + 4]
        r5 += a[lo + i + 5]
        r6 += a[lo + i + 6]
        r7 += a[lo + i + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        res += a[lo + i]
        i += 1
    return res


@njit(cache=True)
def _pairwise_sum(a, lo, n):  # pragma: no cover - compiled
    """numpy's pairwise summation of a[lo:lo + n] (``pairwise_sum`` in its loops_utils): blocks of
    at most 128 entries, and above that the sum of two halves, the first a multiple of 8 long.
    ``values.sum(axis=1)`` of a C-contiguous matrix is ``0.0 +`` this over each row (tested bit for
    bit). The halving is walked with an explicit stack: numba cannot load a cached recursive function."""
    if n <= 128:
        return _block_sum(a, lo, n)
    starts, sizes = np.empty(64, dtype=np.int64), np.empty(64, dtype=np.int64)
    left, has_left = np.empty(64), np.zeros(64, dtype=np.bool_)
    depth = 0
    starts[0], sizes[0] = lo, n
    while True:
        size = sizes[depth]
        if size > 128:  # descend into the first half
            half = size // 2
            half -= half % 8
            starts[depth + 1], sizes[depth + 1], has_left[depth + 1] = starts[depth], half, False
            depth += 1
            continue
        value = _block_sum(a, starts[depth], size)
        while True:  # hand the value up: a first half waits for its sibling, a second one completes
            depth -= 1
            if depth < 0:
                return value
            if has_left[depth]:
                value = left[depth] + value
                continue
            left[depth], has_left[depth] = value, True
            half = sizes[depth] // 2
            half -= half % 8
            starts[depth + 1], sizes[depth + 1], has_left[depth + 1] = starts[depth] + half, sizes[depth] - half, False
            depth += 1
            break


@njit(cache=True)
def _invalid(state, tasks, n_tasks, status, value):  # pragma: no cover - compiled
    """Mark the batch refused, with the evaluator's message data (the batch's extreme task)."""
    state[STATUS] = status
    if status == INVALID_RANGE:
        low, high = tasks.min(), tasks.max()
        value = low if low < -1 else high
    state[ERROR_VALUE] = value
    return 0


@njit(cache=True, inline="always")
def _scan(lookup, marks, row, picked, stamp, n_pairs):  # pragma: no cover - compiled
    """Validate one assignment (the one-to-one evaluator's validate) into ``picked``, its flight of
    each UAV: (RUNNING or the INVALID_* status, pairs served, longest flight). Inlined where it is
    called: a call would cost as much again as the loop at n = 10."""
    n_tasks = lookup.shape[1] - 1
    served = 0
    peak = -np.inf
    for i in range(row.shape[0]):
        j = row[i]
        if j < 0:
            if j < -1:
                return INVALID_RANGE, served, peak
            picked[i] = lookup[i, n_tasks]  # the idle column: it costs nothing
            continue
        if j >= n_tasks:
            return INVALID_RANGE, served, peak
        if marks[j] == stamp:
            return INVALID_TWICE, served, peak
        marks[j] = stamp
        served += 1
        cost = lookup[i, j]
        if cost > peak:
            peak = cost
        picked[i] = cost
    if served != n_pairs:
        return INVALID_SERVED, served, peak
    return RUNNING, served, peak


@njit(cache=True, inline="always")
def _total(picked):  # pragma: no cover - compiled
    """The flights' total, summed as numpy sums them (pairwise above 128 entries)."""
    n = picked.shape[0]
    return 0.0 + (_block_sum(picked, 0, n) if n <= 128 else _pairwise_sum(picked, 0, n))


@njit(cache=True)
def _score_row(lookup, state, marks, row, picked, bottleneck):  # pragma: no cover - compiled
    """Validate one assignment and score it (the evaluator's validate and score):
    (RUNNING or the INVALID_* status, value, total, pairs served)."""
    stamp = state[STAMP] + 1.0
    state[STAMP] = stamp
    status, served, peak = _scan(lookup, marks, row, picked, stamp, state[N_PAIRS])
    if status != RUNNING:
        return status, 0.0, 0.0, served
    total = _total(picked)
    return RUNNING, (peak if bottleneck else total), total, served


@njit(cache=True)
def _record(state, best_tasks, history, row, value, total, at):  # pragma: no cover - compiled
    """Problem._record: the new best, and, when feasible, a history point at evaluation ``at``."""
    state[BEST_VALUE], state[BEST_TOTAL], state[BEST_CHANGED] = value, total, 1.0
    best_tasks[:] = row
    if value <= state[FEASIBLE_LIMIT]:
        state[BEST_COST], state[NFE_TO_BEST] = value, at
        k = int(state[N_HISTORY])
        history[k, 0] = np.ceil(at - state[TOLERANCE])
        history[k, 1] = value
        history[k, 2] = _now() - state[STARTED]
        state[N_HISTORY] = k + 1


@njit(cache=True)
def _better(state, value, total, bottleneck):  # pragma: no cover - compiled
    """Problem._better: a lower value, or (bottleneck) the same longest flight with a lower total."""
    return _improves(value, state[BEST_VALUE]) or (
        bottleneck and not _improves(state[BEST_VALUE], value) and _improves(total, state[BEST_TOTAL]))


@njit(cache=True)
def count_batch(counter, tasks, values):  # pragma: no cover - compiled
    """Evaluate the rows of ``tasks`` (task of each UAV, -1 idle) into ``values``, counted and
    recorded; returns how many rows were evaluated. Fewer than ``len(tasks)`` means the run must
    stop: the budget ran out after those rows, the time limit passed (0 rows), or a row was not an
    assignment (0 rows); STATUS says which, and the problem raises it when the counter closes."""
    lookup, state, marks, best_tasks, history = counter
    if state[STATUS] != RUNNING:
        return 0
    if state[DEADLINE] < np.inf and _now() > state[DEADLINE]:
        state[STATUS] = TIME_UP
        return 0
    room = int(np.floor(state[BUDGET] - state[USED] + state[TOLERANCE]))
    if room <= 0:
        state[STATUS] = EXHAUSTED
        return 0
    n_rows, n_uavs = tasks.shape
    if n_rows > state[CAPACITY]:  # more than the solver declared when it opened the counter
        state[STATUS] = OVER_CAPACITY
        return 0
    rows = min(room, n_rows)
    state[CAPACITY] -= rows
    n_tasks = lookup.shape[1] - 1
    batch = tasks[:rows]
    bottleneck = state[BOTTLENECK] > 0
    totals = np.empty(rows)
    picked = np.empty(n_uavs)
    stamp = state[STAMP]
    # validate and score every row before counting any
    for r in range(rows):
        stamp += 1.0
        status, served, peak = _scan(lookup, marks, batch[r], picked, stamp, state[N_PAIRS])
        if status != RUNNING:
            state[STAMP] = stamp
            return _invalid(state, batch, n_tasks, status, served if status == INVALID_SERVED else 0)
        total = _total(picked)
        values[r] = peak if bottleneck else total
        totals[r] = total
    state[STAMP] = stamp
    start = state[USED]
    state[USED] = start + rows
    running = state[BEST_VALUE]  # the least value before each row (problem.evaluate_many's `before`)
    for r in range(rows):
        value, total = values[r], totals[r]
        candidate = value <= running if bottleneck else value < running
        running = min(running, value)
        if candidate and _better(state, value, total, bottleneck):
            _record(state, best_tasks, history, batch[r], value, total, start + r + 1)
    if rows < n_rows:
        state[STATUS] = EXHAUSTED
    return rows


@njit(cache=True)
def charge(counter, evaluations, tasks):  # pragma: no cover - compiled
    """problem.charge: count ``evaluations`` (fractional) of work done by reading the costs, then,
    if ``tasks`` is not empty, score that assignment and record it if it is a new best. Returns
    False (STATUS set) when the clock or the budget refuses it, or the assignment is invalid."""
    lookup, state, marks, best_tasks, history = counter
    if state[STATUS] != RUNNING:
        return False
    if state[DEADLINE] < np.inf and _now() > state[DEADLINE]:
        state[STATUS] = TIME_UP
        return False
    if state[USED] + evaluations > state[BUDGET] + state[TOLERANCE]:
        state[STATUS] = EXHAUSTED
        return False
    state[USED] += evaluations
    if tasks.shape[0] == 0:
        return True
    if state[LOG_CAPACITY] < 1:  # a scored assignment may take a history slot
        state[STATUS] = OVER_CAPACITY
        return False
    state[LOG_CAPACITY] -= 1
    bottleneck = state[BOTTLENECK] > 0
    status, value, total, served = _score_row(lookup, state, marks, tasks, np.empty(tasks.shape[0]), bottleneck)
    if status != RUNNING:
        _invalid(state, tasks.reshape(1, tasks.shape[0]), lookup.shape[1] - 1, status, served)
        return False
    if _better(state, value, total, bottleneck):
        _record(state, best_tasks, history, tasks, value, total, state[USED])
    return True
