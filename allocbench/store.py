"""The result store: one SQLite row per finished run, so an interrupted sweep resumes without loss."""

from __future__ import annotations

import json
import sqlite3
from pathlib import Path
from typing import Any

COLUMNS = ("run_key", "instance", "instance_hash", "path", "model", "solver", "kind", "repetition", "seed",
           "budget", "time_limit_s", "cost", "assignment", "status", "proven", "nfe", "nfe_to_best",
           "seconds", "message", "history", "finished_utc")

_SCHEMA = f"""
CREATE TABLE IF NOT EXISTS runs (
    {', '.join(c + (' TEXT PRIMARY KEY' if c == 'run_key' else '') for c in COLUMNS)}
);
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT);
"""


class ResultStore:
    """Append-only store of run records keyed by ``run_key`` (see :func:`harness.run_key`)."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._db = sqlite3.connect(self.path)
        self._db.executescript(_SCHEMA)

    def close(self) -> None:
        self._db.close()

    def __enter__(self) -> ResultStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def finished_keys(self) -> set[str]:
        return {row[0] for row in self._db.execute("SELECT run_key FROM runs")}

    def add(self, record: dict[str, Any]) -> None:
        """Insert one finished run and commit at once (a crash loses at most the run in flight)."""
        values = [json.dumps(record[c]) if c in ("assignment", "history") else record[c] for c in COLUMNS]
        self._db.execute(f"INSERT OR REPLACE INTO runs VALUES ({', '.join('?' for _ in COLUMNS)})", values)
        self._db.commit()

    def records(self, keys: set[str] | None = None) -> list[dict[str, Any]]:
        """All stored runs (or those whose key is in ``keys``), with JSON fields decoded."""
        cursor = self._db.execute(f"SELECT {', '.join(COLUMNS)} FROM runs ORDER BY rowid")
        out = []
        for row in cursor:
            record = dict(zip(COLUMNS, row))
            if keys is not None and record["run_key"] not in keys:
                continue
            record["assignment"] = json.loads(record["assignment"])
            record["history"] = json.loads(record["history"])
            record["proven"] = bool(record["proven"])
            out.append(record)
        return out

    def set_meta(self, key: str, value: Any) -> None:
        self._db.execute("INSERT OR REPLACE INTO meta VALUES (?, ?)", (key, json.dumps(value)))
        self._db.commit()
