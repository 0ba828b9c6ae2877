"""The paper study as a study of the sweep: its tables (the paper's figures beside the proven optima,
their attainability, the rounding bounds of its statistics, the re-scored published solutions, the
fast model's error, and the paper's DE under its open readings), its report section and its file."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from allocbench.instances.instance_file import Instance
from allocbench.report.markdown import csv_safe
from allocbench.solvers.heuristics.paper_de import OPEN_READINGS
from allocbench.studies.evidence import attainability_verdicts, reference_figures, sensitivity, summary_checks
from allocbench.studies.paper_figures import model_error, reference_rows, rescored_solutions
from allocbench.studies.paper_report import paper_study_lines
from allocbench.studies.study import Study


@dataclass
class PaperTables:
    """What the paper study's section and references.csv read."""

    reference: pd.DataFrame = field(default_factory=pd.DataFrame)
    rescored: pd.DataFrame = field(default_factory=pd.DataFrame)
    model_error: pd.DataFrame = field(default_factory=pd.DataFrame)
    figures: pd.DataFrame = field(default_factory=pd.DataFrame)        # attainability of published figures
    verdicts: pd.DataFrame = field(default_factory=pd.DataFrame)       # ... per instance x model x source
    summary_checks: pd.DataFrame = field(default_factory=pd.DataFrame)  # stated statistics vs rounding bounds
    sensitivity: pd.DataFrame = field(default_factory=pd.DataFrame)    # the paper's DE under its open readings


def analyse(instances: dict[str, Instance], results: pd.DataFrame, summary: pd.DataFrame,
            matrices: dict[tuple[str, str], np.ndarray]) -> PaperTables:
    """The paper study's tables from the sweep's results (computing only)."""
    figures = reference_figures(instances, matrices)
    return PaperTables(reference=reference_rows(instances, results, summary, matrices),
                       rescored=rescored_solutions(instances, matrices),
                       model_error=model_error(instances, results, matrices),
                       figures=figures, verdicts=attainability_verdicts(figures),
                       summary_checks=summary_checks(instances), sensitivity=sensitivity(results, instances))


def write_files(tables: PaperTables, out_dir: Path) -> list[str]:
    """references.csv: every published figure with its attainability."""
    figures = tables.figures.drop(columns=["claimed_model", "half_width"], errors="ignore")
    csv_safe(figures).to_csv(out_dir / "references.csv", index=False)
    return ["references.csv"]


def section(context: Any) -> list[str]:
    """The paper study's section of the report."""
    return paper_study_lines(context.tables.studies["paper"])


def _note(readings: Sequence[str], cells: int) -> str:
    return (f"also running paper-de's open readings ({', '.join(readings)}) on the {cells} instance x "
            "models with published figures (--no-open-readings skips them)")


STUDY = Study(name="paper", analyse=analyse, sections=(section,), write_files=write_files,
              extra_solvers=OPEN_READINGS,
              adds_extra=lambda config, solvers: bool(config.open_readings) and "paper-de" in solvers,
              covers=lambda instance: bool(instance.paper_references), extra_note=_note,
              extra_accounting="an open reading of the paper's DE, run on the instances with published figures only; ")
