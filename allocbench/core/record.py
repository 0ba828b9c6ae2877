"""One run's record: the single statement of the run schema, from which the store's columns, the
harness's records and the analysis's reading of them derive."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields
from typing import Any

from allocbench.core.family import DEFAULT_FAMILY


@dataclass(frozen=True)
class RunRecord:
    """What the store keeps of one run, flat (nevergrad-style: every run a record, failures too).

    The first block is the run's plan (what was asked, under which code), the second its outcome as
    the harness checked it; ``finished_utc`` says when. The store adds a ``digest`` column.
    """

    run_key: str
    instance: str
    instance_hash: str
    matrix_hash: str
    path: str
    model: str
    solver: str
    kind: str
    repetition: int
    seed: int
    budget: int
    time_limit_s: float | None
    cost: float = math.inf
    assignment: list[int | None] = field(default_factory=list)
    status: str = "error"
    proven: bool = False
    nfe: int = 0
    nfe_to_best: int = 0
    seconds: float = 0.0
    message: str = ""
    history: list[list[float]] = field(default_factory=list)
    finished_utc: str = ""
    code_id: str = ""
    params: dict[str, Any] = field(default_factory=dict)
    version: str = ""
    commit_id: str | None = None
    dirty: bool | None = None
    read_costs: bool = False
    certificate_s: float = 0.0
    problem: str = DEFAULT_FAMILY
    total: float = math.nan
    lower_bound: float = math.nan

    def as_dict(self) -> dict[str, Any]:
        """The record as the plain dict that travels between processes and into the store."""
        return asdict(self)


RUN_FIELDS: tuple[str, ...] = tuple(f.name for f in fields(RunRecord))
JSON_FIELDS = ("assignment", "history", "params")  # kept as JSON text in the store
NUMBER_FIELDS = ("cost", "seconds", "time_limit_s", "certificate_s", "total", "lower_bound")  # inf and NaN kept
