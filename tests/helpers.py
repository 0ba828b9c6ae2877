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
