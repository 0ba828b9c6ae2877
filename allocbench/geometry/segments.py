"""Vectorised segment-versus-circle tests shared by the fast and exact models."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

# A segment whose distance to a centre is >= radius * (1 - SAFE_RTOL) does not enter the zone:
# tangents computed in floating point land a few ulps either side of the radius.
SAFE_RTOL = 1e-9
# Zones whose centres are within (r_a + r_b) * (1 + JOIN_RTOL) touch or overlap: no path between them.
JOIN_RTOL = 1e-9
# Overlaps shallower than this (relative to r_a + r_b) still get the explicit link test.
TOUCH_RTOL = 1e-6


def segment_center_dist2(starts: NDArray[np.float64], ends: NDArray[np.float64],
                         center: NDArray[np.float64]) -> NDArray[np.float64]:
    """Squared distance from ``center`` to each segment ``starts[...] -> ends[...]`` (broadcasting)."""
    dx = ends[..., 0] - starts[..., 0]
    dy = ends[..., 1] - starts[..., 1]
    ax = center[0] - starts[..., 0]
    ay = center[1] - starts[..., 1]
    length2 = dx * dx + dy * dy
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.where(length2 > 0, (ax * dx + ay * dy) / np.where(length2 > 0, length2, 1.0), 0.0)
    np.clip(t, 0.0, 1.0, out=t)
    ex = ax - t * dx
    ey = ay - t * dy
    return ex * ex + ey * ey


def segment_enters(starts: NDArray[np.float64], ends: NDArray[np.float64],
                   center: NDArray[np.float64], radius: float) -> NDArray[np.bool_]:
    """True where the segment enters the open disc (a tangent or a boundary touch is safe)."""
    limit = (radius * (1 - SAFE_RTOL)) ** 2
    return segment_center_dist2(starts, ends, center) < limit


def touching_pairs(centers: NDArray[np.float64], radii: NDArray[np.float64]) -> NDArray[np.int64]:
    """Index pairs (a, b), a < b, of zones that touch (or overlap by less than TOUCH_RTOL).

    Only these need the link test of :func:`segment_free`: when zones overlap more deeply, every
    point of their centre-to-centre link lies inside one of them by more than SAFE_RTOL, so a
    segment crossing the link already enters a zone.
    """
    k = len(radii)
    if k < 2:
        return np.zeros((0, 2), dtype=np.int64)
    a, b = np.triu_indices(k, 1)
    dist = np.hypot(*(centers[b] - centers[a]).T)
    total = radii[a] + radii[b]
    keep = (dist <= total * (1 + JOIN_RTOL)) & (dist >= total * (1 - TOUCH_RTOL))
    return np.stack([a[keep], b[keep]], axis=1)


def segment_crosses_link(starts: NDArray[np.float64], ends: NDArray[np.float64],
                         p: NDArray[np.float64], q: NDArray[np.float64]) -> NDArray[np.bool_]:
    """True where segment starts->ends properly crosses segment p->q (a strict crossing).

    Used with the centre-to-centre link of two touching zones: the link lies inside their closed
    union, so a flight that crosses it would pass through the contact point between them.
    """
    def orient(ax, ay, bx, by, cx, cy):  # sign of the cross product (b - a) x (c - a)
        return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)

    sx, sy, ex, ey = starts[..., 0], starts[..., 1], ends[..., 0], ends[..., 1]
    d1 = orient(sx, sy, ex, ey, p[0], p[1])
    d2 = orient(sx, sy, ex, ey, q[0], q[1])
    d3 = orient(p[0], p[1], q[0], q[1], sx, sy)
    d4 = orient(p[0], p[1], q[0], q[1], ex, ey)
    return (d1 * d2 < 0) & (d3 * d4 < 0)


def segment_free(starts: NDArray[np.float64], ends: NDArray[np.float64],
                 centers: NDArray[np.float64], radii: NDArray[np.float64],
                 links: NDArray[np.int64] | None = None) -> NDArray[np.bool_]:
    """True where a segment enters no zone and does not slip between two touching zones.

    ``starts`` and ``ends`` broadcast against each other (e.g. (n, 1, 2) and (1, m, 2)); the
    segment geometry is computed once and each zone costs a handful of array operations.
    """
    sx, sy = starts[..., 0], starts[..., 1]
    dx, dy = ends[..., 0] - sx, ends[..., 1] - sy
    length2 = dx * dx + dy * dy
    with np.errstate(divide="ignore"):
        inverse = np.where(length2 > 0, 1.0 / length2, 0.0)
    free = np.ones(np.broadcast_shapes(starts.shape[:-1], ends.shape[:-1]), dtype=bool)
    for (cx, cy), radius in zip(centers, radii):
        ax, ay = cx - sx, cy - sy
        t = (ax * dx + ay * dy) * inverse
        np.clip(t, 0.0, 1.0, out=t)
        ex, ey = ax - t * dx, ay - t * dy
        free &= ex * ex + ey * ey >= (radius * (1 - SAFE_RTOL)) ** 2
    if links is None:
        links = touching_pairs(centers, radii)
    for a, b in links:
        free &= ~segment_crosses_link(starts, ends, centers[a], centers[b])
    return free
