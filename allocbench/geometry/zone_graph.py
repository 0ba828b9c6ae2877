"""The tangent visibility graph of a set of circular no-fly zones, and exact shortest paths on it.

The shortest path between two points that avoids the interiors of a union of discs consists of
straight segments tangent to the discs and arcs of their boundaries [1]_. We build, once per zone
set, the small graph whose nodes are the endpoints of obstacle-free bitangents (outer bitangents of
every pair of zones, inner ones of disjoint pairs) and whose edges are those bitangents plus the
free boundary arcs between consecutive nodes of a circle. A UAV or task attaches to each circle at
its two tangent points and slides along the boundary, in the direction its tangent sets, to the
next node. The distance is the least of: the direct segment (where free), a single arc shared by
the UAV's and the task's tangents on one circle, and entry + graph shortest path + exit, combined
for all pairs by a min-plus product.

Arc validity is decided exactly from the angles where circles intersect, never by sampling: a
boundary arc is free while it stays out of every other disc's open interior. Zones that touch
(centre distance equal to the sum of radii within JOIN_RTOL) count as joined, so no path slips
through their contact point.

References
----------
.. [1] L. P. Chew, "Planning the shortest path for a disc in O(n^2 log n) time", Proc. 1st ACM
   Symposium on Computational Geometry (1985), 214-220.
.. [2] T. Lozano-Perez and M. A. Wesley, "An algorithm for planning collision-free paths among
   polyhedral obstacles", Communications of the ACM 22(10) (1979), 560-570.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import shortest_path

from allocbench.geometry.segments import JOIN_RTOL, SAFE_RTOL, segment_free, touching_pairs

TWO_PI = 2.0 * math.pi
ANGLE_TOL = 1e-12
_DIST_BLOCK = 1 << 22  # graph distances held at once (entry nodes x graph nodes)


def compiled_kernel():
    """numba's compiled pair-against-zones test, or None where numba cannot be imported."""
    try:
        from allocbench.geometry.kernels import free_pairs
    except ImportError:  # numba missing or broken on this platform: the numpy path gives the same answers
        return None
    return free_pairs


@dataclass(frozen=True)
class Segment:
    """A straight piece of a flight path."""

    start: tuple[float, float]
    end: tuple[float, float]

    @property
    def length(self) -> float:
        return math.dist(self.start, self.end)


@dataclass(frozen=True)
class Arc:
    """A piece of a zone's boundary; ``sweep`` > 0 runs counter-clockwise from ``start_angle``."""

    center: tuple[float, float]
    radius: float
    start_angle: float
    sweep: float

    @property
    def length(self) -> float:
        return self.radius * abs(self.sweep)

    def points(self, count: int = 32) -> NDArray[np.float64]:
        angles = self.start_angle + np.linspace(0.0, self.sweep, count)
        return np.column_stack([self.center[0] + self.radius * np.cos(angles),
                                self.center[1] + self.radius * np.sin(angles)])


Piece = Segment | Arc


@dataclass(frozen=True)
class _Slots:
    """Attachments of a set of points to every live circle, one slot per (circle, direction)."""

    circle: NDArray[np.int64]      # (S,)
    direction: NDArray[np.int64]   # (S,) +1 counter-clockwise, -1 clockwise
    angle: NDArray[np.float64]     # (S, p) tangent point angle
    tangent: NDArray[np.float64]   # (S, p) tangent segment length
    visible: NDArray[np.bool_]     # (S, p) tangent segment free
    reach: NDArray[np.float64]     # (S, p) free sweep (radians) from the tangent point onward
    node: NDArray[np.int64]        # (S, p) next graph node in the slot's direction (or -1)
    node_cost: NDArray[np.float64]  # (S, p) tangent + arc to that node (inf when not usable)


