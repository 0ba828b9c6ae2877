"""Random instance families: seeded, outside every zone, every task reachable, index-independent."""

from __future__ import annotations

import numpy as np
import pytest

from allocbench import cost_matrix
from allocbench.instances.generate import generate_instance, write_layout
from allocbench.instances.instance_file import load_instance, parse_instance


@pytest.mark.parametrize("layout", ["uniform", "corridor"])
def test_points_outside_zones_and_every_task_reachable(layout):
    for index in range(5):
        inst = parse_instance(generate_instance(layout, 12, 9, 3, 11, index), "x")
        dist = np.hypot(*(np.concatenate([inst.uavs, inst.tasks])[:, None, :] - inst.zone_centers[None]).transpose(2, 0, 1))
        assert (dist > inst.zone_radii).all()
        assert np.isfinite(cost_matrix(inst, "exact")).any(axis=0).all()


def test_an_instance_does_not_depend_on_how_many_are_drawn(tmp_path):
    few = write_layout("uniform", 5, 5, 2, 3, 2, tmp_path / "few")
    many = write_layout("uniform", 5, 5, 2, 3, 4, tmp_path / "many")
    for path in few:
        assert path.read_bytes() == (tmp_path / "many" / path.name).read_bytes()
    assert len(many) == 4 and load_instance(many[3]).generator["index"] == 3


@pytest.mark.parametrize("args, match", [
    (("spiral", 3, 3, 0, 0, 0), "unknown layout 'spiral'"),
    (("uniform", 0, 3, 0, 0, 0), "--n-uavs: must be at least 1"),
    (("uniform", 3, 3, -1, 0, 0), "--zones: must be >= 0"),
])
def test_bad_parameters(args, match):
    with pytest.raises(ValueError, match=match):
        generate_instance(*args)


@pytest.mark.parametrize("args, kwargs, match", [
    (("uniform", 3, 3, 1, 0, 0), dict(side=-5.0), "--field: must be a positive number"),
    (("uniform", 3, 3, 1, 0, 0), dict(radius=(30.0, 10.0)), "--radius: need 0 < LOW <= HIGH"),
    (("uniform", 3, 3, 1, 0, 0), dict(side=100.0, radius=(10.0, 40.0)), "--radius: 40 is too large"),
])
def test_bad_field_and_radius(args, kwargs, match):
    with pytest.raises(ValueError, match=match):
        generate_instance(*args, **kwargs)


def test_field_and_radius_range_are_honoured_and_recorded():
    doc = generate_instance("uniform", 12, 12, 40, 4, 0, side=10_000.0, radius=(15.0, 45.0))
    inst = parse_instance(doc, "x")
    assert inst.n_zones == 40 and (inst.zone_radii >= 15).all() and (inst.zone_radii <= 45).all()
    points = np.concatenate([inst.uavs, inst.tasks])
    assert (points >= 0).all() and (points <= 10_000).all() and points.max() > 1000  # the whole field is used
    assert doc["generator"]["field"] == 10_000 and doc["generator"]["radius"] == [15, 45]
    assert "-f10000-r15-45-" in doc["name"]
    # the defaults write exactly the documents they always did (the committed suite is unchanged)
    assert "field" not in generate_instance("uniform", 4, 4, 1, 0, 0)["generator"]


def test_generate_cli_field_and_radius(tmp_path):
    from test_comparisons import cli
    proc = cli("generate", "--layout", "corridor", "--n-uavs", "5", "--n-tasks", "5", "--zones", "20",
               "--field", "5000", "--radius", "10", "30", "--out", tmp_path)
    assert proc.returncode == 0, proc.stderr
    inst = load_instance(proc.stdout.split()[0])
    assert inst.generator["field"] == 5000 and inst.zone_radii.max() <= 30
    bad = cli("generate", "--layout", "corridor", "--n-uavs", "5", "--n-tasks", "5", "--radius", "10",
              "--out", tmp_path)
    assert bad.returncode == 2 and "--radius" in bad.stderr and "Traceback" not in bad.stderr


def test_scaling_generates_the_zones_asked_for_per_size(tmp_path):
    from allocbench.scaling import run_scaling
    report = run_scaling(sizes=[3, 4], per_size=1, runs=1, solvers=["lsa", "greedy"], seed=0, out=str(tmp_path),
                         budget=50, workers=1, command="test", zones=[0, 25])
    files = sorted((tmp_path / "instances").glob("*/*.json"))
    counts = {load_instance(f).n_uavs: load_instance(f).n_zones for f in files}
    assert counts == {3: 0, 4: 25} and "0 at n = 3, 25 at n = 4" in report.read_text()
    with pytest.raises(ValueError, match="--zones: give one count"):
        run_scaling(sizes=[3, 4], per_size=1, runs=1, solvers=["lsa"], seed=0, out=str(tmp_path / "x"), budget=50,
                    workers=1, command="test", zones=[1, 2, 3])


def test_the_layout_is_read_from_generated_converted_and_older_files():
    doc = generate_instance("corridor", 3, 3, 1, 2, 0)
    assert doc["generator"]["layout"] == "corridor" and "family" not in doc["generator"]
    assert parse_instance(doc, "x").layout == "corridor"
    older = {**doc, "generator": {("family" if k == "layout" else k): v for k, v in doc["generator"].items()}}
    assert parse_instance(older, "x").layout == "corridor"  # written before the rename
    converted = {"name": "c", "costs": [[1.0, 2.0], [2.0, 1.0]], "generator": {"collection": "or-library"}}
    assert parse_instance(converted, "c").layout == "or-library"
    assert parse_instance({"name": "p", "costs": [[1.0]]}, "p").layout is None
