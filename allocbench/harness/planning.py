"""Planning a sweep: the runs of instance x model x solver x repetition, their seeds and keys, and
the instance files a folder holds."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import zlib
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from allocbench.core.family import DEFAULT_FAMILY
from allocbench.core.record import RunRecord
from allocbench.families import problem_data, unreachable_problem
from allocbench.harness.identity import code_identity
from allocbench.harness.progress import TimeLeft, stderr_progress  # noqa: F401 - stderr_progress: its home of earlier releases
from allocbench.instances.instance_file import Instance, InstanceError, load_instance
from allocbench.solvers import DEFAULT_BUDGET, resolve_solver

# A planned run is its record before the outcome: the plan's fields filled in, the outcome's at their
# defaults (status "error" until a worker fills it). Its matrix travels separately, once per worker,
# keyed by ``matrix_hash``. One schema (allocbench.core.record), not a second list of the same fields.
RunSpec = RunRecord


@dataclass
class Plan:
    """What a sweep will do: runs to execute, rows recorded without running, and input errors."""

    specs: list[RunSpec] = field(default_factory=list)
    skipped: list[dict[str, Any]] = field(default_factory=list)
    errors: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    instances: dict[str, Instance] = field(default_factory=dict)
    matrices: dict[tuple[str, str], NDArray[np.float64]] = field(default_factory=dict)
    by_hash: dict[str, Any] = field(default_factory=dict)  # what a worker solves: a matrix, or ProblemData
    data: dict[tuple[str, str], Any] = field(default_factory=dict)  # (instance, model) -> ProblemData
    files: int = 0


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


def run_key(instance_hash: str, matrix_hash: str, model: str, solver: str, repetition: int, seed: int,
            budget: int, time_limit_s: float | None, params: dict[str, Any] | None = None) -> str:
    """The store key of a run: the data and settings that determine its result. The code that makes
    it is stored beside the key (``code_id``) and must match too before a stored run is reused."""
    text = json.dumps([instance_hash, matrix_hash, model, solver, repetition, seed, budget, time_limit_s,
                       params or {}], sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:24]


def data_hash(data: Any) -> str:
    """Content hash of what a run solves: the matrix alone for the default family, lap (as before
    families), else the family and every array."""
    if data.family == DEFAULT_FAMILY:
        return matrix_hash(data.costs)
    parts = [data.family, matrix_hash(data.costs)]
    parts += [matrix_hash(np.atleast_2d(a)) for a in (data.weights, data.capacities) if a is not None]
    if data.extra is not None:  # a family's own frozen data: every field, arrays by content
        parts += [matrix_hash(np.atleast_2d(value)) if isinstance(value, np.ndarray) else f"{f.name}={value!r}"
                  for f in dataclasses.fields(data.extra) for value in [getattr(data.extra, f.name)]]
    return hashlib.sha256("/".join(parts).encode()).hexdigest()[:16]


def matrix_hash(costs: NDArray[np.float64]) -> str:
    """Content hash of a cost matrix (shape and every bit of every entry)."""
    data = np.ascontiguousarray(costs, dtype=np.float64)
    return hashlib.sha256(repr(data.shape).encode() + data.tobytes()).hexdigest()[:16]


OUTPUT_MARKER = b'"allocbench_output"'


def is_output_file(path: Path) -> bool:
    """allocbench's own JSON outputs (provenance, baselines) carry a marker in their first bytes."""
    try:
        with path.open("rb") as handle:
            return OUTPUT_MARKER in handle.read(256)
    except OSError:
        return False


def find_instance_files(directory: str | Path) -> list[Path]:
    """Every ``*.json`` instance below ``directory`` (recursively), in a stable order.

    Output folders below it (those holding a ``store.sqlite``) and allocbench's own JSON outputs are
    passed over, so ``--out`` inside ``--instances`` never feeds a report back in as an instance.
    """
    root = Path(directory)
    if root.is_file():
        return [root]
    if not root.is_dir():
        raise FileNotFoundError(f"{root}: no such directory")
    outputs = {p.parent for p in root.rglob("store.sqlite") if p.parent != root}
    return sorted(p for p in root.rglob("*.json") if p.is_file() and not is_output_file(p)
                  and not any(parent in outputs for parent in p.parents))


