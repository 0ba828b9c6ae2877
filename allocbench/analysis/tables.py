"""A sweep's analysis: every table of its report computed from the run records, by the measures of
:mod:`allocbench.analysis.metrics` and the tests of :mod:`allocbench.analysis.significance` and
:mod:`allocbench.analysis.profiles` (computing only; rendering is
:mod:`allocbench.report.document`); each study adds its own tables
(:mod:`allocbench.studies`)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import pandas as pd

from allocbench.analysis.audit import rescore
from allocbench.analysis.metrics import (
    Tables,
    accounting_table,
    bounds_only,
    cross_check,
    equal_time_table,
    failure_table,
    proven_by,
    results_frame,
    suite_by_size,
    summary_frame,
)
from allocbench.analysis.profiles import (
    ecdf_panels,
    ert_by_size,
    friedman,
    hitting_times,
    performance_ratios,
    rank_test_rows,
)
from allocbench.analysis.published import published_optima
from allocbench.analysis.significance import cell_tests
from allocbench.core.family import DEFAULT_FAMILY
from allocbench.instances.instance_file import Instance


def analyse(records: list[dict[str, Any]], skipped: list[dict[str, Any]], instances: dict[str, Instance],
            matrices: dict[tuple[str, str], np.ndarray], errors: list[str] | None = None,
            notes: list[str] | None = None, reference: str = "paper-de",
            data: dict[tuple[str, str], Any] | None = None, studies: Sequence[Any] = ()) -> Tables:
    """All tables of a report from the run records (computing only; rendering is report.py); each
    of ``studies`` (:class:`allocbench.studies.Study`) adds its own, under its name."""
    tampered = rescore(records, matrices, data)
    results = results_frame(records, skipped)
    summary = summary_frame(results, instances)
    histories = {(r["instance"], r["model"], r["solver"], int(r["repetition"])): r["history"] or []
                 for r in records if r["kind"] == "heuristic"}
    hits = hitting_times(results, histories, instances)
    lap_results, lap_hits = _of_family(results, hits, DEFAULT_FAMILY)
    keys = matrix_keys(matrices, data)
    rank_test = friedman(lap_results, lap_hits, keys)
    tests = cell_tests(results, reference)
    across_rows = rank_test_rows(rank_test) if rank_test is not None else []
    families: dict[str, dict[str, Any]] = {}
    for family in sorted(set(results["problem"]) - {DEFAULT_FAMILY}):
        sub_results, sub_hits = _of_family(results, hits, family)
        family_test = friedman(sub_results, sub_hits, keys)
        families[family] = dict(rank_test=family_test, ecdf=ecdf_panels(sub_hits)[0])
        if family_test is not None:
            across_rows += [{**row, "instance": f"(all {family})"} for row in rank_test_rows(family_test)]
    if across_rows:
        across = pd.DataFrame(across_rows, columns=tests.columns)
        tests = pd.concat([tests, across], ignore_index=True) if len(tests) else across
    lap_ecdf = ecdf_panels(lap_hits)
    ecdf = (lap_ecdf[0], ecdf_panels(hits)[1])
    return Tables(hits=hits, ert=ert_by_size(hits), ratios=performance_ratios(lap_results, lap_hits), ecdf=ecdf,
                  rank_test=rank_test, families=families,
                  results=results, summary=summary, problems=tampered + cross_check(results),
                  unproven=bounds_only(results),
                  proven=proven_by(results), failures=failure_table(results),
                  accounting=accounting_table(results, {label: study.extra_accounting for study in studies
                                                        for label in study.extra_solvers}),
                  equal_time=equal_time_table(results, histories, instances),
                  tests=tests, reference_solver=reference,
                  published=published_optima(instances, results),
                  studies={study.name: study.analyse(instances, results, summary, matrices) for study in studies},
                  suite=suite_by_size(summary, instances), histories=histories,
                  errors=list(errors or []), notes=list(notes or []), instances=dict(instances))


def matrix_keys(matrices: dict[tuple[str, str], np.ndarray],
                data: dict[tuple[str, str], Any] | None = None) -> dict[tuple[str, str], str]:
    """Per (instance, model), a hash of the data its runs solved: equal keys are the same problem."""
    import hashlib
    keys = {}
    for cell, costs in matrices.items():
        digest = hashlib.sha256(np.ascontiguousarray(costs, dtype=float).tobytes())
        extra = (data or {}).get(cell)
        for name in ("weights", "capacities"):
            values = getattr(extra, name, None)
            if values is not None:
                digest.update(np.ascontiguousarray(values, dtype=float).tobytes())
        digest.update(str(np.shape(costs)).encode())
        keys[cell] = digest.hexdigest()[:16]
    return keys


def _of_family(results: pd.DataFrame, hits: pd.DataFrame, family: str) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The runs and hitting times of one problem family."""
    chosen = results[results["problem"] == family]
    names = set(chosen["instance"])
    return chosen, hits[hits["instance"].isin(names)] if "instance" in hits else hits
