"""A report is a list of sections, each a function of the report's context (its tables, computed
beforehand by :mod:`allocbench.analysis.tables`, the provenance and the figures drawn) returning its
Markdown lines; :mod:`allocbench.report.sections` holds the generic ones, a study its own
(:mod:`allocbench.studies.paper_report`), and :mod:`allocbench.report.outputs` lists them in order. The text
helpers are :mod:`allocbench.report.markdown`."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from allocbench.analysis.metrics import Tables
from allocbench.report.markdown import csv_safe, file_stem, markdown_table, md_text, safe_cell  # noqa: F401 - re-exported
from allocbench.report.markdown import fmt as _fmt  # noqa: F401 - re-exported


@dataclass(frozen=True)
class ReportContext:
    """What every section reads: the tables, the provenance, the command, the figures drawn (by kind)
    and those that could not be drawn (file, why)."""

    tables: Tables
    prov: dict[str, Any]
    command: str
    plot_files: dict[str, list[str]]
    figure_failures: list[tuple[str, str]] = field(default_factory=list)


Section = Callable[[ReportContext], list[str]]


def render_markdown(tables: Tables, prov: dict[str, Any], command: str, plot_files: dict[str, list[str]],
                    figure_failures: list[tuple[str, str]] | None = None,
                    sections: Sequence[Section] = ()) -> str:
    """The report.md text: the ``sections`` in order, from precomputed tables (no computing here
    beyond formatting)."""
    context = ReportContext(tables, prov, command, plot_files, list(figure_failures or []))
    return "\n".join(line for section in sections for line in section(context))
