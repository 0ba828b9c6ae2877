"""Sizes a user can type, checked against what this machine can hold before any memory is taken: one
line naming the flag and the size, never a MemoryError after a minute."""

from __future__ import annotations

import os

GIB = 1024 ** 3
# what the exact model's zone graph holds per pair of zone boundary points (bitangent endpoints, their
# all-pairs path lengths and predecessors), in bytes: measured order of magnitude, not a bound
ZONE_PAIR_BYTES = 64.0
MATRIX_COPIES = 4  # a cost matrix is held a few times over (the float matrix, its checks, a solver's copy)


def memory_available() -> int:
    """Bytes this machine can give now: MemAvailable from /proc/meminfo, else the physical memory."""
    try:
        with open("/proc/meminfo") as handle:
            for line in handle:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return int(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        return 8 * GIB


def check_fits(flag: str, what: str, needed_bytes: float) -> None:
    """ValueError ``FLAG: WHAT needs about N GiB, more than the M GiB this machine has available`` when
    ``needed_bytes`` exceeds half the memory available (the rest is the solvers')."""
    available = memory_available()
    if needed_bytes > available / 2:
        raise ValueError(f"{flag}: {what} needs about {needed_bytes / GIB:,.1f} GiB, more than half of the "
                         f"{available / GIB:,.1f} GiB this machine has available")


def check_instance_size(flag: str, n_uavs: int, n_tasks: int, n_zones: int = 0, legs: bool = False) -> None:
    """The cost matrix (or, with ``legs``, the square leg matrix of a routing instance) and the exact
    model's zone graph of an instance of this size must fit in memory."""
    points = n_uavs + n_tasks
    entries = float(points) ** 2 if legs else float(n_uavs) * float(n_tasks)
    shape = f"{points} x {points} legs" if legs else f"a {n_uavs} x {n_tasks} cost matrix"
    check_fits(flag, shape, entries * 8 * MATRIX_COPIES)
    if n_zones:
        check_fits("--zones", f"the zone graph of {n_zones:,} zones", (2.0 * n_zones) ** 2 * ZONE_PAIR_BYTES)
