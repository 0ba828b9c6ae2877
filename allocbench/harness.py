"""The harness: plan (instance x model x solver x repetition) runs, derive their seeds, execute them
in local processes or on a Dask cluster, and keep every finished run in the store."""

from __future__ import annotations

import hashlib
import json
import os
import sys
import time
import zlib
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .distance import cost_matrix
from .instance import Instance, InstanceError, load_instance
from .solvers import DEFAULT_BUDGET, SOLVERS, resolve_solver
from .solvers.base import InfeasibleError, check_cost_matrix
from .store import ResultStore


@dataclass(frozen=True)
class RunSpec:
    """One picklable unit of work; ``costs`` travels with it so workers never rebuild geometry."""

    run_key: str
    instance: str
    instance_hash: str
    path: str
    model: str
    solver: str
    kind: str
    repetition: int
    seed: int
    budget: int
    time_limit_s: float | None
    costs: NDArray[np.float64] = field(repr=False, compare=False)


@dataclass
class Plan:
    """What a sweep will do: runs to execute, rows recorded without running, and input errors."""

    specs: list[RunSpec] = field(default_factory=list)
    skipped: list[dict[str, Any]] = field(default_factory=list)
    errors: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    instances: dict[str, Instance] = field(default_factory=dict)
    matrices: dict[tuple[str, str], NDArray[np.float64]] = field(default_factory=dict)


def _name_key(text: str) -> int:
    return zlib.crc32(text.encode("utf-8"))


def derive_seed(root_seed: int, instance: str, model: str, solver: str, repetition: int) -> int:
    """The run's seed from (root seed, instance, model, solver, repetition), independent of scheduling.

    ``numpy.random.SeedSequence(root, spawn_key=...)`` keyed by stable hashes of the names, so
    adding an instance or a solver never changes the seeds of the others.
    """
    sequence = np.random.SeedSequence(root_seed, spawn_key=(_name_key(instance), _name_key(model),
                                                             _name_key(solver), repetition))
    return int(sequence.generate_state(1, dtype=np.uint32)[0])


def run_key(instance_hash: str, model: str, solver: str, repetition: int, seed: int, budget: int,
            time_limit_s: float | None) -> str:
    """The store key of a run: everything that determines its result."""
    text = json.dumps([instance_hash, model, solver, repetition, seed, budget, time_limit_s])
    return hashlib.sha256(text.encode()).hexdigest()[:24]


def find_instance_files(directory: str | Path) -> list[Path]:
    """Every ``*.json`` below ``directory`` (recursively), in a stable order."""
    root = Path(directory)
    if root.is_file():
        return [root]
    if not root.is_dir():
        raise FileNotFoundError(f"{root}: no such directory")
    return sorted(p for p in root.rglob("*.json") if p.is_file())


def unreachable_problem(instance: Instance, model: str, costs: NDArray[np.float64]) -> str | None:
    """A one-line ``FILE: FIELD[index]: problem`` if no complete assignment exists, else None."""
    try:
        check_cost_matrix(costs)
    except InfeasibleError as exc:
        finite = np.isfinite(costs)
        if costs.shape[0] >= costs.shape[1] and (~finite.any(axis=0)).any():
            j = int(np.flatnonzero(~finite.any(axis=0))[0])
            return f"{instance.path}: tasks[{j}]: no UAV can reach this task under model {model!r}"
        if costs.shape[0] < costs.shape[1] and (~finite.any(axis=1)).any():
            i = int(np.flatnonzero(~finite.any(axis=1))[0])
            return f"{instance.path}: uavs[{i}]: this UAV can reach no task under model {model!r}"
        return f"{instance.path}: costs: {exc} under model {model!r}"
    return None


