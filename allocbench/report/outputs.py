"""Write a sweep's output folder: the CSVs, provenance, the figures (drawn in parallel; one that
cannot be drawn is a line of the report, never its end), report.md and report.html."""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from allocbench.analysis.metrics import Tables
from allocbench.instances.instance_file import Instance
from allocbench.report import anytime as anytime_report
from allocbench.report import sections as report_sections
from allocbench.report.document import render_markdown
from allocbench.report.drawing import Drawn, Figure
from allocbench.report.markdown import csv_safe, file_stem


def write_outputs(out_dir: Path, tables: Tables, instances: dict[str, Instance], prov: dict[str, Any],
                  command: str, plots: bool = True, say: Callable[[str], None] | None = None,
                  studies: Sequence[Any] = ()) -> Path:
    """Write results.csv, summary.csv, report.md, provenance.json (``prov``, see :func:`provenance`)
    and plots/ into ``out_dir``, and each study's files; the report is the generic sections with each
    study's before the appendix. ``say`` hears of each step (the figures take most of the time)."""
    say = say or (lambda text: None)
    out_dir.mkdir(parents=True, exist_ok=True)
    from allocbench.analysis.columns import RESULT_FIELDS, SUMMARY_FIELDS, TEST_FIELDS
    from allocbench.analysis.metrics import typed
    csv_safe(typed(tables.results, RESULT_FIELDS)).to_csv(out_dir / "results.csv", index=False)
    csv_safe(typed(tables.summary, SUMMARY_FIELDS)).to_csv(out_dir / "summary.csv", index=False)
    written = []
    for study in studies:
        if study.write_files is not None and study.name in tables.studies:
            written += study.write_files(tables.studies[study.name], out_dir)
    csv_safe(typed(tables.tests, TEST_FIELDS)).to_csv(out_dir / "tests.csv", index=False)
    (out_dir / "provenance.json").write_text(json.dumps(prov, indent=2) + "\n")
    say(f"wrote results.csv ({len(tables.results)} runs), summary.csv, {''.join(f'{name}, ' for name in written)}"
        "tests.csv")
    drawn = Drawn()
    if plots:
        drawn = _draw(out_dir, tables, instances, say)
    _remove_stale_figures(out_dir / "plots", drawn)
    sections = (*report_sections.BEFORE_STUDIES, *(s for study in studies for s in study.sections),
                *report_sections.APPENDIX)
    (out_dir / "report.md").write_text(render_markdown(tables, prov, command, drawn.files, drawn.failed, sections))
    from allocbench.report.html import write_html
    write_html(out_dir / "report.md")  # the page to read in a browser; the Markdown stays the archive
    return out_dir / "report.md"


def _remove_stale_figures(folder: Path, drawn: Drawn) -> None:
    """A report folder holds the figures of its own report only: PNGs an older sweep drew there go."""
    if not folder.is_dir():
        return
    keep = {Path(name).name for names in drawn.files.values() for name in names}
    for path in folder.glob("*.png"):
        if path.name not in keep:
            path.unlink(missing_ok=True)


def _figure_progress(say: Callable[[str], None], every_s: float = 10.0) -> Callable[[int, int], None]:
    import time
    state = {"last": time.perf_counter()}

    def report(done: int, total: int) -> None:
        now = time.perf_counter()
        if done == total or now - state["last"] >= every_s:
            state["last"] = now
            say(f"drew {done} of {total} figures")
    return report


def _draw(out_dir: Path, tables: Tables, instances: dict[str, Instance], say: Callable[[str], None]) -> Drawn:
    from allocbench.report.drawing import draw_all
    folder = out_dir / "plots"
    folder.mkdir(exist_ok=True)
    try:
        figures = _figure_jobs(folder, tables, instances)
    except Exception as exc:  # noqa: BLE001 - no figure sinks the report, nor does planning them
        from allocbench.core.failures import first_line
        return Drawn(failed=[("plots/*", f"the figures could not be planned: {first_line(exc)}")])
    say(f"drawing {len(figures)} figures ...")
    return draw_all(figures, progress=_figure_progress(say))


def _figure_jobs(folder: Path, tables: Tables, instances: dict[str, Instance]) -> list[Figure]:
    from allocbench.analysis.metrics import best_plan
    from allocbench.analysis.profiles import gap_bands
    from allocbench.report import plots, profile_plots
    figures = anytime_report.figures(folder, tables)
    colors = anytime_report.solver_colors(tables)
    results = tables.results
    for name, inst in sorted(instances.items()):
        models = [m for m in ("exact", "fast", "euclidean", "matrix") if ((results["instance"] == name)
                                                                         & (results["model"] == m)).any()]
        if not models:
            continue
        model = models[0]
        # the paper's instances are drawn under the model the paper used for its figures
        claimed = [ref.model for ref in inst.reference if ref.model in models]
        if not inst.is_matrix and claimed:
            model = claimed[0]
        if not inst.is_matrix:  # a map draws each UAV's flights, in its own colour
            found = best_plan(results, name, model)
            if found is not None:
                plan, what = found
                path = folder / f"map-{file_stem(name)}.png"
                paths = "exact paths around the zones" if model == "exact" else "straight flights"
                title = f"{name}: {what} plan under the {model} model ({paths}; one colour per UAV)"
                figures.append(Figure("maps", path, plots.allocation_map, (inst, plan, model, path, title)))
        cell = results[(results["instance"] == name) & (results["model"] == model) & (results["kind"] == "heuristic")
                       & (results["status"] != "skipped")]  # the legend names only the solvers that ran here
        if cell.empty or not np.isfinite(float(cell["optimum"].iloc[0])):
            continue
        path = folder / f"convergence-{file_stem(name)}.png"
        figures.append(Figure("convergence", path, profile_plots.gap_convergence,
                              (gap_bands(cell, tables.histories), path, f"{name} ({model} model): best-so-far gap",
                               colors)))
    return figures
