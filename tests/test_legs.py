"""Every leg a tour can fly (leg_matrix): closed forms, the same geometry as the cost matrix, a metric."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from helpers import PAPER, simple_doc
from hypothesis import given, settings
from hypothesis import strategies as st

from allocbench import leg_matrix, load_instance
from allocbench.instances.cost_matrix import one_way_matrix

MODELS = ("euclidean", "fast", "exact")


def test_a_leg_between_two_tasks_around_a_zone_is_the_tangent_arc_tangent_closed_form(write_instance):
    # tasks at (-2R, 0) and (2R, 0) across a zone of radius R at the origin: two tangents of length
    # sqrt(3) R, and an arc of pi/3 between the tangent points (each at 60 degrees from the axis)
    radius = 7.0
    doc = {"uavs": [[0, 5 * radius]], "tasks": [[-2 * radius, 0], [2 * radius, 0]],
           "zones": [{"center": [0, 0], "radius": radius}]}
    legs = leg_matrix(load_instance(write_instance(doc)), "exact")
    assert legs[1, 2] == pytest.approx(radius * (2 * math.sqrt(3) + math.pi / 3), rel=1e-12)
    assert legs[2, 1] == legs[1, 2]
    fast = leg_matrix(load_instance(write_instance(doc)), "fast")  # the paper's Eq. (9): line + (pi - 2) R
    assert fast[1, 2] == pytest.approx(4 * radius + (math.pi - 2) * radius, rel=1e-12)


@pytest.mark.parametrize("model", MODELS)
def test_the_legs_are_the_cost_matrix_geometry_symmetric_with_a_zero_diagonal(model):
    instance = load_instance(PAPER / "complex-two-zones.json")
    legs = leg_matrix(instance, model)
    n, m = instance.n_uavs, instance.n_tasks
    assert legs.shape == (n + m, n + m)
    assert np.array_equal(legs, legs.T) and not np.diag(legs).any()
    # base -> task is the one-way cost of that pair, to rounding
    np.testing.assert_allclose(legs[:n, n:], one_way_matrix(instance, model), rtol=1e-12)
    points = np.vstack([instance.uavs, instance.tasks])
    straight = np.hypot(*(points[:, None, :] - points[None, :, :]).transpose(2, 0, 1))
    assert np.all(legs >= straight * (1 - 1e-12))


def test_a_gap_instance_flies_its_legs_one_way(write_instance):
    doc = simple_doc(problem="gap", services=[1, 2], ranges=[1000, 1000])
    instance = load_instance(write_instance(doc))
    legs = leg_matrix(instance, "exact")
    np.testing.assert_allclose(legs[:2, 2:], one_way_matrix(instance, "exact"), rtol=1e-12)


def _zones_apart(draw_zones):
    """Zones that neither overlap nor touch, and points outside all of them."""
    centers, radii = [], []
    for (x, y, r) in draw_zones:
        if all(math.hypot(x - cx, y - cy) > r + cr + 1.0 for (cx, cy), cr in zip(centers, radii)):
            centers.append((x, y))
            radii.append(r)
    return centers, radii


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.floats(0, 100), st.floats(0, 100), st.floats(2, 15)), min_size=1, max_size=6),
       st.lists(st.tuples(st.floats(-20, 120), st.floats(-20, 120)), min_size=4, max_size=9))
def test_exact_legs_are_a_metric_on_the_points(tmp_path_factory, zones, points):
    centers, radii = _zones_apart(zones)
    outside = [p for p in points if all(math.hypot(p[0] - cx, p[1] - cy) > r + 0.5
                                        for (cx, cy), r in zip(centers, radii))]
    if len(outside) < 3:
        return
    doc = {"uavs": [list(outside[0])], "tasks": [list(p) for p in outside[1:]],
           "zones": [{"center": list(c), "radius": r} for c, r in zip(centers, radii)]}
    path = tmp_path_factory.mktemp("legs") / "case.json"
    path.write_text(json.dumps(doc))
    legs = leg_matrix(load_instance(path), "exact")
    assert np.all(np.isfinite(legs))  # the zones are apart: every point reaches every other
    # d(a, c) <= d(a, b) + d(b, c): a shortest path is never beaten by a detour through a third point
    through = legs[:, :, None] + legs[None, :, :]  # [a, b, c] = d(a, b) + d(b, c)
    assert np.all(legs[:, None, :] <= through + 1e-9 * (1 + legs.max()))


def test_a_matrix_only_instance_has_no_legs_and_says_so(write_instance):
    path = write_instance({"costs": [[1, 2], [3, 4]]})
    with pytest.raises(ValueError, match=r"case.json: costs: a matrix-only instance has no points"):
        leg_matrix(load_instance(path))


def test_an_unknown_model_is_refused_naming_it(write_instance):
    with pytest.raises(ValueError, match=r"model: unknown model 'straight'"):
        leg_matrix(load_instance(write_instance(simple_doc())), "straight")
