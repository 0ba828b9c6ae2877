"""Paths and small documents shared by the tests."""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "instances" / "paper"


def simple_doc(**changes):
    doc = {"name": "tiny", "uavs": [[0, 0], [0, 10]], "tasks": [[100, 0], [100, 10]],
           "zones": [{"center": [50, 5], "radius": 3}]}
    doc.update(changes)
    return doc


def run_cli(*args, env_extra=None, cwd=None, timeout=600):
    """``python -m allocbench ARGS`` as a user runs it: a real process, its output captured."""
    import os
    import subprocess
    import sys
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    env.update(env_extra or {})
    return subprocess.run([sys.executable, "-m", "allocbench", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, env=env, timeout=timeout)


def reseal(store_path):
    """Recompute every stored row's checksum, as a forger who knows the format would after an edit."""
    import sqlite3

    from allocbench.harness.store import COLUMNS, _digest
    with sqlite3.connect(store_path) as db:
        rows = db.execute(f"SELECT rowid, {', '.join(COLUMNS[:-1])} FROM runs").fetchall()
        for rowid, *values in rows:
            db.execute("UPDATE runs SET digest = ? WHERE rowid = ?", (_digest(list(values)), rowid))


def cli_here(*args, cwd=None):
    """``allocbench ARGS`` through :func:`allocbench.cli.main` in this process: its exit code, stdout and
    stderr as the command gives them, without a new interpreter's start-up (about 2 s of imports each).
    For tests of what a command computes and says; the tests of the process itself (exit on a signal,
    no traceback from the interpreter, a user's module on PYTHONPATH) start a real one (:func:`run_cli`)."""
    import contextlib
    import io
    import os
    import subprocess

    from allocbench.cli import main
    out, err = io.StringIO(), io.StringIO()
    here = os.getcwd()
    try:
        if cwd is not None:
            os.chdir(cwd)
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                code = main([str(a) for a in args])
            except SystemExit as exc:  # argparse's usage errors
                code = exc.code if isinstance(exc.code, int) else 0 if exc.code is None else 1
    finally:
        os.chdir(here)
    return subprocess.CompletedProcess(["allocbench", *map(str, args)], code, out.getvalue(), err.getvalue())
