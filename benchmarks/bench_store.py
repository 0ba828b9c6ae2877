"""Store writes per run: the shipped store (WAL, synchronous=NORMAL, one commit per run: kill -9
loses nothing but the runs in flight) against the old setting (rollback journal, synchronous=FULL:
an fsync per run), side by side on the same records in one process.

    python benchmarks/bench_store.py [--runs 2000]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from allocbench.harness.store import ResultStore  # noqa: E402


def record(k: int) -> dict:
    history = [[1 + 37 * i, 5000.0 - i, 0.001 * i] for i in range(30)]
    return dict(run_key=f"key-{k}", instance="uniform-u30-t30-z3-s4-000", instance_hash="h" * 64,
                matrix_hash="m" * 64, path="instances/random/x.json", model="exact", solver="paper-de",
                kind="heuristic", repetition=k, seed=k, budget=20000, time_limit_s=30.0, cost=5000.0 - k % 7,
                assignment=list(range(30)), status="ok", proven=False, nfe=20000, nfe_to_best=12345,
                seconds=0.05, message="", history=history, finished_utc="2026-12-15T00:00:00Z",
                code_id="c" * 16, params={}, version="0.2.0", commit_id="abc", dirty=False, read_costs=False,
                certificate_s=None)


def per_run_ms(runs: int, old_setting: bool) -> float:
    with tempfile.TemporaryDirectory() as tmp:
        with ResultStore(Path(tmp) / "store.sqlite") as store:
            if old_setting:
                store._db.execute("PRAGMA journal_mode=DELETE")
                store._db.execute("PRAGMA synchronous=FULL")
            records = [record(k) for k in range(runs)]
            start = time.perf_counter()
            for r in records:
                store.add(r)
            return 1000 * (time.perf_counter() - start) / runs


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=2000)
    args = parser.parse_args()
    old = min(per_run_ms(args.runs // 4, True) for _ in range(3))
    new = min(per_run_ms(args.runs, False) for _ in range(3))
    print(f"rollback journal + synchronous=FULL (fsync per run): {old:.3f} ms/run")
    print(f"WAL + synchronous=NORMAL, one commit per run (shipped): {new:.3f} ms/run  ratio {new / old:.3f}")


if __name__ == "__main__":
    main()
