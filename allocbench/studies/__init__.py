"""Studies built on the family-blind harness, each with its own tables, report sections and files:
the paper's experiments (:mod:`.paper`) and PyVRP against wall time on routing (:mod:`.wall_time`); the
scaling study is :mod:`allocbench.scaling`.

A :class:`.study.Study` is a value, like a family: the analysis calls its ``analyse`` and keeps the result
under its name in ``Tables.studies``, the report puts its ``sections`` before the appendix, and the
output folder gets its ``write_files``. The generic harness, analysis and report name no study;
:func:`default_studies` is the list a sweep runs.
"""

from __future__ import annotations

from typing import Any


def default_studies() -> tuple[Any, ...]:
    """The studies every sweep runs: the paper study and the wall-time study."""
    from allocbench.studies.paper import STUDY as PAPER
    from allocbench.studies.wall_time import STUDY as WALL_TIME
    return (PAPER, WALL_TIME)
