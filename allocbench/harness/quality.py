"""The quality guard: record a baseline of optima and heuristic quality, and check a re-run against it."""

from __future__ import annotations

import json
import math
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pandas as pd

from allocbench.harness.sweep import SweepConfig, run_sweep

# A heuristic regresses when its success rate drops by more than SUCCESS_DROP (absolute) or its mean
# gap grows past GAP_GROWTH x the baseline + GAP_SLACK. Seeds are fixed, so on one platform the re-run
# is identical; the slack absorbs last-bit differences between platforms' math libraries, which a
# population heuristic amplifies.
SUCCESS_DROP = 0.2
GAP_GROWTH = 1.5
GAP_SLACK = 1e-4
OPTIMUM_RTOL = 1e-9


def registered_solvers(names: list[Any], where: str) -> list[str]:
    """A baseline names registered solvers only: a data file never imports or runs code."""
    from allocbench.solvers import SOLVERS, did_you_mean
    for name in names:
        if not isinstance(name, str) or name not in SOLVERS:
            hint = did_you_mean(name, SOLVERS) if isinstance(name, str) else ""
            raise ValueError(f"{where}: {name!r} is not a registered solver{hint}; a baseline may name only "
                             "registered solvers (user callables come from the command line or the Python API)")
    return list(names)


def _sweep(config: dict[str, Any], out: str | None,
           progress: Callable[[int, int], None] | None = None) -> pd.DataFrame:
    with tempfile.TemporaryDirectory() as scratch:
        target = out or scratch
        run_sweep(SweepConfig(instances=config["instances"], out=target, solvers=tuple(config["solvers"]),
                              runs=config["runs"], seed=config["seed"], budget=config["budget"],
                              workers=config.get("workers", 0), plots=False, open_readings=False), progress=progress)
        return pd.read_csv(Path(target) / "summary.csv")


def write_baseline(path: str | Path, instances: str, solvers: list[str] | None, runs: int, seed: int = 0,
                   budget: int = 20_000, progress: Callable[[int, int], None] | None = None) -> Path:
    """Run the quality suite once and record its optima and per-cell quality as the baseline."""
    chosen = registered_solvers(solvers or ["lsa", "paper-de", "memetic-de", "greedy"], "--solvers")
    config: dict[str, Any] = {"instances": instances, "solvers": chosen, "runs": runs, "seed": seed, "budget": budget}
    summary = _sweep(config, None, progress)
    cells = summary[["instance", "model", "solver", "kind", "optimum", "success_rate", "gap_mean"]]
    doc = {"allocbench_output": "baseline",
           "regenerate": f"allocbench check --write --baseline {path} --instances {instances} --solvers "
                         f"{' '.join(config['solvers'])} --runs {runs}",
           "config": config, "cells": cells.to_dict(orient="records")}
    Path(path).write_text(json.dumps(doc, indent=1) + "\n")
    return Path(path)


def compare(baseline: list[dict], current: pd.DataFrame) -> list[str]:
    """Regressions of ``current`` (a summary frame) against baseline cells."""
    now = {(r["instance"], r["model"], r["solver"]): r for r in current.to_dict(orient="records")}
    problems = []
    for cell in baseline:
        key = (cell["instance"], cell["model"], cell["solver"])
        label = " / ".join(key)
        row = now.get(key)
        if row is None:
            problems.append(f"{label}: missing from the re-run")
            continue
        if not math.isclose(row["optimum"], cell["optimum"], rel_tol=OPTIMUM_RTOL, abs_tol=1e-12):
            problems.append(f"{label}: optimum {row['optimum']:.12g} differs from the baseline {cell['optimum']:.12g}")
        if cell["kind"] == "exact" and row["success_rate"] < 1.0:
            problems.append(f"{label}: the exact solver no longer reaches the proven optimum")
        if cell["kind"] == "heuristic":
            if row["success_rate"] < cell["success_rate"] - SUCCESS_DROP:
                problems.append(f"{label}: success rate {row['success_rate']:.3f} < baseline "
                                f"{cell['success_rate']:.3f}")
            if row["gap_mean"] > cell["gap_mean"] * GAP_GROWTH + GAP_SLACK:
                problems.append(f"{label}: mean gap {row['gap_mean']:.6g} > baseline {cell['gap_mean']:.6g}")
    return problems


def check_baseline(path: str | Path, out: str | None = None,
                   progress: Callable[[int, int], None] | None = None) -> list[str]:
    """Re-run the baseline's suite with its own configuration; return the regressions (empty = pass)."""
    try:
        doc = json.loads(Path(path).read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise ValueError(f"not a baseline file: invalid JSON at line {exc.lineno} ({exc.msg})") from None
    except UnicodeDecodeError:
        raise ValueError("not a baseline file: not UTF-8 text") from None
    except RecursionError:
        raise ValueError("not a baseline file: its JSON is nested deeper than Python reads") from None
    except OSError as exc:
        raise ValueError(f"cannot read the baseline: {exc.strerror or exc}") from None
    if not isinstance(doc, dict) or not isinstance(doc.get("config"), dict) or not isinstance(doc.get("cells"), list):
        raise ValueError("not a baseline file (no config and cells); write one with check --write")
    config = checked_config(doc["config"])
    return compare(doc["cells"], _sweep(config, out, progress))


MAX_RUNS = 1_000  # a baseline is a data file: it may not ask for more work than a person would


def checked_config(given: dict[str, Any]) -> dict[str, Any]:
    """A baseline's configuration, held to what the command line allows (a data file may not ask
    for 40 workers on 2 CPUs, or 10^8 runs)."""
    from allocbench.harness.workers import available_cpus
    config = dict(given)
    config["solvers"] = registered_solvers(list(config.get("solvers", [])), "config.solvers")
    if not isinstance(config.get("instances"), str):
        raise ValueError("config.instances: expected the instance folder (a string)")
    for key, low, high in (("runs", 1, MAX_RUNS), ("seed", 0, 2**63 - 1), ("budget", 1, 10**9)):
        value = config.get(key)
        if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
            raise ValueError(f"config.{key}: expected a whole number from {low} to {high}, got {value!r}")
    workers = config.get("workers", 0)
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 0:
        raise ValueError(f"config.workers: expected a whole number >= 0, got {workers!r}")
    config["workers"] = min(workers, available_cpus())
    return config
