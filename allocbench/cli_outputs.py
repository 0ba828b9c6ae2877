"""The verbs of the command line that read a sweep's output folder: report, compare and export."""

from __future__ import annotations

import argparse
import os
import shlex
import sys
from pathlib import Path

from allocbench.cli_parser import EXIT_QUALITY, UsageError
from allocbench.core.failures import first_line
from allocbench.harness.progress import progress_for, say_for


def _check_out(out: str) -> None:
    path = Path(out)
    if path.exists() and not path.is_dir():
        raise UsageError(f"--out: {out} is a file, not a folder")
    probe = path
    while not probe.exists():
        probe = probe.parent
    if not os.access(probe, os.W_OK | os.X_OK):
        raise UsageError(f"--out: cannot write into {probe}")


def cmd_report(args: argparse.Namespace) -> int:
    from allocbench.harness.store import StoreError
    from allocbench.harness.sweep import NoSweepError, SweepInterrupted, interrupts_stop_the_sweep, report_from_store
    progress = progress_for(True)
    try:
        with interrupts_stop_the_sweep():
            written = report_from_store(args.out, say=say_for(args.quiet, progress), plots=not args.no_plots)
    except SweepInterrupted as exc:
        print(f"allocbench: interrupted ({exc}): the report was not finished", file=sys.stderr)
        return exc.exit_code
    except (NoSweepError, StoreError) as exc:
        raise UsageError(str(exc)) from None
    except OSError as exc:
        raise UsageError(f"OUT: cannot write {exc.filename or args.out}: {exc.strerror or exc}") from None
    missing = written.planned - written.stored
    state = (f"incomplete: {missing} of {written.planned} planned runs are missing (run `{written.command}` to "
             "finish it)" if missing else f"complete: all {written.planned} planned runs")
    print(f"allocbench: report: {written.report} ({written.stored} stored runs; {state})", file=sys.stderr)
    for problem in written.problems:
        print(f"allocbench: cross-check failed: {problem}", file=sys.stderr)
    return EXIT_QUALITY if written.problems else 0


def cmd_compare(args: argparse.Namespace, argv: list[str]) -> int:
    from allocbench.harness.sweep_compare import CompareError, compare_sweeps, render_comparison
    if args.alpha >= 1:
        raise UsageError(f"--alpha: must be below 1, got {args.alpha}")
    try:
        comparison = compare_sweeps(args.out_a, args.out_b, args.alpha)
    except CompareError as exc:
        raise UsageError(str(exc)) from None
    except Exception as exc:  # noqa: BLE001 - a damaged folder is one line, never a traceback
        raise UsageError(f"{args.out_a}, {args.out_b}: cannot be compared as allocbench sweeps "
                         f"({first_line(exc)})") from None
    _check_out(args.out)
    out = Path(args.out)
    try:
        out.mkdir(parents=True, exist_ok=True)
        from allocbench.report.markdown import csv_safe
        csv_safe(comparison.cells).to_csv(out / "compare.csv", index=False)
        (out / "compare.md").write_text(render_comparison(comparison, args.out_a, args.out_b,
                                                          "allocbench " + " ".join(shlex.quote(a) for a in argv)))
        from allocbench.report.html import write_html
        write_html(out / "compare.md")
    except OSError as exc:
        raise UsageError(f"--out: cannot write {exc.filename or args.out}: {exc.strerror or exc}") from None
    for solver, verdict in comparison.verdicts.items():
        print(f"{solver}: {verdict}")
    for label, cells in (("only in OUT_A", comparison.only_a), ("only in OUT_B", comparison.only_b)):
        if cells:
            print(f"{len(cells)} cells {label} (listed in {out / 'compare.md'})")
    worse = [s for s, v in comparison.verdicts.items() if v.startswith("worse")]
    return EXIT_QUALITY if worse and args.fail_on_worse else 0


def cmd_export(args: argparse.Namespace) -> int:
    from allocbench.harness.export import ExportError, export_sweep
    from allocbench.harness.store import StoreError
    if Path(args.to).exists() and not Path(args.to).is_dir():
        raise UsageError(f"--to: {args.to} is a file, not a folder")
    try:
        written = export_sweep(args.out, args.fmt, args.to)
    except (ExportError, StoreError) as exc:
        raise UsageError(str(exc)) from None
    except OSError as exc:
        raise UsageError(f"--to: cannot write {exc.filename or args.to}: {exc.strerror or exc}") from None
    except Exception as exc:  # noqa: BLE001 - a damaged folder is one line, never a traceback
        raise UsageError(f"OUT: {args.out}: cannot be exported as an allocbench sweep ({first_line(exc)})") from None
    print(f"allocbench: wrote {len(written)} file{'s' if len(written) != 1 else ''} under {args.to}", file=sys.stderr)
    return 0