def _wrap(angle: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.mod(angle, TWO_PI)


class ZoneGraph:
    """The tangent visibility graph of a set of circular zones; reusable for any points."""

    def __init__(self, centers: NDArray[np.float64], radii: NDArray[np.float64]) -> None:
        self.centers = np.asarray(centers, dtype=float).reshape(-1, 2)
        self.radii = np.asarray(radii, dtype=float).reshape(-1)
        self.links = touching_pairs(self.centers, self.radii)
        self.alive, self._blocks = self._blocked_intervals()
        self._build_graph()

    # -- zone interactions ------------------------------------------------------------------
    def _blocked_intervals(self) -> tuple[NDArray[np.bool_], list[tuple[NDArray[np.float64], NDArray[np.float64]]]]:
        """Per circle, the angular intervals (centre, half-width) covered by other open discs."""
        k = len(self.radii)
        alive = np.ones(k, dtype=bool)
        blocks = []
        for i in range(k):
            mids, halves = [], []
            for j in range(k):
                if j == i:
                    continue
                offset = self.centers[j] - self.centers[i]
                dist = math.hypot(*offset)
                r_i, r_j = self.radii[i], self.radii[j]
                if dist + r_i <= r_j * (1 + 1e-12):
                    # circle i lies in disc j: its boundary is forbidden. Two circles within that
                    # tolerance of each other (identical, or concentric with radii 1e-12 apart) each
                    # lie in the other: the larger (then the first) is kept, or no circle would be
                    mutual = dist + r_j <= r_i * (1 + 1e-12)
                    if not mutual or (r_i, -i) < (r_j, -j):
                        alive[i] = False
                    continue
                if dist > (r_i + r_j) * (1 + JOIN_RTOL) or dist + r_j <= r_i:
                    continue
                cos_half = (r_i * r_i + dist * dist - r_j * r_j) / (2 * r_i * dist)
                mids.append(math.atan2(offset[1], offset[0]))
                halves.append(math.acos(min(1.0, max(-1.0, cos_half))))
            blocks.append((np.array(mids), np.array(halves)))
        return alive, blocks

    def _reach(self, circle: int, angle: NDArray[np.float64], direction: int) -> NDArray[np.float64]:
        """Free sweep in radians from ``angle`` along ``circle`` before another disc is entered."""
        mids, halves = self._blocks[circle]
        reach = np.full(np.shape(angle), np.inf)
        for mid, half in zip(mids, halves):
            rel = np.mod(angle - mid + math.pi, TWO_PI) - math.pi   # in [-pi, pi)
            # A point on the interval's edge (where the circles cross) is outside the other disc;
            # rounding must not put it inside, nor wrap its zero distance to the edge to 2 pi.
            inside = np.abs(rel) < half - ANGLE_TOL
            hit = _wrap(direction * (mid - angle) - half)
            hit = np.where(hit > TWO_PI - ANGLE_TOL, 0.0, hit)
            reach = np.minimum(reach, np.where(inside, 0.0, hit))
        return reach

    # -- the graph of bitangents ------------------------------------------------------------
    def _build_graph(self) -> None:
        c, r = self.centers, self.radii
        live = np.flatnonzero(self.alive)
        tangents = []  # (circle a, angle on a, circle b, angle on b)
        if len(live) >= 2:
            ia, ib = np.triu_indices(len(live), 1)
            a, b = live[ia], live[ib]
            offset = c[b] - c[a]
            dist = np.hypot(offset[:, 0], offset[:, 1])
            theta = np.arctan2(offset[:, 1], offset[:, 0])
            outer = dist > np.abs(r[a] - r[b])
            gamma = np.arccos(np.clip((r[a] - r[b]) / np.where(outer, dist, 1.0), -1, 1))
            for sign in (1.0, -1.0):
                phi = theta + sign * gamma
                tangents.append((a[outer], phi[outer], b[outer], phi[outer]))
            inner = dist > (r[a] + r[b]) * (1 + JOIN_RTOL)
            gamma = np.arccos(np.clip((r[a] + r[b]) / np.where(inner, dist, 1.0), -1, 1))
            for sign in (1.0, -1.0):
                phi = theta + sign * gamma
                tangents.append((a[inner], phi[inner], b[inner], phi[inner] + math.pi))
        if tangents:
            ca, pa, cb, pb = (np.concatenate(parts) for parts in zip(*tangents))
        else:
            ca = cb = np.zeros(0, dtype=np.int64)
            pa = pb = np.zeros(0)
        pa, pb = _wrap(pa), _wrap(pb)
        start = c[ca] + r[ca, None] * np.column_stack([np.cos(pa), np.sin(pa)])
        end = c[cb] + r[cb, None] * np.column_stack([np.cos(pb), np.sin(pb)])
        free = segment_free(start, end, c, r, self.links) if len(ca) else np.zeros(0, dtype=bool)
        ca, pa, cb, pb, start, end = ca[free], pa[free], cb[free], pb[free], start[free], end[free]

        n_tan = len(ca)
        self.node_circle = np.concatenate([ca, cb]).astype(np.int64)
        self.node_angle = np.concatenate([pa, pb])
        self.node_xy = np.concatenate([start, end]) if n_tan else np.zeros((0, 2))
        n_nodes = len(self.node_circle)
        edge_a = [np.arange(n_tan)]
        edge_b = [np.arange(n_tan) + n_tan]
        edge_w = [np.hypot(*(end - start).T) if n_tan else np.zeros(0)]
        edge_sweep = [np.zeros(n_tan)]  # 0 marks a straight bitangent

        self._circle_nodes: list[NDArray[np.int64]] = []
        self._circle_angles: list[NDArray[np.float64]] = []
        for i in range(len(r)):
            ids = np.flatnonzero(self.node_circle == i)
            ids = ids[np.argsort(self.node_angle[ids], kind="stable")]
            self._circle_nodes.append(ids)
            self._circle_angles.append(self.node_angle[ids])
            if len(ids) < 2:
                continue
            angles = self.node_angle[ids]
            sweep = np.diff(np.append(angles, angles[0] + TWO_PI))
            ok = sweep <= self._reach(i, angles, +1) + ANGLE_TOL
            nxt = np.roll(ids, -1)
            edge_a.append(ids[ok])
            edge_b.append(nxt[ok])
            edge_w.append(r[i] * sweep[ok])
            edge_sweep.append(sweep[ok])

        ea, eb = np.concatenate(edge_a), np.concatenate(edge_b)
        ew, es = np.concatenate(edge_w), np.concatenate(edge_sweep)
        # Keep, per unordered node pair, only the cheapest edge (two arcs may join two nodes).
        lo, hi = np.minimum(ea, eb), np.maximum(ea, eb)
        order = np.lexsort((ew, hi, lo))
        lo, hi, ea, ew, es = lo[order], hi[order], ea[order], ew[order], es[order]
        first = np.ones(len(lo), dtype=bool)
        first[1:] = (lo[1:] != lo[:-1]) | (hi[1:] != hi[:-1])
        lo, hi, ea, ew, es = lo[first], hi[first], ea[first], ew[first], es[first]
        # sweep from lo to hi: arcs were recorded counter-clockwise from ea
        self._edge_sweep = {(int(x), int(y)): float(s if e == x else -s)
                            for x, y, e, s in zip(lo, hi, ea, es)}
        weights = np.maximum(ew, 1e-300)  # csgraph keeps explicit entries; avoid exact zeros anyway
        self.graph = coo_matrix((np.concatenate([weights, weights]),
                                 (np.concatenate([lo, hi]), np.concatenate([hi, lo]))),
                                shape=(n_nodes, n_nodes)).tocsr()

    @property
    def n_nodes(self) -> int:
        return len(self.node_circle)

    # -- attaching points -------------------------------------------------------------------
    def _free(self, starts: NDArray[np.float64], ends: NDArray[np.float64], compiled: bool) -> NDArray[np.bool_]:
        """:func:`segment_free` of segments starts[k] -> ends[k]; by numba's kernel when ``compiled``
        (the same arithmetic, so the same booleans)."""
        if compiled:
            if compiled_kernel() is not None:
                from allocbench.geometry.kernels import free_segments
                from allocbench.geometry.segments import segment_crosses_link
                order = np.argsort(-self.radii, kind="stable")  # big zones first: earlier exits
                free = free_segments(starts, ends, self.centers[order], (self.radii[order] * (1 - SAFE_RTOL)) ** 2)
                for a, b in self.links:
                    free &= ~segment_crosses_link(starts, ends, self.centers[a], self.centers[b])
                return free
        return segment_free(starts, ends, self.centers, self.radii, self.links)

    def _slots(self, points: NDArray[np.float64], compiled: bool = False) -> _Slots:
        c, r = self.centers, self.radii
        live = np.flatnonzero(self.alive)
        p = len(points)
        circles = np.repeat(live, 2)
        directions = np.tile(np.array([1, -1]), len(live))
        n_slots = len(circles)
        angle = np.zeros((n_slots, p))
        tangent = np.zeros((n_slots, p))
        visible = np.zeros((n_slots, p), dtype=bool)
        reach = np.zeros((n_slots, p))
        node = np.full((n_slots, p), -1, dtype=np.int64)
        node_cost = np.full((n_slots, p), np.inf)
        for s, (i, d) in enumerate(zip(circles, directions)):
            w = points - c[i]
            rho = np.hypot(w[:, 0], w[:, 1])
            outside = rho >= r[i] * (1 - SAFE_RTOL)
            # tangent length and angle from one quantity: sqrt((rho - r)(rho + r)) has no cancellation
            # for points on or near the boundary, and atan2 keeps the angle consistent with it
            length = np.sqrt(np.maximum(rho - r[i], 0.0) * (rho + r[i]))
            beta = np.arctan2(length, r[i])
            alpha = _wrap(np.arctan2(w[:, 1], w[:, 0]) + d * beta)
            touch = c[i] + r[i] * np.column_stack([np.cos(alpha), np.sin(alpha)])
            angle[s] = alpha
            tangent[s] = length
            visible[s] = outside & self._free(points, touch, compiled)
            reach[s] = self._reach(int(i), alpha, int(d))
            visible[s] &= reach[s] > 0
            ids, node_angles = self._circle_nodes[i], self._circle_angles[i]
            if len(ids) == 0:
                continue
            if d > 0:
                pos = np.searchsorted(node_angles, alpha, side="left") % len(ids)
                sweep = _wrap(node_angles[pos] - alpha)
            else:
                pos = (np.searchsorted(node_angles, alpha, side="right") - 1) % len(ids)
                sweep = _wrap(alpha - node_angles[pos])
            usable = visible[s] & (sweep <= reach[s] + ANGLE_TOL)
            node[s] = np.where(usable, ids[pos], -1)
            node_cost[s] = np.where(usable, tangent[s] + r[i] * sweep, np.inf)
        return _Slots(circles, directions, angle, tangent, visible, reach, node, node_cost)

    # -- distances --------------------------------------------------------------------------
    def distance_matrix_reference(self, uavs: NDArray[np.float64], tasks: NDArray[np.float64]) -> NDArray[np.float64]:
        """The whole-matrix computation (every zone against every pair at once): the reference the
        blocked one is tested and benchmarked against. Memory grows as about ten n x m arrays."""
        uavs = np.asarray(uavs, dtype=float).reshape(-1, 2)
        tasks = np.asarray(tasks, dtype=float).reshape(-1, 2)
        straight = np.hypot(uavs[:, None, 0] - tasks[None, :, 0], uavs[:, None, 1] - tasks[None, :, 1])
        free = segment_free(uavs[:, None, :], tasks[None, :, :], self.centers, self.radii, self.links)
        out = np.where(free, straight, np.inf)
        if not self.alive.any():
            return out
        su, st = self._slots(uavs), self._slots(tasks)
        self._add_single_arcs(out, su, st)
        self._add_graph_paths(out, su, st)
        return out

    def _add_single_arcs(self, out: NDArray[np.float64], su: _Slots, st: _Slots) -> None:
        """UAV tangent -> one boundary arc -> task tangent, on each circle and direction."""
        for s in range(len(su.circle)):
            rows = np.flatnonzero(su.visible[s])
            if len(rows) == 0:
                continue
            partner = s + 1 if su.direction[s] > 0 else s - 1  # same circle, opposite direction
            cols = np.flatnonzero(st.visible[partner])
            if len(cols) == 0:
                continue
            d = su.direction[s]
            sweep = _wrap(d * (st.angle[partner, cols][None, :] - su.angle[s, rows][:, None]))
            ok = sweep <= su.reach[s, rows][:, None] + ANGLE_TOL
            cost = (su.tangent[s, rows][:, None] + self.radii[su.circle[s]] * sweep
                    + st.tangent[partner, cols][None, :])
            block = out[np.ix_(rows, cols)]
            out[np.ix_(rows, cols)] = np.where(ok, np.minimum(block, cost), block)

    def _add_graph_paths(self, out: NDArray[np.float64], su: _Slots, st: _Slots) -> None:
        """UAV entry -> shortest path in the bitangent graph -> task exit, as a min-plus product.

        ``reach[u, y]`` is the least cost from UAV u to exit node y. Dijkstra runs from blocks of
        entry nodes (one multi-source pass per block), so at most _DIST_BLOCK distances are held.
        """
        entry_nodes = np.unique(su.node[su.node >= 0])
        exit_nodes = np.unique(st.node[st.node >= 0])
        if len(entry_nodes) == 0 or len(exit_nodes) == 0:
            return
        entry_pos = np.searchsorted(entry_nodes, np.maximum(su.node, 0))
        exit_pos = np.minimum(np.searchsorted(exit_nodes, np.maximum(st.node, 0)), len(exit_nodes) - 1)
        reach = np.full((out.shape[0], len(exit_nodes)), np.inf)
        block = max(1, _DIST_BLOCK // max(1, self.n_nodes))
        for lo in range(0, len(entry_nodes), block):
            hi = min(len(entry_nodes), lo + block)
            between = shortest_path(self.graph, method="D", directed=False,
                                    indices=entry_nodes[lo:hi])[:, exit_nodes]
            for s in range(len(su.circle)):
                rows = np.flatnonzero(np.isfinite(su.node_cost[s]) & (entry_pos[s] >= lo) & (entry_pos[s] < hi))
                if len(rows):
                    cand = su.node_cost[s, rows, None] + between[entry_pos[s, rows] - lo]
                    reach[rows] = np.minimum(reach[rows], cand)
        for s in range(len(st.circle)):
            cols = np.flatnonzero(np.isfinite(st.node_cost[s]))
            if len(cols):
                cand = reach[:, exit_pos[s, cols]] + st.node_cost[s, cols][None, :]
                out[:, cols] = np.minimum(out[:, cols], cand)

    # -- one path ---------------------------------------------------------------------------
    def path(self, start: NDArray[np.float64], end: NDArray[np.float64]) -> list[Piece] | None:
        """The pieces of a shortest zone-avoiding path from ``start`` to ``end`` (None if none)."""
        start = np.asarray(start, dtype=float).reshape(1, 2)
        end = np.asarray(end, dtype=float).reshape(1, 2)
        p0, p1 = (float(start[0, 0]), float(start[0, 1])), (float(end[0, 0]), float(end[0, 1]))
        best: tuple[float, list[Piece]] = (math.inf, [])
        if segment_free(start, end, self.centers, self.radii, self.links)[0]:
            best = (math.dist(p0, p1), [Segment(p0, p1)])
        if not self.alive.any():
            return best[1] if math.isfinite(best[0]) else None
        su, st = self._slots(start), self._slots(end)
        c, r = self.centers, self.radii

        def touch(i: int, ang: float) -> tuple[float, float]:
            return (float(c[i, 0] + r[i] * math.cos(ang)), float(c[i, 1] + r[i] * math.sin(ang)))

        for s in range(len(su.circle)):
            partner = s + 1 if su.direction[s] > 0 else s - 1
            if not (su.visible[s, 0] and st.visible[partner, 0]):
                continue
            i, d = int(su.circle[s]), int(su.direction[s])
            a0, a1 = su.angle[s, 0], st.angle[partner, 0]
            sweep = float(_wrap(d * (a1 - a0)))
            if sweep > su.reach[s, 0] + ANGLE_TOL:
                continue
            cost = su.tangent[s, 0] + r[i] * sweep + st.tangent[partner, 0]
            if cost < best[0]:
                best = (cost, [Segment(p0, touch(i, a0)), Arc((float(c[i, 0]), float(c[i, 1])), float(r[i]),
                                                              float(a0), d * sweep),
                               Segment(touch(i, a1), p1)])
        for s in np.flatnonzero(np.isfinite(su.node_cost[:, 0])):
            first = int(su.node[s, 0])
            dist, pred = shortest_path(self.graph, method="D", directed=False, indices=[first],
                                       return_predecessors=True)
            for e in np.flatnonzero(np.isfinite(st.node_cost[:, 0])):
                last = int(st.node[e, 0])
                cost = su.node_cost[s, 0] + dist[0, last] + st.node_cost[e, 0]
                if cost >= best[0]:
                    continue
                chain = [last]
                while chain[-1] != first:
                    chain.append(int(pred[0, chain[-1]]))
                chain.reverse()
                i, d = int(su.circle[s]), int(su.direction[s])
                a0 = su.angle[s, 0]
                pieces: list[Piece] = [Segment(p0, touch(i, a0)),
                                       Arc((float(c[i, 0]), float(c[i, 1])), float(r[i]), float(a0),
                                           float(d * _wrap(d * (self.node_angle[first] - a0))))]
                for x, y in zip(chain[:-1], chain[1:]):
                    sweep = self._edge_sweep[(min(x, y), max(x, y))]
                    if sweep == 0.0:
                        pieces.append(Segment(tuple(map(float, self.node_xy[x])), tuple(map(float, self.node_xy[y]))))
                    else:
                        circle = int(self.node_circle[x])
                        pieces.append(Arc((float(c[circle, 0]), float(c[circle, 1])), float(r[circle]),
                                          float(self.node_angle[x]),
                                          sweep if x < y else -sweep))
                j, dj = int(st.circle[e]), int(st.direction[e])
                a1 = st.angle[e, 0]
                back = float(_wrap(dj * (self.node_angle[last] - a1)))
                pieces.append(Arc((float(c[j, 0]), float(c[j, 1])), float(r[j]), float(self.node_angle[last]),
                                  -dj * back))
                pieces.append(Segment(touch(j, a1), p1))
                best = (cost, pieces)
        if not math.isfinite(best[0]):
            return None
        return [piece for piece in best[1] if piece.length > 0]
