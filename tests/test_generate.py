"""Random instance families: seeded, outside every zone, every task reachable, index-independent."""

from __future__ import annotations

import numpy as np
import pytest

from allocbench import cost_matrix
from allocbench.generate import generate_instance, write_family
from allocbench.instance import load_instance, parse_instance


@pytest.mark.parametrize("family", ["uniform", "corridor"])
def test_points_outside_zones_and_every_task_reachable(family):
    for index in range(5):
        inst = parse_instance(generate_instance(family, 12, 9, 3, 11, index), "x")
        dist = np.hypot(*(np.concatenate([inst.uavs, inst.tasks])[:, None, :] - inst.zone_centers[None]).transpose(2, 0, 1))
        assert (dist > inst.zone_radii).all()
        assert np.isfinite(cost_matrix(inst, "exact")).any(axis=0).all()


def test_an_instance_does_not_depend_on_how_many_are_drawn(tmp_path):
    few = write_family("uniform", 5, 5, 2, 3, 2, tmp_path / "few")
    many = write_family("uniform", 5, 5, 2, 3, 4, tmp_path / "many")
    for path in few:
        assert path.read_bytes() == (tmp_path / "many" / path.name).read_bytes()
    assert len(many) == 4 and load_instance(many[3]).generator["index"] == 3


@pytest.mark.parametrize("args, match", [
    (("spiral", 3, 3, 0, 0, 0), "unknown family 'spiral'"),
    (("uniform", 0, 3, 0, 0, 0), "--n-uavs: must be at least 1"),
    (("uniform", 3, 3, -1, 0, 0), "--zones: must be >= 0"),
])
def test_bad_parameters(args, match):
    with pytest.raises(ValueError, match=match):
        generate_instance(*args)
