"""routing's instance fields (issue 25, work in progress): objective, open tours, speeds, services,
ranges, time limits and prizes, validated with one-line ``FILE: field: problem`` errors."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from allocbench.families.routing_tours import OBJECTIVES
from allocbench.instances.instance_file import _Checker, _numbers

KEYS = {"objective": "coordinate", "open": "coordinate", "speeds": "coordinate", "services": "coordinate",
        "ranges": "coordinate", "time_limits": "coordinate", "prizes": "coordinate"}


def parse_instance(check: _Checker, data: dict[str, Any], costs: NDArray[np.float64] | None,
                   uavs: NDArray[np.float64], tasks: NDArray[np.float64]) -> dict[str, Any]:
    """The routing fields, validated; every task must be reachable (out and back unless open) by some
    UAV within its limits even in a straight line, the shortest any distance model flies."""
    if costs is not None:
        raise check.fail("costs", "a routing instance flies legs between points: give uavs and tasks, not costs")
    n_uavs, n_tasks = len(uavs), len(tasks)
    objective = data.get("objective", "total")
    if objective not in OBJECTIVES:
        raise check.fail("objective", f"expected one of {', '.join(OBJECTIVES)}, got {objective!r}")
    open_tours = data.get("open", False)
    if not isinstance(open_tours, bool):
        raise check.fail("open", f"expected true or false, got {open_tours!r}")
    fields: dict[str, Any] = {"objective": objective, "open": open_tours}
    fields["speeds"] = (_numbers(check, data["speeds"], "speeds", n_uavs, "UAV", 0.0, strict=True)
                        if "speeds" in data else np.ones(n_uavs))
    fields["services"] = (_numbers(check, data["services"], "services", n_tasks, "task", 0.0, strict=False)
                          if "services" in data else np.zeros(n_tasks))
    for key in ("ranges", "time_limits"):
        fields[key] = _numbers(check, data[key], key, n_uavs, "UAV", 0.0, strict=True) if key in data else None
    if objective == "prize":
        if "prizes" not in data:
            raise check.fail("prizes", "missing required key (objective 'prize' collects each task's prize)")
        if fields["ranges"] is None and fields["time_limits"] is None:
            raise check.fail("objective", "'prize' needs ranges or time_limits (without a limit every task is "
                                          "collected)")
        fields["prizes"] = _numbers(check, data["prizes"], "prizes", n_tasks, "task", 0.0, strict=False)
    elif "prizes" in data:
        raise check.fail("prizes", f"only objective 'prize' collects prizes (this instance's is {objective!r})")
    else:
        fields["prizes"] = None
    _check_reachable_straight(check, uavs, tasks, fields)
    return fields


def _check_reachable_straight(check: _Checker, uavs: NDArray[np.float64], tasks: NDArray[np.float64],
                              fields: dict[str, Any]) -> None:
    """A task no UAV can fly to (and back, unless open) within its range and time limit, even in a
    straight line, cannot be served under any model: refused here, naming the task."""
    straight = np.hypot(uavs[:, None, 0] - tasks[None, :, 0], uavs[:, None, 1] - tasks[None, :, 1])
    length = straight if fields["open"] else 2 * straight
    fits = np.ones(straight.shape, dtype=bool)
    if fields["ranges"] is not None:
        fits &= length <= fields["ranges"][:, None] * (1 + 1e-12)
    if fields["time_limits"] is not None:
        time = length / fields["speeds"][:, None] + fields["services"][None, :]
        fits &= time <= fields["time_limits"][:, None] * (1 + 1e-12)
    for j in np.flatnonzero(~fits.any(axis=0)):
        trip = "one way" if fields["open"] else "there and back"
        raise check.fail(f"tasks[{j}]", f"no UAV can reach this task {trip} within its limits, even in a straight "
                                        f"line (nearest base {float(straight[:, j].min()):.6g} away)")
