"""The euclidean and fast models on hand-checked segments (the paper's Eq. 8-9)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from allocbench import cost_matrix, load_instance
from allocbench.geometry.straight import crossing_counts, euclidean_matrix, fast_matrix

DETOUR = math.pi - 2


def fast(start, end, zones):
    centers = np.array([c for c, _ in zones], dtype=float).reshape(-1, 2)
    radii = np.array([r for _, r in zones], dtype=float)
    return fast_matrix(np.array([start], float), np.array([end], float), centers, radii)[0, 0]


def test_euclidean_matrix_shape_and_values():
    costs = euclidean_matrix(np.array([[0.0, 0.0], [3.0, 0.0]]), np.array([[0.0, 4.0], [3.0, 4.0], [6.0, 8.0]]))
    assert costs.shape == (2, 3)
    assert costs.tolist() == [[4.0, 5.0, 10.0], [5.0, 4.0, 3.0 * math.sqrt(73.0 / 9.0)]]


def test_tangent_segment_is_safe():
    assert fast((-2, 1), (2, 1), [((0, 0), 1)]) == pytest.approx(4.0, abs=1e-12)


def test_tangent_segment_computed_in_floating_point_is_safe():
    # a tangent from (5, 0) to the unit circle: touches at (0.2, sqrt(0.96)); extended beyond
    touch = np.array([0.2, math.sqrt(0.96)])
    end = np.array([5.0, 0.0]) + 2.0 * (touch - np.array([5.0, 0.0]))
    assert fast((5, 0), end, [((0, 0), 1)]) == pytest.approx(math.dist((5, 0), end), rel=1e-12)


def test_crossing_one_zone_pays_its_detour_once():
    assert fast((-3, 0.5), (3, 0.5), [((0, 0), 1)]) == pytest.approx(math.hypot(6, 0) + DETOUR)


def test_segment_through_two_zones_pays_twice():
    assert fast((-3, 0), (8, 0), [((0, 0), 1), ((5, 0), 1)]) == pytest.approx(11 + 2 * DETOUR)


def test_unequal_radii_pay_their_own_detour():
    assert fast((-3, 0), (8, 0), [((0, 0), 1), ((5, 0), 2)]) == pytest.approx(11 + DETOUR * 3)


def test_zone_beyond_the_segment_end_pays_nothing():
    # the segment's line runs through the zone, but the segment stops short of it
    assert fast((0, 0), (5, 0), [((10, 0), 1)]) == pytest.approx(5.0)


def test_zone_behind_the_start_pays_nothing():
    assert fast((0, 0), (5, 0), [((-1.5, 0.3), 1)]) == pytest.approx(5.0)


def test_crossing_counts_vectorised_matches_pairwise():
    rng = np.random.default_rng(7)
    uavs, tasks = rng.uniform(0, 100, (6, 2)), rng.uniform(0, 100, (5, 2))
    centers, radii = rng.uniform(20, 80, (4, 2)), rng.uniform(3, 12, 4)
    counts = crossing_counts(uavs, tasks, centers, radii)
    for i, u in enumerate(uavs):
        for j, t in enumerate(tasks):
            expected = 0
            for c, r in zip(centers, radii):
                d = t - u
                s = np.clip(np.dot(c - u, d) / np.dot(d, d), 0, 1)
                expected += np.linalg.norm(u + s * d - c) < r
            assert counts[i, j] == expected


def test_paper_simple_case_euclidean_optimum_is_about_2000_6():
    inst = load_instance(__import__("helpers").PAPER / "simple-r5.json")
    costs = cost_matrix(inst, "euclidean")
    # UAV i at (100, 10 i), task j at (-100, 10 j - 5): the identity is optimal
    assert np.trace(costs) == pytest.approx(10 * math.hypot(200, 5))
    assert np.trace(costs) == pytest.approx(2000.6249, abs=1e-4)
