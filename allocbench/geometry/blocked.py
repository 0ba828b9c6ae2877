"""The exact distance matrix in bounded memory: tiles of UAVs x tasks, zones culled per tile for the
straight segments, and the tiles spread over threads (numpy releases the GIL in its kernels).

Every entry is the same minimum of the same candidates as :meth:`ZoneGraph.distance_matrix_reference`
(the whole-matrix computation), computed with the same floating-point expressions, so the output
is identical; only the order of the work and the memory it holds change:

* UAVs and tasks are put in Morton (Z-curve) order, so a block of consecutive points is compact;
* the straight segment of a pair can only enter a zone that comes within its radius of the segment
  joining the two blocks' centroids, widened by the larger block radius (every segment between the
  two blocks lies within that distance of it), so the other zones are skipped for the tile;
* the graph part holds one block of UAV-to-exit-node distances at a time (block x exit nodes).
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor

import numpy as np
from numpy.typing import NDArray
from scipy.sparse.csgraph import shortest_path

from allocbench.geometry.segments import SAFE_RTOL, segment_crosses_link, segment_free
from allocbench.geometry.zone_graph import _DIST_BLOCK, ANGLE_TOL, ZoneGraph, _Slots, _wrap, compiled_kernel

ROW_BLOCK = 128
COL_BLOCK = 512
KERNEL_WORK = 20_000_000  # pair x zone tests from which the compiled kernel is used


def morton_order(points: NDArray[np.float64]) -> NDArray[np.int64]:
    """Indices of ``points`` along a Z-order curve over their bounding box (16 bits per axis)."""
    if len(points) == 0:
        return np.zeros(0, dtype=np.int64)
    low, high = points.min(axis=0), points.max(axis=0)
    span = np.where(high > low, high - low, 1.0)
    q = np.minimum(((points - low) / span * 65535).astype(np.uint64), 65535)

    def spread(x):
        x = (x | (x << np.uint64(8))) & np.uint64(0x00FF00FF)
        x = (x | (x << np.uint64(4))) & np.uint64(0x0F0F0F0F)
        x = (x | (x << np.uint64(2))) & np.uint64(0x33333333)
        return (x | (x << np.uint64(1))) & np.uint64(0x55555555)
    return np.argsort(spread(q[:, 0]) | (spread(q[:, 1]) << np.uint64(1)), kind="stable")


def _disc(points: NDArray[np.float64]) -> tuple[NDArray[np.float64], float]:
    centre = points.mean(axis=0)
    return centre, float(np.hypot(*(points - centre).T).max())


def zones_near(a: NDArray[np.float64], b: NDArray[np.float64], centers: NDArray[np.float64],
               radii: NDArray[np.float64]) -> NDArray[np.bool_]:
    """Zones that a segment from a point of ``a`` to a point of ``b`` may enter (a safe superset)."""
    (ca, ra), (cb, rb) = _disc(a), _disc(b)
    d = cb - ca
    length2 = float(d @ d)
    w = centers - ca
    t = np.clip((w @ d) / length2, 0.0, 1.0) if length2 > 0 else np.zeros(len(centers))
    gap = np.hypot(w[:, 0] - t * d[0], w[:, 1] - t * d[1])
    scale = np.abs(centers).max(initial=0.0) + radii.max(initial=0.0) + max(ra, rb) + 1.0
    return gap < radii + max(ra, rb) + 1e-9 * scale


def _both_ways(graph: ZoneGraph) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.float64]]:
    """The graph's edges in both directions as CSR arrays (indptr, indices, weights), as
    ``shortest_path(..., directed=False)`` reads them; parallel edges are kept (Dijkstra takes the least)."""
    coo = graph.graph.tocoo()
    tails = np.concatenate([coo.row, coo.col]).astype(np.int64)
    heads = np.concatenate([coo.col, coo.row]).astype(np.int64)
    weights = np.concatenate([coo.data, coo.data]).astype(np.float64)
    order = np.argsort(tails, kind="stable")
    indptr = np.searchsorted(tails[order], np.arange(graph.n_nodes + 1)).astype(np.int64)
    return indptr, heads[order], weights[order]


def _exit_tables(graph: ZoneGraph, su: _Slots, st: _Slots, workers: int = 1, compiled: bool = False):
    """Entry and exit nodes, their positions per slot, and entry x exit graph distances (scipy's
    Dijkstra, or with ``compiled`` numba's, which releases the GIL so the threads split it)."""
    entry_nodes = np.unique(su.node[su.node >= 0])
    exit_nodes = np.unique(st.node[st.node >= 0])
    if len(entry_nodes) == 0 or len(exit_nodes) == 0:
        return None
    entry_pos = np.searchsorted(entry_nodes, np.maximum(su.node, 0))
    exit_pos = np.minimum(np.searchsorted(exit_nodes, np.maximum(st.node, 0)), len(exit_nodes) - 1)
    step = max(1, min(_DIST_BLOCK // max(1, graph.n_nodes), -(-len(entry_nodes) // max(1, workers))))
    if compiled:
        from allocbench.geometry.kernels import graph_distances
        indptr, heads, weights = _both_ways(graph)
        target_column = np.full(graph.n_nodes, -1, dtype=np.int64)
        target_column[exit_nodes] = np.arange(len(exit_nodes))

        def distances(lo: int) -> NDArray[np.float64]:
            return graph_distances(indptr, heads, weights, entry_nodes[lo:lo + step].astype(np.int64),
                                   target_column, len(exit_nodes))
    else:
        def distances(lo: int) -> NDArray[np.float64]:
            return shortest_path(graph.graph, method="D", directed=False,
                                 indices=entry_nodes[lo:lo + step])[:, exit_nodes]
    starts = range(0, len(entry_nodes), step)
    if workers > 1 and len(starts) > 1:
        with ThreadPoolExecutor(workers) as pool:
            parts = list(pool.map(distances, starts))
    else:
        parts = [distances(lo) for lo in starts]
    return entry_pos, exit_pos, np.concatenate(parts)


def _tile(graph: ZoneGraph, uavs, tasks, su: _Slots, st: _Slots, rows, cols, reach, kernel=None
          ) -> NDArray[np.float64]:
    """Distances of one tile (rows x cols, original indices), as the whole-matrix code computes them."""
    start, end = uavs[rows], tasks[cols]
    straight = np.hypot(start[:, None, 0] - end[None, :, 0], start[:, None, 1] - end[None, :, 1])
    near = zones_near(start, end, graph.centers, graph.radii)
    links = graph.links[near[graph.links].all(axis=1)] if len(graph.links) else graph.links
    if kernel is None:
        free = segment_free(start[:, None, :], end[None, :, :], graph.centers[near], graph.radii[near],
                            np.searchsorted(np.flatnonzero(near), links) if len(links) else links)
    else:
        kept = np.flatnonzero(near)
        kept = kept[np.argsort(-graph.radii[kept], kind="stable")]  # big zones first: earlier exits
        free = kernel(start, end, graph.centers[kept], (graph.radii[kept] * (1 - SAFE_RTOL)) ** 2)
        for a, b in links:
            free &= ~segment_crosses_link(start[:, None, :], end[None, :, :], graph.centers[a], graph.centers[b])
    out = np.where(free, straight, np.inf)
    if not graph.alive.any():
        return out
    if kernel is not None:
        from allocbench.geometry.kernels import single_arcs
        single_arcs(su, st, graph.radii, rows, cols, ANGLE_TOL, out)
    else:
        for s in range(len(su.circle)):  # a single arc: UAV tangent -> boundary arc -> task tangent
            r_local = np.flatnonzero(su.visible[s, rows])
            if len(r_local) == 0:
                continue
            partner = s + 1 if su.direction[s] > 0 else s - 1
            c_local = np.flatnonzero(st.visible[partner, cols])
            if len(c_local) == 0:
                continue
            ri, cj = rows[r_local], cols[c_local]
            d = su.direction[s]
            sweep = _wrap(d * (st.angle[partner, cj][None, :] - su.angle[s, ri][:, None]))
            ok = sweep <= su.reach[s, ri][:, None] + ANGLE_TOL
            cost = su.tangent[s, ri][:, None] + graph.radii[su.circle[s]] * sweep + st.tangent[partner, cj][None, :]
            block = out[np.ix_(r_local, c_local)]
            out[np.ix_(r_local, c_local)] = np.where(ok, np.minimum(block, cost), block)
    if reach is not None and kernel is not None:
        from allocbench.geometry.kernels import exit_min
        exit_min(reach[0], st.node_cost, reach[1], cols, out)
    elif reach is not None:
        reach_rows, exit_pos = reach
        for s in range(len(st.circle)):  # entry -> graph path -> exit
            c_local = np.flatnonzero(np.isfinite(st.node_cost[s, cols]))
            if len(c_local):
                cj = cols[c_local]
                cand = reach_rows[:, exit_pos[s, cj]] + st.node_cost[s, cj][None, :]
                out[:, c_local] = np.minimum(out[:, c_local], cand)
    return out


def _reach_rows(su: _Slots, rows, entry_pos, between) -> NDArray[np.float64]:
    """Least cost from each UAV of ``rows`` to each exit node (entry tangent + arc + graph path)."""
    reach = np.full((len(rows), between.shape[1]), np.inf)
    for s in range(len(su.circle)):
        r_local = np.flatnonzero(np.isfinite(su.node_cost[s, rows]))
        if len(r_local):
            ri = rows[r_local]
            cand = su.node_cost[s, ri, None] + between[entry_pos[s, ri]]
            reach[r_local] = np.minimum(reach[r_local], cand)
    return reach


def blocked_distance_matrix(graph: ZoneGraph, uavs: NDArray[np.float64], tasks: NDArray[np.float64],
                            workers: int | None = None, row_block: int = ROW_BLOCK,
                            col_block: int = COL_BLOCK, compiled: bool | None = None) -> NDArray[np.float64]:
    """Shortest zone-avoiding flight lengths, UAVs x tasks, tile by tile over ``workers`` threads
    (default: the CPUs this process may use). ``compiled`` chooses numba's kernel for the straight
    segments (True), the numpy one (False), or by size (None: the kernel from KERNEL_WORK pair-zone
    tests on, where it repays numba's 0.3 s import)."""
    n, m = len(uavs), len(tasks)
    out = np.empty((n, m))
    if n == 0 or m == 0:
        return out
    use_kernel = compiled if compiled is not None else n * m * len(graph.radii) >= KERNEL_WORK
    kernel = compiled_kernel() if use_kernel else None
    if workers is None:
        workers = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    alive = bool(graph.alive.any())
    su = st = tables = None
    if alive:
        if workers > 1:  # the segment tests of the attachments release the GIL
            with ThreadPoolExecutor(2) as pool:
                su, st = pool.map(lambda points: graph._slots(points, kernel is not None), (uavs, tasks))
        else:
            su, st = graph._slots(uavs, kernel is not None), graph._slots(tasks, kernel is not None)
        tables = _exit_tables(graph, su, st, workers, compiled=kernel is not None)
    row_order, col_order = morton_order(uavs), morton_order(tasks)
    col_blocks = [col_order[k:k + col_block] for k in range(0, m, col_block)]

    def row_block_job(rows: NDArray[np.int64]) -> None:
        reach = None
        if tables is not None:
            entry_pos, exit_pos, between = tables
            if kernel is not None:
                from allocbench.geometry.kernels import reach_rows
                reach = (reach_rows(su.node_cost, entry_pos, between, rows), exit_pos)
            else:
                reach = (_reach_rows(su, rows, entry_pos, between), exit_pos)
        for cols in col_blocks:
            out[np.ix_(rows, cols)] = _tile(graph, uavs, tasks, su, st, rows, cols, reach, kernel)

    blocks = [row_order[k:k + row_block] for k in range(0, n, row_block)]
    workers = max(1, min(workers, len(blocks)))
    if workers == 1:
        for rows in blocks:
            row_block_job(rows)
    else:
        with ThreadPoolExecutor(workers) as pool:
            for future in [pool.submit(row_block_job, rows) for rows in blocks]:
                future.result()
    return out
