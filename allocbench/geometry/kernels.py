"""Compiled kernels (numba) for the exact model's hot loops: the straight and tangent segments tested
against the zones (stopping at the first that blocks), the single-arc detours of a tile, the two
min-plus steps through the graph, and the graph distances (Dijkstra).

Each is the numpy path's arithmetic, operation for operation (numba compiles without fast-math, so
no reassociation or fused multiply-add; a minimum is the same in any order), so the matrices are
identical; the tests compare the two paths with the whole-matrix reference entry for entry.
Imported only where it is used: numba costs about 0.3 s to import, which `allocbench matrix` and
`solve` on small inputs do not pay.
"""

from __future__ import annotations

import numpy as np
from numba import njit

TWO_PI = 2.0 * np.pi  # as zone_graph.TWO_PI (2.0 * math.pi: the same double)


@njit(cache=True, nogil=True, inline="always")
def _enters_none(sx, sy, ex, ey, centers, limits):  # pragma: no cover - compiled
    """segment_free's test of one segment against the zones, stopping at the first it enters."""
    dx = ex - sx
    dy = ey - sy
    length2 = dx * dx + dy * dy
    inverse = 1.0 / length2 if length2 > 0 else 0.0
    for z in range(centers.shape[0]):
        ax = centers[z, 0] - sx
        ay = centers[z, 1] - sy
        t = (ax * dx + ay * dy) * inverse
        if t < 0.0:
            t = 0.0
        elif t > 1.0:
            t = 1.0
        px = ax - t * dx
        py = ay - t * dy
        if not (px * px + py * py >= limits[z]):
            return False
    return True


@njit(cache=True, nogil=True)
def _free_pairs(start, end, centers, limits, out):  # pragma: no cover - compiled
    for a in range(start.shape[0]):
        for b in range(end.shape[0]):
            out[a, b] = _enters_none(start[a, 0], start[a, 1], end[b, 0], end[b, 1], centers, limits)


def free_pairs(start: np.ndarray, end: np.ndarray, centers: np.ndarray, limits: np.ndarray) -> np.ndarray:
    """True where the segment start[a] -> end[b] enters none of the zones (squared limits given)."""
    out = np.empty((len(start), len(end)), dtype=np.bool_)
    _free_pairs(np.ascontiguousarray(start, dtype=np.float64), np.ascontiguousarray(end, dtype=np.float64),
                np.ascontiguousarray(centers, dtype=np.float64), np.ascontiguousarray(limits, dtype=np.float64), out)
    return out


@njit(cache=True, nogil=True)
def _free_segments(start, end, centers, limits, out):  # pragma: no cover - compiled
    for k in range(start.shape[0]):
        out[k] = _enters_none(start[k, 0], start[k, 1], end[k, 0], end[k, 1], centers, limits)


def free_segments(start: np.ndarray, end: np.ndarray, centers: np.ndarray, limits: np.ndarray) -> np.ndarray:
    """True where the segment start[k] -> end[k] enters none of the zones (squared limits given)."""
    out = np.empty(len(start), dtype=np.bool_)
    _free_segments(np.ascontiguousarray(start, dtype=np.float64), np.ascontiguousarray(end, dtype=np.float64),
                   np.ascontiguousarray(centers, dtype=np.float64), np.ascontiguousarray(limits, dtype=np.float64),
                   out)
    return out


@njit(cache=True, nogil=True)
def _reach_rows(node_cost, entry_pos, between, rows, reach):  # pragma: no cover - compiled
    for k in range(rows.shape[0]):
        r = rows[k]
        for s in range(node_cost.shape[0]):
            cost = node_cost[s, r]
            if cost == np.inf:
                continue
            e = entry_pos[s, r]
            for y in range(between.shape[1]):
                value = cost + between[e, y]
                if value < reach[k, y]:
                    reach[k, y] = value


