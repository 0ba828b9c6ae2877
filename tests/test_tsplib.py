"""TSPLIB files as routing instances (issue 25, in progress): parsing, one-line errors, mTSPLib's case."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import ROOT

from allocbench.families.routing_tours import RoutingData, check_tours
from allocbench.instances.tsplib import min_max_mtsp, read_tsplib
from allocbench.solvers.heuristics.routing_split import split

TSPLIB = ROOT / "data" / "tsplib"
PUBLISHED_MIN_MAX = {("eil51", 2): 222.73, ("eil76", 2): 280.85}  # mTSPLib, rounded to 2 decimals


def test_the_files_read_as_tsplib_gives_them():
    name, coords = read_tsplib(TSPLIB / "eil51.tsp")
    assert name == "eil51" and len(coords) == 51 and coords[0] == (37.0, 52.0) and coords[-1] == (30.0, 40.0)
    name, coords = read_tsplib(TSPLIB / "eil76.tsp")
    assert name == "eil76" and len(coords) == 76 and coords[0] == (22.0, 22.0) and coords[-1] == (40.0, 40.0)


def test_mtsplibs_case_puts_every_salesman_at_node_1():
    doc = min_max_mtsp(TSPLIB / "eil51.tsp", 2)
    assert doc["objective"] == "makespan" and doc["open"] is False and doc["uavs"] == [[37.0, 52.0]] * 2
    assert len(doc["tasks"]) == 50 and [37.0, 52.0] not in doc["tasks"]


@pytest.mark.parametrize("name, salesmen", sorted(PUBLISHED_MIN_MAX))
def test_no_split_giant_tour_beats_the_published_optimum(name, salesmen):
    """Every solution our check accepts is at least the published optimum (to its two decimals):
    random giant tours, split optimally, then scored by the independent check."""
    doc = min_max_mtsp(TSPLIB / f"{name}.tsp", salesmen)
    points = np.array(doc["uavs"] + doc["tasks"])
    legs = np.hypot(*(points[:, None, :] - points[None, :, :]).transpose(2, 0, 1))
    data = RoutingData(legs=legs, n_uavs=salesmen, objective="makespan")
    rng = np.random.default_rng(3)
    best = np.inf
    for _ in range(5):
        entries = split(data, [int(j) for j in rng.permutation(len(doc["tasks"]))])
        checked = check_tours(data, entries)
        assert checked.feasible
        best = min(best, checked.cost)
    assert best >= PUBLISHED_MIN_MAX[(name, salesmen)] - 0.005


@pytest.mark.parametrize("text, message", [
    ("NAME : x\nEDGE_WEIGHT_TYPE : GEO\nNODE_COORD_SECTION\n1 0 0\nEOF\n", r"EDGE_WEIGHT_TYPE: GEO; only EUC_2D"),
    ("NAME : x\nEDGE_WEIGHT_TYPE : EUC_2D\nDIMENSION : 3\nNODE_COORD_SECTION\n1 0 0\n2 1 1\nEOF\n",
     r"DIMENSION: says 3, the file has 2 nodes"),
    ("NAME : x\nEDGE_WEIGHT_TYPE : EUC_2D\nNODE_COORD_SECTION\n1 0 0\n1 1 1\nEOF\n", r"line 5: node 1 is given twice"),
    ("NAME : x\nEDGE_WEIGHT_TYPE : EUC_2D\nNODE_COORD_SECTION\n1 0 zero\nEOF\n", r"line 4: expected 'node x y'"),
    ("NAME x\n", r"line 1: expected 'KEY : VALUE'"),
    ("NAME : x\nEDGE_WEIGHT_TYPE : EUC_2D\nNODE_COORD_SECTION\n2 0 0\nEOF\n", r"nodes must be numbered 1..1"),
])
def test_a_bad_tsplib_file_is_one_line_naming_it(tmp_path, text, message):
    path = tmp_path / "bad.tsp"
    path.write_text(text)
    with pytest.raises(ValueError, match=message) as caught:
        read_tsplib(path)
    assert str(caught.value).startswith(f"{path}: ") and "\n" not in str(caught.value)
