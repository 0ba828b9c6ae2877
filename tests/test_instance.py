"""Loading and validation: every invalid case of the design is rejected with FILE: FIELD[index]: problem."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import PAPER, simple_doc

from allocbench import load_instance
from allocbench.instances.instance_file import InstanceError


def test_paper_instances_load():
    simple = load_instance(PAPER / "simple-r5.json")
    assert simple.n_uavs == simple.n_tasks == 10 and simple.n_zones == 2
    assert simple.uavs[3].tolist() == [100, 40] and simple.tasks[3].tolist() == [-100, 35]
    assert simple.models == ("euclidean", "fast", "exact")
    ref = simple.reference[0]
    assert ref.best == 2005.1105 and ref.solution == (1, 2, 4, 5, 3, 9, 6, 7, 8, 10)
    assert len(ref.values) == 30 and ref.values.count(2005.1105) == 13  # the paper's 43.33%
    complex_two = load_instance(PAPER / "complex-two-zones.json")
    assert complex_two.zone_centers.tolist() == [[0, 0], [1000, 1000]]
    assert complex_two.reference[0].best == 52328.9658


def test_valid_minimal_and_defaults(write_instance):
    inst = load_instance(write_instance({"uavs": [[0, 0]], "tasks": [[1, 1]]}, "plain.json"))
    assert inst.name == "plain" and inst.n_zones == 0 and inst.models == ("euclidean", "fast", "exact")


def test_point_on_boundary_is_allowed(write_instance):
    inst = load_instance(write_instance(simple_doc(uavs=[[50, 8], [0, 10]])))
    assert inst.uavs[0].tolist() == [50, 8]


@pytest.mark.parametrize("doc, match", [
    (simple_doc(uavs=[]), r"case\.json: uavs: must not be empty"),
    (simple_doc(tasks=[]), r"case\.json: tasks: must not be empty"),
    ({"uavs": [[0, 0]]}, r"case\.json: tasks: missing required key"),
    (simple_doc(colour="red"), r"case\.json: colour: unknown key"),
    (simple_doc(uavs=[[0, 0], [0, "x"]]), r"case\.json: uavs\[1\]: expected a number"),
    (simple_doc(uavs=[[0, 0], [0, True]]), r"case\.json: uavs\[1\]: expected a number"),
    (simple_doc(tasks=[[1, 2, 3], [1, 1]]), r"case\.json: tasks\[0\]: expected \[x, y\]"),
    (simple_doc(zones=[{"center": [50, 5], "radius": 0}]), r"case\.json: zones\[0\]\.radius: must be > 0"),
    (simple_doc(zones=[{"center": [50, 5], "radius": -2}]), r"zones\[0\]\.radius: must be > 0"),
    (simple_doc(zones=[{"center": [50, 5]}]), r"zones\[0\]\.radius: missing required key"),
    (simple_doc(zones=[{"center": [50, 5], "radius": 1, "height": 3}]), r"zones\[0\]\.height: unknown key"),
    (simple_doc(uavs=[[50, 5], [0, 10]]), r"case\.json: uavs\[0\]: point \[50\.0, 5\.0\] lies strictly inside zones\[0\]"),
    (simple_doc(tasks=[[100, 0], [51, 6]]), r"case\.json: tasks\[1\]: .* strictly inside zones\[0\]"),
    (simple_doc(models=["fast", "warp"]), r"case\.json: models\[1\]: unknown model 'warp'"),
    (simple_doc(models=[]), r"case\.json: models: must not be empty"),
    (simple_doc(reference=[{"model": "fast"}]), r"reference\[0\]\.source: missing required key"),
    (simple_doc(reference=[{"source": "p", "model": "fast", "best": "low"}]), r"reference\[0\]\.best: expected a number"),
    (simple_doc(reference=[{"source": "p", "model": "fast", "solution": [1, 1]}]),
     r"reference\[0\]\.solution\[1\]: task 1 is assigned twice"),
    (simple_doc(reference=[{"source": "p", "model": "fast", "solution": [1, 3]}]),
     r"reference\[0\]\.solution\[1\]: expected a 1-based task number in 1\.\.2"),
    ({"costs": [[1, None], [2, None]]}, r"case\.json: costs\[\*\]\[1\]: task 1 cannot be reached by any UAV"),
    ({"costs": [[1, 2], [3]]}, r"case\.json: costs\[1\]: has 1 entries, expected 2"),
    ({"costs": [[1, 2]], "uavs": [[0, 0]]}, r"case\.json: uavs: not allowed together with costs"),
    ({"costs": [[1, 2]], "models": ["fast"]}, r"models\[0\]: unknown model 'fast'"),
    ([1, 2], r"case\.json: expected a JSON object"),
])
def test_invalid_documents_are_rejected(write_instance, doc, match):
    with pytest.raises(InstanceError, match=match):
        load_instance(write_instance(doc))


@pytest.mark.parametrize("token", ["NaN", "Infinity", "-Infinity"])
def test_non_finite_json_constants_are_rejected(write_instance, token):
    text = '{"uavs": [[0, %s]], "tasks": [[1, 1]]}' % token
    with pytest.raises(InstanceError, match=rf"case\.json: invalid JSON: {token} is not a finite number"):
        load_instance(write_instance(text))


def test_huge_number_overflowing_to_inf_is_rejected(write_instance):
    with pytest.raises(InstanceError, match=r"uavs\[0\]: not a finite number"):
        load_instance(write_instance('{"uavs": [[0, 1e999]], "tasks": [[1, 1]]}'))


def test_broken_json_names_line_and_column(write_instance):
    with pytest.raises(InstanceError, match=r"case\.json: invalid JSON at line 1 column \d+"):
        load_instance(write_instance('{"uavs": [[0, 0]'))


def test_missing_file(tmp_path):
    with pytest.raises(InstanceError, match=r"nope\.json: cannot read file"):
        load_instance(tmp_path / "nope.json")


def test_matrix_instance_null_is_forbidden_pair(write_instance):
    inst = load_instance(write_instance({"costs": [[1, None], [2, 3]]}))
    assert inst.is_matrix and inst.models == ("matrix",)
    assert math.isinf(inst.costs[0, 1]) and inst.costs[1, 1] == 3


def test_instance_arrays_are_read_only():
    inst = load_instance(PAPER / "simple-r5.json")
    with pytest.raises(ValueError):
        inst.uavs[0, 0] = 1.0
    assert isinstance(inst.uavs, np.ndarray)


def test_reference_solution_may_leave_uavs_idle_when_they_outnumber_tasks(write_instance):
    doc = simple_doc(uavs=[[0, 0], [0, 10], [0, 20]],
                     reference=[{"source": "p", "model": "fast", "solution": [2, None, 1]}])
    assert load_instance(write_instance(doc)).reference[0].solution == (2, None, 1)
    doc["reference"][0]["solution"] = [2, None, None]
    with pytest.raises(InstanceError, match=r"reference\[0\]\.solution: serves 1 pairs, expected 2"):
        load_instance(write_instance(doc))