def reach_rows(node_cost: np.ndarray, entry_pos: np.ndarray, between: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """Least entry cost + graph distance from each UAV of ``rows`` to each exit node."""
    reach = np.full((len(rows), between.shape[1]), np.inf)
    _reach_rows(node_cost, entry_pos, between, np.ascontiguousarray(rows, dtype=np.int64), reach)
    return reach


@njit(cache=True, nogil=True)
def _exit_min(reach, node_cost, exit_pos, cols, out):  # pragma: no cover - compiled
    # the usable (exit slot, task) pairs of the tile, slot by slot, then one row of the tile at a
    # time, so that reach[r] and out[r] are read along their rows (the minimum is the same in any order)
    n_slots, n_cols = node_cost.shape[0], cols.shape[0]
    column = np.empty(n_slots * n_cols, dtype=np.int64)
    exit_of = np.empty(n_slots * n_cols, dtype=np.int64)
    cost_of = np.empty(n_slots * n_cols)
    count = 0
    for s in range(n_slots):
        for k in range(n_cols):
            cost = node_cost[s, cols[k]]
            if cost != np.inf:
                column[count], exit_of[count], cost_of[count] = k, exit_pos[s, cols[k]], cost
                count += 1
    for r in range(reach.shape[0]):
        for e in range(count):
            value = reach[r, exit_of[e]] + cost_of[e]
            k = column[e]
            if value < out[r, k]:
                out[r, k] = value


def exit_min(reach: np.ndarray, node_cost: np.ndarray, exit_pos: np.ndarray, cols: np.ndarray,
             out: np.ndarray) -> None:
    """out[r, k] = min(out[r, k], min over exit slots s of reach[r, exit node] + exit cost), in place."""
    _exit_min(reach, node_cost, exit_pos, np.ascontiguousarray(cols, dtype=np.int64), out)


@njit(cache=True, nogil=True, inline="always")
def _mod_two_pi(angle):  # pragma: no cover - compiled
    """np.mod(angle, 2 pi) as numpy computes it (fmod, then shifted into the divisor's sign)."""
    m = np.fmod(angle, TWO_PI)
    if m == 0.0:
        return 0.0
    return m + TWO_PI if m < 0.0 else m


@njit(cache=True, nogil=True)
def _single_arcs(circle, direction, radii, u_visible, u_angle, u_reach, u_tangent, t_visible, t_angle,
                 t_tangent, rows, cols, angle_tol, out):  # pragma: no cover - compiled
    row_list = np.empty(rows.shape[0], dtype=np.int64)
    col_list = np.empty(cols.shape[0], dtype=np.int64)
    for s in range(circle.shape[0]):
        n_rows = 0
        for k in range(rows.shape[0]):
            if u_visible[s, rows[k]]:
                row_list[n_rows] = k
                n_rows += 1
        if n_rows == 0:
            continue
        d = direction[s]
        partner = s + 1 if d > 0 else s - 1
        n_cols = 0
        for k in range(cols.shape[0]):
            if t_visible[partner, cols[k]]:
                col_list[n_cols] = k
                n_cols += 1
        radius = radii[circle[s]]
        for a in range(n_rows):
            k = row_list[a]
            r = rows[k]
            start, limit, tangent = u_angle[s, r], u_reach[s, r] + angle_tol, u_tangent[s, r]
            for b in range(n_cols):
                c = cols[col_list[b]]
                sweep = _mod_two_pi(d * (t_angle[partner, c] - start))
                if sweep <= limit:
                    cost = tangent + radius * sweep + t_tangent[partner, c]
                    if cost < out[k, col_list[b]]:
                        out[k, col_list[b]] = cost


def single_arcs(slots_u, slots_t, radii: np.ndarray, rows: np.ndarray, cols: np.ndarray, angle_tol: float,
                out: np.ndarray) -> None:
    """In place, out[k, l] = min(out[k, l], UAV rows[k] -> tangent -> one boundary arc -> tangent ->
    task cols[l]) over every slot: the single-arc loop of ``blocked._tile``, expression for expression."""
    _single_arcs(slots_u.circle, slots_u.direction, radii, slots_u.visible, slots_u.angle, slots_u.reach,
                 slots_u.tangent, slots_t.visible, slots_t.angle, slots_t.tangent,
                 np.ascontiguousarray(rows, dtype=np.int64), np.ascontiguousarray(cols, dtype=np.int64),
                 angle_tol, out)


@njit(cache=True, nogil=True)
def graph_distances(indptr, indices, weights, sources, target_column, n_targets):  # pragma: no cover
    """Dijkstra (binary heap, lazy deletion) from each of ``sources`` over a CSR graph holding
    every edge in both directions; row s of the result holds the distances to the nodes whose
    ``target_column`` is >= 0, in that column, inf where unreachable. Each search stops once every
    target is settled. It releases the GIL, so blocks of sources run on threads in parallel."""
    n_nodes = indptr.shape[0] - 1
    out = np.full((sources.shape[0], n_targets), np.inf)
    dist = np.empty(n_nodes)
    done = np.empty(n_nodes, dtype=np.bool_)
    capacity = indices.shape[0] + 1
    heap_key = np.empty(capacity)
    heap_node = np.empty(capacity, dtype=np.int64)
    for s in range(sources.shape[0]):
        dist[:] = np.inf
        done[:] = False
        source = sources[s]
        dist[source] = 0.0
        heap_key[0], heap_node[0] = 0.0, source
        size, settled = 1, 0
        while size > 0 and settled < n_targets:
            key, node = heap_key[0], heap_node[0]
            size -= 1
            if size > 0:  # move the last entry to the root and sift it down
                last_key, last_node = heap_key[size], heap_node[size]
                at = 0
                while True:
                    child = 2 * at + 1
                    if child >= size:
                        break
                    if child + 1 < size and heap_key[child + 1] < heap_key[child]:
                        child += 1
                    if heap_key[child] >= last_key:
                        break
                    heap_key[at], heap_node[at] = heap_key[child], heap_node[child]
                    at = child
                heap_key[at], heap_node[at] = last_key, last_node
            if done[node]:
                continue
            done[node] = True
            column = target_column[node]
            if column >= 0:
                out[s, column] = key
                settled += 1
            for e in range(indptr[node], indptr[node + 1]):
                other = indices[e]
                candidate = key + weights[e]
                if candidate < dist[other]:
                    dist[other] = candidate
                    at = size  # push and sift up
                    size += 1
                    while at > 0:
                        parent = (at - 1) // 2
                        if heap_key[parent] <= candidate:
                            break
                        heap_key[at], heap_node[at] = heap_key[parent], heap_node[parent]
                        at = parent
                    heap_key[at], heap_node[at] = candidate, other
    return out