def file_hash(path: str | Path) -> str:
    """Short content hash of an instance file (an edited file is a new instance to the store)."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()[:16]


def plan_runs(files: Iterable[Path], solvers: list[str], runs: int, root_seed: int,
              models: list[str] | None = None, budget: int = DEFAULT_BUDGET,
              time_limit_s: float | None = None, milp_max_pairs: int | None = None,
              clearance: float | None = None,
              extra_runs: Sequence[tuple[Sequence[str], Callable[[Instance], bool]]] = (),
              constrained_solvers: Iterable[str] = (),
              engines: Mapping[str, Sequence[str]] | None = None, engines_left_out: Sequence[str] = ()) -> Plan:
    """Load instances, build their matrices once per model, and list the runs to do.

    ``extra_runs`` are (solvers, covers) pairs: those solvers run only on the instances ``covers``
    accepts (a study's own runs, such as the paper's open readings on its instances);
    ``constrained_solvers`` only on problems with capacities (a constraint handling has no
    meaning elsewhere); ``engines`` maps a family to the only exact solvers planned on its problems
    (a suite's choice: a family it does not name gets every exact solver that solves it), and no exact
    solver is planned on the instances named in ``engines_left_out``.
    """
    plan = Plan()
    specs = [resolve_solver(name) for name in solvers]
    extras = [([resolve_solver(name) for name in names], covers) for names, covers in extra_runs]
    constrained = [resolve_solver(name) for name in constrained_solvers]
    identities = {spec.name: code_identity(spec)
                  for spec in specs + [s for group, _ in extras for s in group] + constrained}
    for path in files:
        plan.files += 1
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
            try:
                data = problem_data(instance, model, clearance=clearance)
            except ValueError as exc:  # e.g. a point within the clearance of a zone
                plan.errors.append(str(exc))
                continue
            costs = data.costs
            problem = unreachable_problem(instance, model, costs)
            if problem:
                plan.errors.append(problem)
                continue
            costs.setflags(write=False)
            plan.matrices[(instance.name, model)] = costs
            plan.data[(instance.name, model)] = data
            key = data_hash(data)
            plan.by_hash[key] = data
            pairs = costs.shape[0] * costs.shape[1]
            chosen = (specs + [spec for group, covers in extras if covers(instance) for spec in group]
                      + (constrained if data.capacities is not None else []))
            allowed = None if engines is None else engines.get(data.family)
            if instance.name in engines_left_out:
                allowed = ()
            for spec in chosen:
                if allowed is not None and spec.kind == "exact" and spec.name not in allowed:
                    continue  # the suite leaves this engine to another command (the report says which)
                # a skipped pair still has the seed and budget its first run would have had, and spent
                # nothing: its integer columns are filled, so results.csv reads back as integers
                unrun = dict(seed=derive_seed(root_seed, instance.name, model, spec.name, 0),
                             budget=spec.budget or budget, nfe=0, nfe_to_best=0)
                if not spec.supports(data.family):
                    plan.skipped.append(dict(instance=instance.name, model=model, solver=spec.name, kind=spec.kind,
                                             repetition=0, status="skipped", problem=data.family, **unrun,
                                             message=f"{spec.name} does not solve problem {data.family} (it solves: "
                                                     f"{', '.join(spec.families)})"))
                    continue
                limit = spec.max_pairs_in_run if milp_max_pairs is None else milp_max_pairs
                if spec.max_pairs_in_run is not None and limit is not None and pairs > limit:
                    plan.skipped.append(dict(instance=instance.name, model=model, solver=spec.name,
                                             kind=spec.kind, repetition=0, status="skipped", problem=data.family,
                                             **unrun,
                                             message=f"{costs.shape[0]} x {costs.shape[1]} exceeds the "
                                                     f"{limit}-pair limit for this solver in run"))
                    continue
                own_budget = spec.budget or budget
                for rep in range(runs if spec.kind == "heuristic" and not spec.deterministic else 1):
                    seed = derive_seed(root_seed, instance.name, model, spec.name, rep)
                    plan.specs.append(RunSpec(
                        run_key=run_key(digest, key, model, spec.name, rep, seed, own_budget, time_limit_s,
                                        spec.params),
                        instance=instance.name, instance_hash=digest, matrix_hash=key, path=str(path), model=model,
                        solver=spec.name, kind=spec.kind, repetition=rep, seed=seed, budget=own_budget,
                        time_limit_s=time_limit_s, code_id=identities[spec.name], params=dict(spec.params),
                        problem=data.family))
    return plan


def _n_tasks(data: Any) -> int:
    """Tasks of what a worker solves: a cost matrix (lap) or ProblemData."""
    return int(np.shape(getattr(data, "costs", data))[1])