def file_hash(path: str | Path) -> str:
    """Short content hash of an instance file (an edited file is a new instance to the store)."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()[:16]


def plan_runs(files: Iterable[Path], solvers: list[str], runs: int, root_seed: int,
              models: list[str] | None = None, budget: int = DEFAULT_BUDGET,
              time_limit_s: float | None = None, milp_max_pairs: int | None = None) -> Plan:
    """Load instances, build their matrices once per model, and list the runs to do."""
    plan = Plan()
    specs = [resolve_solver(name) for name in solvers]
    for path in files:
        try:
            instance = load_instance(path)
        except InstanceError as exc:
            plan.errors.append(str(exc))
            continue
        if instance.name in plan.instances:
            plan.errors.append(f"{path}: name: instance name {instance.name!r} is already used by "
                               f"{plan.instances[instance.name].path}")
            continue
        plan.instances[instance.name] = instance
        digest = file_hash(path)
        wanted = [m for m in instance.models if models is None or m in models]
        if models is not None and not wanted:
            plan.notes.append(f"{instance.name}: none of its models {list(instance.models)} was requested")
        for model in wanted:
            costs = cost_matrix(instance, model)
            problem = unreachable_problem(instance, model, costs)
            if problem:
                plan.errors.append(problem)
                continue
            plan.matrices[(instance.name, model)] = costs
            pairs = costs.shape[0] * costs.shape[1]
            for spec in specs:
                limit = spec.max_pairs_in_run if milp_max_pairs is None else milp_max_pairs
                if spec.max_pairs_in_run is not None and limit is not None and pairs > limit:
                    plan.skipped.append(dict(instance=instance.name, model=model, solver=spec.name,
                                             kind=spec.kind, repetition=0, status="skipped",
                                             message=f"{costs.shape[0]} x {costs.shape[1]} exceeds the "
                                                     f"{limit}-pair limit for this solver in run"))
                    continue
                for rep in range(runs if spec.kind == "heuristic" and not spec.deterministic else 1):
                    seed = derive_seed(root_seed, instance.name, model, spec.name, rep)
                    plan.specs.append(RunSpec(
                        run_key=run_key(digest, model, spec.name, rep, seed, budget, time_limit_s),
                        instance=instance.name, instance_hash=digest, path=str(path), model=model,
                        solver=spec.name, kind=spec.kind, repetition=rep, seed=seed, budget=budget,
                        time_limit_s=time_limit_s, costs=costs))
    return plan


_WARMED: set[str] = set()


def _warm_up(solver: str) -> None:
    """Solve a 2 x 2 problem once per process and solver, so lazy imports (scipy.optimize, cvxpy,
    OR-Tools) are not charged to the first timed run."""
    if solver in _WARMED:
        return
    _WARMED.add(solver)
    from .api import solve
    try:
        solve(np.array([[1.0, 2.0], [2.0, 1.0]]), solver=solver, seed=0, budget=200)
    except Exception:  # noqa: BLE001 - the real run will record whatever goes wrong
        pass


def execute(spec: RunSpec) -> dict[str, Any]:
    """Run one unit and flatten it to a record; an exception becomes ``status="error"`` data."""
    from .api import solve
    _warm_up(spec.solver)
    base = dict(run_key=spec.run_key, instance=spec.instance, instance_hash=spec.instance_hash,
                path=spec.path, model=spec.model, solver=spec.solver, kind=spec.kind,
                repetition=spec.repetition, seed=spec.seed, budget=spec.budget,
                time_limit_s=spec.time_limit_s)
    start = time.perf_counter()
    try:
        result = solve(spec.costs, solver=spec.solver, seed=spec.seed, budget=spec.budget,
                       time_limit_s=spec.time_limit_s)
        body = dict(cost=float(result.cost), assignment=list(result.assignment), status=result.status,
                    proven=bool(result.proven), nfe=int(result.nfe), nfe_to_best=int(result.nfe_to_best),
                    seconds=float(result.wall_time_s), message=result.message,
                    history=[list(point) for point in result.history])
    except Exception as exc:  # failures are data: the sweep goes on
        body = dict(cost=float("inf"), assignment=[], status="error", proven=False, nfe=0, nfe_to_best=0,
                    seconds=time.perf_counter() - start, message=f"{type(exc).__name__}: {exc}", history=[])
    body["finished_utc"] = datetime.now(timezone.utc).isoformat(timespec="seconds")
    return {**base, **body}


def _local_results(specs: list[RunSpec], workers: int) -> Iterator[dict[str, Any]]:
    if workers <= 1 or len(specs) <= 1:
        yield from map(execute, specs)
        return
    from concurrent.futures import ProcessPoolExecutor, as_completed
    with ProcessPoolExecutor(max_workers=workers) as pool:
        futures = [pool.submit(execute, spec) for spec in specs]
        for future in as_completed(futures):
            yield future.result()


class SchedulerError(RuntimeError):
    """The Dask scheduler cannot be used (not installed, or not reachable)."""


def _dask_results(specs: list[RunSpec], scheduler: str) -> Iterator[dict[str, Any]]:
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise SchedulerError("--scheduler needs dask.distributed: pip install 'allocbench[dask]'") from None
    try:
        client = Client(scheduler, timeout="10s")
    except (OSError, TimeoutError, ValueError) as exc:
        raise SchedulerError(f"--scheduler: cannot connect to {scheduler}: {exc}") from None
    with client:
        futures = client.map(execute, specs, pure=False)
        for future in as_completed(futures):
            yield future.result()


def execute_all(specs: list[RunSpec], store: ResultStore, workers: int = 1, scheduler: str | None = None,
                progress: Callable[[int, int], None] | None = None) -> int:
    """Run every spec not yet in the store; each record is saved the moment it arrives."""
    done = store.finished_keys()
    pending = [spec for spec in specs if spec.run_key not in done]
    results = _dask_results(pending, scheduler) if scheduler else _local_results(pending, workers)
    for count, record in enumerate(results, 1):
        store.add(record)
        if progress:
            progress(count, len(pending))
    return len(pending)


def default_workers() -> int:
    """One worker process per CPU."""
    return max(1, os.cpu_count() or 1)


def stderr_progress(prefix: str = "allocbench") -> Callable[[int, int], None]:
    """A progress callback printing at most every two seconds (and at the end) to stderr."""
    state = {"last": 0.0, "start": time.perf_counter()}

    def report(done: int, total: int) -> None:
        now = time.perf_counter()
        if done == total or now - state["last"] >= 2.0:
            state["last"] = now
            print(f"{prefix}: {done}/{total} runs done ({now - state['start']:.0f} s)", file=sys.stderr, flush=True)
    return report


def default_solvers() -> list[str]:
    """Every registered solver; `run` limits the MILP ones by size."""
    return list(SOLVERS)


@dataclass(frozen=True)
class SweepConfig:
    """A sweep's configuration; the CLI only maps flags onto it."""

    instances: str
    out: str = "reports/latest"
    models: tuple[str, ...] | None = None
    solvers: tuple[str, ...] | None = None
    runs: int = 30
    seed: int = 0
    budget: int = DEFAULT_BUDGET
    time_limit_s: float | None = 30.0
    milp_max_pairs: int | None = None
    workers: int = 0  # 0: one per CPU
    scheduler: str | None = None
    plots: bool = True


