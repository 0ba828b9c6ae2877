"""What the analysis layer adds to the main job: one fresh sweep of `instances/` (the README's main
command, into a temporary folder), its wall time split into planning, execution, analysis and
rendering (figures included), timed in the same process, and then the analysis and rendering again
on the finished store, where every run is kept.

    python benchmarks/bench_analysis.py [--runs 30]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from allocbench.harness.sweep import SweepConfig, run_sweep  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=30)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        config = SweepConfig(instances=str(ROOT / "instances"), out=str(Path(tmp) / "out"), runs=args.runs)
        first = run_sweep(config)
        again = run_sweep(config)
    sweep = first.phase_s["plan"] + first.phase_s["execute"]
    analysis = first.phase_s["analyse"] + first.phase_s["render"]
    print(f"runs: {first.total} ({first.executed} executed)")
    for name, seconds in first.phase_s.items():
        print(f"  {name:8s} {seconds:8.2f} s")
    print(f"analysis + report (figures included) / plan + execute: {analysis / sweep:.3f}")
    print(f"again on the finished store ({again.kept} runs kept): analyse {again.phase_s['analyse']:.2f} s, "
          f"render {again.phase_s['render']:.2f} s")


if __name__ == "__main__":
    main()
