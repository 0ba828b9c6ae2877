"""The exact model: the paper's accurate method, closed forms, and geometric properties."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import PAPER
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from scipy.sparse.csgraph import shortest_path

from allocbench import cost_matrix, load_instance
from allocbench.geometry.shortest_paths import Arc, ZoneGraph, distance_matrix, exact_matrix
from allocbench.geometry.straight import euclidean_matrix, fast_matrix


def exact(start, end, centers, radii):
    return exact_matrix(np.array([start], float), np.array([end], float),
                        np.array(centers, float).reshape(-1, 2), np.array(radii, float))[0, 0]


def paper_one_zone(u, t, o, r):
    """Section III.B(1), Steps 1-6."""
    u, t, o = map(np.asarray, (u, t, o))
    ou, ot, ut = np.linalg.norm(u - o), np.linalg.norm(t - o), np.linalg.norm(u - t)
    ua, bt = math.sqrt(ou ** 2 - r ** 2), math.sqrt(ot ** 2 - r ** 2)      # Steps 1-2
    aou, bot = math.acos(r / ou), math.acos(r / ot)
    uot = math.acos(min(1.0, max(-1.0, (ou ** 2 + ot ** 2 - ut ** 2) / (2 * ou * ot))))  # Step 3
    aob = uot - aou - bot                                                   # Step 4
    return ua + bt + r * aob                                                # Steps 5-6


def blocked(u, t, o, r):
    u, t, o = map(np.asarray, (u, t, o))
    d = t - u
    if not d.any():
        return False
    s = np.clip(np.dot(o - u, d) / np.dot(d, d), 0, 1)
    return np.linalg.norm(u + s * d - o) < r * (1 - 1e-6)


@given(st.floats(1.02, 6), st.floats(1.02, 6), st.floats(0, 2 * math.pi), st.floats(-0.4, 0.4), st.floats(5, 200))
def test_one_zone_equals_the_papers_accurate_method(rho_u, rho_t, theta, delta, r):
    # U and T on roughly opposite sides of the zone, so the straight flight crosses it
    u = (rho_u * r * math.cos(theta), rho_u * r * math.sin(theta))
    t = (rho_t * r * math.cos(theta + math.pi + delta), rho_t * r * math.sin(theta + math.pi + delta))
    assume(blocked(u, t, (0, 0), r))
    # the paper's cosine-theorem angle is ill-conditioned near collinear points (acos near -1
    # loses ~1e-8 rad), hence the absolute slack proportional to R
    assert exact(u, t, [(0, 0)], [r]) == pytest.approx(paper_one_zone(u, t, (0, 0), r), rel=1e-9, abs=1e-7 * r)


def test_one_zone_known_value():
    # U (-300, 10), T (250, -40), zone at the origin, R = 100: Steps 1-6 by hand give 577.6483
    assert exact((-300, 10), (250, -40), [(0, 0)], [100]) == pytest.approx(577.64834064, rel=1e-9)


def paper_two_zones_bottom(u, t, d, r):
    """Section III.B(2), Steps 1-7, for zones O1 = (0, 0), O2 = (d, 0) and the route under both."""
    u, t = np.asarray(u, float), np.asarray(t, float)
    o1, o2 = np.zeros(2), np.array([d, 0.0])

    def tangent_and_arc(p, o, away):
        rho = np.linalg.norm(p - o)
        length = math.sqrt(rho ** 2 - r ** 2)                              # Step 2
        psi = math.atan2(*(p - o)[::-1])
        beta = math.acos(r / rho)
        angle = psi + beta if away < 0 else psi - beta                     # Step 3: tangent point Q
        q = o + r * np.array([math.cos(angle), math.sin(angle)])
        c = o + r * np.array([away, 0.0])                                  # C on the axis, away from the other zone
        chord = np.linalg.norm(q - c)
        c_o_q = math.acos((2 * r * r - chord ** 2) / (2 * r * r))           # Step 4
        return length + r * (math.pi / 2 - c_o_q)                          # Step 5: arc Q-P
    return (tangent_and_arc(u, o1, -1.0) + d + tangent_and_arc(t, o2, +1.0))  # Steps 1, 6, 7


@given(st.floats(-450, -140), st.floats(-95, -15), st.floats(540, 850), st.floats(-95, -15))
@settings(max_examples=40)
def test_two_zones_of_fig3_equal_the_papers_accurate_method(ux, uy, tx, ty):
    d, r = 400.0, 100.0
    u, t = (ux, uy), (tx, ty)
    assume(math.hypot(ux, uy) > r * 1.05 and math.hypot(tx - d, ty) > r * 1.05)
    assert exact(u, t, [(0, 0), (d, 0)], [r, r]) == pytest.approx(paper_two_zones_bottom(u, t, d, r), rel=1e-9)


def test_paper_complex_two_zone_values_are_consistent():
    inst = load_instance(PAPER / "complex-two-zones.json")
    exact_costs, fast_costs = cost_matrix(inst, "exact"), cost_matrix(inst, "fast")
    straight = cost_matrix(inst, "euclidean")
    assert (exact_costs >= straight - 1e-9).all() and (exact_costs <= fast_costs + 1e-9).all()


def test_regression_sliver_overlap_is_a_wall():
    # from the design: zones (0,0) r 100 and (199.999,0) r 100, (30,300) -> (60,-300): 670.3785
    assert exact((30, 300), (60, -300), [(0, 0), (199.999, 0)], [100, 100]) == pytest.approx(670.3785, abs=1e-4)


@pytest.mark.parametrize("depth", [1e-3, 1e-6, 0.0, -1e-12])
def test_no_path_between_zones_overlapping_by_a_sliver_or_touching(depth):
    r = 100.0
    gap_x = 2 * r - depth * r  # centre distance; depth 0 = touching, tiny negative = touching within tolerance
    # a vertical flight through the contact region; any free path must go around the pair
    value = exact((r, 300), (r, -300), [(0, 0), (gap_x, 0)], [r, r])
    around = exact((r, 300), (r, -300), [(0, 0), (gap_x, 0), (r, 0)], [r, r, 1.0])  # plug the gap outright
    assert value > 600 + 50
    assert value == pytest.approx(around, rel=1e-9)


def test_zones_with_a_real_gap_let_the_path_through():
    r = 100.0
    value = exact((r + 0.5, 300), (r + 0.5, -300), [(0, 0), (2 * r + 10, 0)], [r, r])
    assert value == pytest.approx(600.0, rel=1e-12)


def test_enclosed_point_is_unreachable():
    ring = [(200 * math.cos(a), 200 * math.sin(a)) for a in np.linspace(0, 2 * math.pi, 12, endpoint=False)]
    radii = [60.0] * 12  # neighbouring centres are 103.5 apart: the discs overlap into a ring
    costs = exact_matrix(np.array([[0.0, 0.0], [500.0, 0.0]]), np.array([[400.0, 400.0], [0.0, 10.0]]),
                         np.array(ring), np.array(radii))
    assert math.isinf(costs[0, 0]) and math.isinf(costs[1, 1])
    assert costs[0, 1] == pytest.approx(10.0) and math.isfinite(costs[1, 0])


def test_point_where_two_zones_cross_is_a_valid_start():
    # (75, y) lies on both boundaries; it may leave along either circle away from the other
    centers, radii = [(0, 0), (150, 0)], [100, 100]
    y = math.sqrt(100 ** 2 - 75 ** 2)
    on_corner = exact((75, y), (75, -200), centers, radii)
    just_outside = exact((75, y + 1e-7), (75, -200), centers, radii)
    assert on_corner == pytest.approx(just_outside, rel=1e-8)
    assert exact((75, -200), (75, y), centers, radii) == pytest.approx(on_corner, rel=1e-12)


@pytest.mark.parametrize("extra", [((0, 0), 100), ((10, 5), 50), ((0, 0), 100 - 1e-9)],
                         ids=["duplicate", "nested", "nested-internally-tangent"])
def test_duplicate_or_nested_zones_change_nothing(extra):
    uavs, tasks = np.array([[-300.0, 10], [0, 150]]), np.array([[250.0, -40], [0, -300], [-300, 10]])
    one = exact_matrix(uavs, tasks, np.array([[0.0, 0.0]]), np.array([100.0]))
    two = exact_matrix(uavs, tasks, np.array([[0.0, 0.0], extra[0]]), np.array([100.0, extra[1]]))
    assert np.allclose(one, two, rtol=1e-12, atol=1e-9)
    assert one[0, 2] == 0.0  # UAV and task at the same place


def test_scale_invariance():
    uavs, tasks = np.array([[-300.0, 10], [0, 150]]), np.array([[250.0, -40], [0, -300]])
    centers, radii = np.array([[0.0, 0.0], [160.0, -30.0]]), np.array([100.0, 70.0])
    base = exact_matrix(uavs, tasks, centers, radii)
    assert np.allclose(exact_matrix(uavs * 1e4, tasks * 1e4, centers * 1e4, radii * 1e4) / 1e4, base, rtol=1e-12)


def test_straight_line_when_nothing_blocks():
    rng = np.random.default_rng(3)
    uavs, tasks = rng.uniform(0, 100, (8, 2)), rng.uniform(0, 100, (7, 2))
    centers, radii = np.array([[500.0, 500.0], [-300.0, 40.0]]), np.array([20.0, 30.0])
    assert np.allclose(exact_matrix(uavs, tasks, centers, radii), euclidean_matrix(uavs, tasks), rtol=0, atol=1e-12)


def test_point_on_a_zone_boundary():
    # start on the boundary at (0, 100); target straight across the zone at (0, -300):
    # arc from 90 degrees down to the target's tangent point, then the tangent
    value = exact((0, 100), (0, -300), [(0, 0)], [100])
    assert value == pytest.approx(math.sqrt(300 ** 2 - 100 ** 2) + 100 * (math.pi - math.acos(1 / 3)), rel=1e-12)
    assert exact((0, 100), (0, 300), [(0, 0)], [100]) == pytest.approx(200.0)


@st.composite
def scenes(draw, max_zones=4):
    k = draw(st.integers(1, max_zones))
    centers = np.array([[draw(st.floats(-200, 200)), draw(st.floats(-200, 200))] for _ in range(k)])
    radii = np.array([draw(st.floats(10, 120)) for _ in range(k)])
    points = []
    for _ in range(3):
        p = np.array([draw(st.floats(-400, 400)), draw(st.floats(-400, 400))])
        assume((np.hypot(*(p - centers).T) > radii * 1.001).all())
        points.append(p)
    return centers, radii, points


@given(scenes())
def test_properties_bound_symmetry_triangle(scene):
    centers, radii, (a, b, c) = scene
    graph = ZoneGraph(centers, radii)
    pts = np.array([a, b, c])
    dist = distance_matrix(graph, pts, pts)
    straight = euclidean_matrix(pts, pts)
    finite = np.isfinite(dist)
    assert (dist[finite] >= straight[finite] * (1 - 1e-12) - 1e-9).all()            # never below the line
    assert np.array_equal(finite, finite.T)
    assert np.allclose(dist[finite], dist.T[finite], rtol=1e-9, atol=1e-9)         # symmetric
    for i, j, k in [(0, 1, 2), (0, 2, 1), (1, 0, 2)]:                              # triangle inequality
        if np.isfinite(dist[i, j]) and np.isfinite(dist[j, k]):
            assert dist[i, k] <= dist[i, j] + dist[j, k] + 1e-7


@given(scenes(max_zones=1))
def test_single_zone_never_longer_than_fast(scene):
    centers, radii, (a, b, _) = scene
    pts = np.array([a, b])
    assert exact(a, b, centers, radii) <= fast_matrix(pts[:1], pts[1:], centers, radii)[0, 0] * (1 + 1e-12)


@given(scenes(max_zones=3), st.floats(1.0, 1.5))
def test_does_not_decrease_as_a_radius_grows(scene, factor):
    centers, radii, (a, b, _) = scene
    grown = radii.copy()
    grown[0] *= factor
    assume((np.hypot(*(np.array([a, b]) - centers[0]).T) > grown[0] * 1.001).all())
    before, after = exact(a, b, centers, radii), exact(a, b, centers, grown)
    assert after >= before * (1 - 1e-12) - 1e-9


@given(scenes())
def test_path_pieces_add_up_and_avoid_zones(scene):
    centers, radii, (a, b, _) = scene
    graph = ZoneGraph(centers, radii)
    value = distance_matrix(graph, a[None], b[None])[0, 0]
    pieces = graph.path(a, b)
    if not np.isfinite(value):
        assert pieces is None
        return
    if value == 0:
        assert pieces == []
        return
    assert sum(p.length for p in pieces) == pytest.approx(value, rel=1e-9, abs=1e-9)
    points = np.concatenate([p.points(64) if isinstance(p, Arc) else np.linspace(p.start, p.end, 64)
                             for p in pieces])
    clearance = np.hypot(points[:, None, 0] - centers[None, :, 0], points[:, None, 1] - centers[None, :, 1]) - radii
    assert clearance.min() >= -1e-6 * radii.max()
    assert np.allclose(points[0], a) and np.allclose(points[-1], b)


# -- polygon bounds -----------------------------------------------------------------------

def _polygon(center, radius, sides, circumscribed):
    scale = radius / math.cos(math.pi / sides) if circumscribed else radius
    angles = np.linspace(0, 2 * math.pi, sides, endpoint=False)
    return np.column_stack([center[0] + scale * np.cos(angles), center[1] + scale * np.sin(angles)])


def _crosses_interior(starts, ends, poly):
    """Cyrus-Beck: does each segment pass through the open interior of the convex CCW polygon?"""
    edges = np.roll(poly, -1, axis=0) - poly
    normals = np.column_stack([edges[:, 1], -edges[:, 0]])           # outward for CCW order
    d = ends - starts
    # inside the polygon shrunk by eps: n.(s + t d - v) < -eps |n| for every edge
    eps = 1e-9 * np.abs(poly).max() * np.linalg.norm(normals, axis=1)
    num = ((poly[None, :, :] - starts[:, None, :]) * normals[None]).sum(-1) - eps[None]
    den = (d[:, None, :] * normals[None]).sum(-1)
    t_in = np.where(den < 0, num / np.where(den < 0, den, 1), -np.inf).max(axis=1)
    t_out = np.where(den > 0, num / np.where(den > 0, den, 1), np.inf).min(axis=1)
    parallel_out = ((den == 0) & (num <= 0)).any(axis=1)
    t_in, t_out = np.maximum(t_in, 0), np.minimum(t_out, 1)
    length = np.linalg.norm(d, axis=1)
    return (~parallel_out) & ((t_out - t_in) * length > 0)


def polygon_path(a, b, polys):
    nodes = np.concatenate([np.array([a, b])] + polys)
    i, j = np.triu_indices(len(nodes), 1)
    ok = np.ones(len(i), dtype=bool)
    for poly in polys:
        ok &= ~_crosses_interior(nodes[i], nodes[j], poly)
    weight = np.zeros((len(nodes), len(nodes)))
    weight[i[ok], j[ok]] = np.linalg.norm(nodes[i[ok]] - nodes[j[ok]], axis=1)
    return shortest_path(weight, directed=False, indices=[0])[0, 1]


@given(scenes(max_zones=3))
@settings(max_examples=12)
def test_between_inscribed_and_circumscribed_polygon_paths(scene):
    centers, radii, (a, b, _) = scene
    sides = 64
    outer = radii / math.cos(math.pi / sides)
    assume((np.hypot(*(np.array([a, b])[:, None, :] - centers[None]).transpose(2, 0, 1)) > outer * 1.001).all())
    assume(np.linalg.norm(a - b) > 1e-6)  # the dense polygon graph cannot express a zero-length edge
    value = exact(a, b, centers, radii)
    inner = polygon_path(a, b, [_polygon(c, r, sides, False) for c, r in zip(centers, radii)])
    outer_path = polygon_path(a, b, [_polygon(c, r, sides, True) for c, r in zip(centers, radii)])
    if np.isfinite(value):
        assert inner <= value * (1 + 1e-9) + 1e-9
        assert value <= outer_path * (1 + 1e-9) + 1e-9
    else:
        assert math.isinf(outer_path)


def test_overlapping_unequal_zones_between_polygon_bounds():
    centers = np.array([[0.0, 0.0], [130.0, 20.0], [60.0, 150.0]])
    radii = np.array([100.0, 60.0, 70.0])
    a, b = np.array([-250.0, 40.0]), np.array([320.0, 60.0])
    value = exact(a, b, centers, radii)
    inner = polygon_path(a, b, [_polygon(c, r, 128, False) for c, r in zip(centers, radii)])
    outer = polygon_path(a, b, [_polygon(c, r, 128, True) for c, r in zip(centers, radii)])
    assert inner <= value <= outer
    assert (outer - inner) / value < 1e-3


def test_many_overlapping_zones_between_polygon_bounds():
    rng = np.random.default_rng(2026)
    centers = rng.uniform(-250, 250, (7, 2))
    radii = rng.uniform(40, 110, 7)
    outer_r = radii / math.cos(math.pi / 32)
    checked = 0
    while checked < 8:
        a, b = rng.uniform(-450, 450, (2, 2))
        if (np.hypot(*(np.array([a, b])[:, None, :] - centers[None]).transpose(2, 0, 1)) <= outer_r * 1.001).any():
            continue
        value = exact(a, b, centers, radii)
        inner = polygon_path(a, b, [_polygon(c, r, 32, False) for c, r in zip(centers, radii)])
        outer = polygon_path(a, b, [_polygon(c, r, 32, True) for c, r in zip(centers, radii)])
        if np.isfinite(value):
            assert inner <= value * (1 + 1e-9) and value <= outer * (1 + 1e-9)
        else:
            assert math.isinf(outer)
        checked += 1


@pytest.mark.parametrize("seed", range(6))
def test_blocked_matrix_equals_the_whole_matrix_computation(seed):
    """The tiled, culled, threaded matrix against the whole-matrix reference, entry for entry: random
    zones (overlapping where they fall so), a touching pair, and a task walled in by a ring of zones."""
    from allocbench.geometry.blocked import blocked_distance_matrix
    from allocbench.instances.generate import _points_outside as points_outside
    rng = np.random.default_rng(seed)
    side = 1000.0
    centers = rng.uniform(100, 900, (12, 2))
    radii = rng.uniform(20, 90, 12)
    touching = np.array([[200.0, 500.0], [200.0 + 50.0 + 30.0, 500.0]])       # centre distance = r1 + r2
    ring = np.array([[700 + 60 * math.cos(a), 250 + 60 * math.sin(a)] for a in np.linspace(0, 2 * math.pi, 9)[:-1]])
    centers = np.concatenate([centers, touching, ring])
    radii = np.concatenate([radii, [50.0, 30.0], np.full(8, 30.0)])
    uavs = points_outside(rng, 23, (0, side), side, centers, radii)
    tasks = np.concatenate([points_outside(rng, 30, (0, side), side, centers, radii), [[700.0, 250.0]]])  # walled in
    graph = ZoneGraph(centers, radii)
    reference = graph.distance_matrix_reference(uavs, tasks)
    assert np.isinf(reference[:, -1]).all() and np.isfinite(reference[:, 0]).any()
    for workers, rows, cols, compiled in ((1, 4, 7, False), (2, 5, 3, True), (2, 128, 512, False),
                                          (1, 128, 512, True)):
        blocked = blocked_distance_matrix(graph, uavs, tasks, workers=workers, row_block=rows, col_block=cols,
                                          compiled=compiled)
        np.testing.assert_array_equal(blocked, reference)
    np.testing.assert_array_equal(distance_matrix(graph, uavs, tasks), reference)


def test_blocked_matrix_without_zones_and_with_empty_sides():
    from allocbench.geometry.blocked import blocked_distance_matrix, morton_order
    graph = ZoneGraph(np.zeros((0, 2)), np.zeros(0))
    points = np.random.default_rng(1).uniform(0, 10, (9, 2))
    np.testing.assert_array_equal(blocked_distance_matrix(graph, points, points[:4], row_block=2, col_block=3),
                                  euclidean_matrix(points, points[:4]))
    assert blocked_distance_matrix(graph, points[:0], points).shape == (0, 9)
    assert sorted(morton_order(points)) == list(range(9))


def test_the_compiled_segment_test_gives_the_numpy_booleans():
    """numba's kernels against segment_free, with tangent segments and points on the boundaries,
    where rounding decides: the same arithmetic must give the same answer bit for bit."""
    from allocbench.geometry.kernels import free_pairs, free_segments
    from allocbench.geometry.segments import SAFE_RTOL, segment_free
    rng = np.random.default_rng(5)
    centers = rng.uniform(0, 100, (15, 2))
    radii = rng.uniform(3, 15, 15)
    angles = rng.uniform(0, 2 * math.pi, 40)
    which = np.arange(40) % 15
    on_boundary = centers[which] + radii[which][:, None] * np.column_stack([np.cos(angles), np.sin(angles)])
    starts = np.concatenate([rng.uniform(-20, 120, (60, 2)), on_boundary])
    ends = np.concatenate([rng.uniform(-20, 120, (50, 2)), on_boundary[::-1], starts[:5]])  # and zero length
    limits = (radii * (1 - SAFE_RTOL)) ** 2
    no_links = np.zeros((0, 2), dtype=np.int64)
    expected = segment_free(starts[:, None, :], ends[None, :, :], centers, radii, no_links)
    np.testing.assert_array_equal(free_pairs(starts, ends, centers, limits), expected)
    k = min(len(starts), len(ends))
    np.testing.assert_array_equal(free_segments(starts[:k], ends[:k], centers, limits),
                                  segment_free(starts[:k], ends[:k], centers, radii, no_links))
    assert expected.any() and not expected.all()


@pytest.mark.parametrize("seed", range(4))
def test_compiled_graph_distances_equal_scipys_dijkstra(seed):
    """The compiled Dijkstra of the entry x exit table against scipy's on the same undirected graph:
    random weights, parallel edges stored in both directions, zero-length edges and a part of the
    graph no source reaches."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import shortest_path

    from allocbench.geometry.blocked import _both_ways
    from allocbench.geometry.kernels import graph_distances
    rng = np.random.default_rng(seed)
    n = 60
    tails, heads = rng.integers(0, 50, 150), rng.integers(0, 50, 150)  # nodes 50-59: unreachable
    weights = np.where(rng.random(150) < 0.1, 0.0, rng.uniform(0, 10, 150))
    graph = coo_matrix((weights, (tails, heads)), shape=(n, n)).tocsr()

    class Graph:  # the two attributes _both_ways reads
        n_nodes = n
    Graph.graph = graph
    sources, targets = rng.choice(50, 12, replace=False), np.sort(rng.choice(n, 20, replace=False))
    column = np.full(n, -1, dtype=np.int64)
    column[targets] = np.arange(len(targets))
    ours = graph_distances(*_both_ways(Graph), sources.astype(np.int64), column, len(targets))
    theirs = shortest_path(graph, method="D", directed=False, indices=sources)[:, targets]
    np.testing.assert_allclose(ours, theirs, rtol=1e-12, atol=0)
    assert np.isinf(ours[:, targets >= 50]).all() if (targets >= 50).any() else True