@dataclass
class SweepOutcome:
    """What a sweep did: where its report is, how many runs it executed, and what went wrong."""

    report: Path
    executed: int
    total: int
    errors: list[str]
    problems: list[str]


def run_sweep(config: SweepConfig, command: str = "allocbench run",
              progress: Callable[[int, int], None] | None = None) -> SweepOutcome:
    """Plan, execute (resuming from the store), analyse and render one sweep."""
    from .metrics import analyse
    from .report import provenance, write_outputs
    solvers = list(config.solvers) if config.solvers else default_solvers()
    plan = plan_runs(find_instance_files(config.instances), solvers, config.runs, config.seed,
                     models=list(config.models) if config.models else None, budget=config.budget,
                     time_limit_s=config.time_limit_s, milp_max_pairs=config.milp_max_pairs)
    for error in plan.errors:
        print(f"allocbench: error: {error}", file=sys.stderr, flush=True)
    out = Path(config.out)
    with ResultStore(out / "store.sqlite") as store:
        executed = execute_all(plan.specs, store, workers=config.workers or default_workers(),
                               scheduler=config.scheduler, progress=progress)
        records = store.records({spec.run_key for spec in plan.specs})
    tables = analyse(records, plan.skipped, plan.instances, plan.matrices, plan.errors, plan.notes)
    milp_limit = config.milp_max_pairs
    if milp_limit is None:
        limits = [limit for s in solvers if s in SOLVERS and (limit := SOLVERS[s].max_pairs_in_run) is not None]
        milp_limit = min(limits) if limits else None
    cfg = dict(instances=config.instances, models=config.models, solvers=solvers, runs=config.runs,
               seed=config.seed, budget=config.budget, time_limit_s=config.time_limit_s,
               milp_max_pairs=milp_limit, workers=config.workers, scheduler=config.scheduler)
    prov = provenance(cfg)
    report = write_outputs(out, tables, plan.instances, prov, command, plots=config.plots)
    with ResultStore(out / "store.sqlite") as store:  # every sweep over this store leaves its provenance
        store.set_meta(f"sweep {prov['utc']}", prov)
    return SweepOutcome(report=report, executed=executed, total=len(plan.specs), errors=plan.errors,
                        problems=tables.problems)
