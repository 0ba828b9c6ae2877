"""DE/rand/1's donors: three distinct population indices per target, the target excluded or not."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


def any_distinct_donors(rng: np.random.Generator, size: int, generations: int) -> NDArray[np.int64]:
    """Three distinct indices per target, any of which may be the target itself."""
    if size < 3:
        raise ValueError(f"DE/rand/1 needs a population of at least 3, got {size}")
    keys = rng.random((generations, size, size))
    return np.argpartition(keys, 3, axis=-1)[..., :3]


def donor_draws(rng: np.random.Generator, size: int, generations: int | None = None) -> NDArray[np.int64]:
    """The raw draws behind :func:`distinct_donors`, shape (3, generations, size) or (3, size):
    r1 uniform in [0, size - 1), then r2 in [0, size - 2), then r3 in [0, size - 3)."""
    if size < 4:
        raise ValueError(f"DE/rand/1 needs a population of at least 4, got {size}")
    shape = (size,) if generations is None else (generations, size)
    return np.stack([rng.integers(0, size - k, shape) for k in (1, 2, 3)])


def step_over(draws: NDArray[np.int64]) -> NDArray[np.int64]:
    """Donor indices from :func:`donor_draws`: each draw, a rank among the indices still allowed,
    mapped by stepping over the excluded ones (the target, then r1, then r2), shape (..., size, 3)."""
    r1, r2, r3 = draws.copy()
    target = np.arange(r1.shape[-1])
    r1 += r1 >= target
    lo, hi = np.minimum(target, r1), np.maximum(target, r1)
    r2 += r2 >= lo
    r2 += r2 >= hi
    # the three excluded indices in ascending order (a sort of three distinct values, elementwise)
    first, last = np.minimum(lo, r2), np.maximum(hi, r2)
    middle = target + r1 + r2 - first - last
    for row in (first, middle, last):
        r3 += r3 >= row
    return np.stack([r1, r2, r3], axis=-1)


def distinct_donors(rng: np.random.Generator, size: int, generations: int | None = None) -> NDArray[np.int64]:
    """For every target i in range(size), three distinct indices r1, r2, r3, none equal to i.

    Uniform over ordered triples: r1 is uniform over the size - 1 others, r2 over the size - 2
    left, r3 over the size - 3 left; each draw is a rank among the allowed indices, mapped by
    stepping over the excluded (sorted) indices. With ``generations`` the draws for that many
    generations come at once, shape (generations, size, 3); otherwise shape (size, 3).
    """
    return step_over(donor_draws(rng, size, generations))
