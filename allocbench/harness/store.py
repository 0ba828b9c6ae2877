"""The result store: one SQLite row per finished run, keyed by what determines it and tagged with the
code that made it, so an interrupted sweep resumes without loss and a changed solver is never reused."""

from __future__ import annotations

import json
import math
import sqlite3
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from allocbench.core.family import DEFAULT_FAMILY
from allocbench.core.record import JSON_FIELDS, NUMBER_FIELDS, RUN_FIELDS

COLUMNS = (*RUN_FIELDS, "digest")  # the run record's fields, then the row's checksum
_JSON = JSON_FIELDS
_NUMBERS = NUMBER_FIELDS

_SCHEMA = f"""
CREATE TABLE IF NOT EXISTS runs (
    {', '.join(c + (' TEXT PRIMARY KEY' if c == 'run_key' else '') for c in COLUMNS)}
);
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT);
"""


class StoreError(RuntimeError):
    """The store file cannot be used (damaged, or not an allocbench store)."""


LOCK_WAIT_S = 60.0  # another process holding the store's write lock is waited for this long


def _text(value: str) -> str:
    """Text SQLite can store: a name from a file that is not UTF-8 (a lone surrogate) is escaped."""
    return value.encode("utf-8", "surrogateescape").decode("utf-8", "backslashreplace")


def _digest(values: list[Any]) -> str:
    """A checksum of a row as stored: a flipped byte or a hand edit of any column is detected."""
    import hashlib
    return hashlib.sha256(json.dumps(values, default=str).encode("utf-8")).hexdigest()[:24]


def _number(value: float | None) -> Any:
    """SQLite has no NaN or inf: keep them as text so they round-trip."""
    if value is None:
        return None
    value = float(value)
    return value if math.isfinite(value) else repr(value)


class ResultStore:
    """Store of run records keyed by ``run_key`` (see :func:`harness.run_key`).

    WAL journal with ``synchronous=NORMAL``: each run is its own committed transaction, which
    survives kill -9 of the process (it is in the OS's hands once committed) without an fsync per run.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.notes: list[str] = []
        self.path.parent.mkdir(parents=True, exist_ok=True)
        try:
            self._db = sqlite3.connect(self.path, timeout=LOCK_WAIT_S)
            self._db.execute("PRAGMA journal_mode=WAL")
            self._db.execute("PRAGMA synchronous=NORMAL")
            self._migrate()
            self._db.executescript(_SCHEMA)
            self._db.execute("SELECT count(*) FROM runs").fetchone()
        except sqlite3.DatabaseError as exc:
            raise self.damaged(exc) from None

    def damaged(self, exc: Exception) -> StoreError:
        if isinstance(exc, sqlite3.OperationalError) and "full" in str(exc):
            return StoreError(f"{self.path}: the disk holding the result store is full ({exc}); every run stored so "
                              "far is kept: free some space and run the same command to go on")
        if isinstance(exc, sqlite3.OperationalError) and "locked" in str(exc):
            return StoreError(f"{self.path}: another process has held the result store's lock for over "
                              f"{LOCK_WAIT_S:.0f} s; the finished runs are kept: run the same command again when "
                              "it has let go")
        return StoreError(f"{self.path}: the result store is damaged or not an allocbench store ({exc}); "
                          "move it away to start afresh, or rerun with --fresh to set it aside")

    def _migrate(self) -> None:
        """A store written before runs carried their code identity is set aside whole, never reused."""
        columns = [row[1] for row in self._db.execute("PRAGMA table_info(runs)")]
        if columns and "code_id" not in columns:
            stamp = datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%S")
            count = self._db.execute("SELECT count(*) FROM runs").fetchone()[0]
            self._db.execute(f"ALTER TABLE runs RENAME TO runs_without_code_identity_{stamp}")
            self._db.commit()
            self.notes.append(f"set aside {count} stored runs written by an allocbench that did not record "
                              "the code that made them")
            return
        for column in COLUMNS:  # columns added since the store was written start empty
            if columns and column not in columns:
                self._db.execute(f"ALTER TABLE runs ADD COLUMN {column}")
        self._db.commit()

    def close(self) -> None:
        self._db.close()

    def __enter__(self) -> ResultStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def index(self) -> dict[str, tuple[str, str]]:
        """run_key -> (code_id, status) of every stored run."""
        try:
            # a row cut short (a truncated file) is not a run: it is not reported, so the harness runs it again
            whole = ("run_key IS NOT NULL AND code_id IS NOT NULL AND status IS NOT NULL AND solver IS NOT NULL "
                     "AND instance IS NOT NULL")
            return {key: (code, status) for key, code, status in
                    self._db.execute(f"SELECT run_key, code_id, status FROM runs WHERE {whole}")}
        except sqlite3.DatabaseError as exc:
            raise self.damaged(exc) from None

    def add(self, record: dict[str, Any]) -> None:
        """Insert (or replace) one finished run and commit at once."""
        values = [json.dumps(record.get(c)) if c in _JSON else
                  _number(record.get(c)) if c in _NUMBERS else record.get(c) for c in COLUMNS[:-1]]
        values = [_text(v) if isinstance(v, str) else int(v) if isinstance(v, bool) else v for v in values]
        values.append(_digest(values))
        try:
            self._db.execute(f"INSERT OR REPLACE INTO runs VALUES ({', '.join('?' for _ in COLUMNS)})", values)
            self._db.commit()
        except sqlite3.DatabaseError as exc:
            raise self.damaged(exc) from None

    def records(self, wanted: dict[str, str] | None = None) -> list[dict[str, Any]]:
        """Stored runs (those whose key is in ``wanted`` with the code identity it maps to), decoded."""
        out = []
        altered = cut = 0
        cut_keys: list[Any] = []
        try:
            cursor = self._db.execute(f"SELECT {', '.join(COLUMNS)} FROM runs ORDER BY rowid")
            for row in cursor:
                if row[-1] is not None and row[-1] != _digest(list(row[:-1])):
                    altered += 1  # not trusted, not returned: the harness runs it again
                    continue
                record = dict(zip(COLUMNS, row))
                if any(record[key] is None for key in ("run_key", "code_id", "status", "solver", "instance")):
                    cut += 1  # a row cut short (a truncated file): not a run, run again
                    cut_keys.append(record["run_key"])
                    continue
                if wanted is not None and wanted.get(record["run_key"]) != record["code_id"]:
                    continue
                for column in _JSON:
                    record[column] = json.loads(record[column]) if record[column] is not None else None
                for column in _NUMBERS:
                    if record[column] is not None:
                        record[column] = float(record[column])
                record["proven"] = bool(record["proven"])
                record["read_costs"] = bool(record["read_costs"])
                record["problem"] = record["problem"] or DEFAULT_FAMILY
                out.append(record)
        except sqlite3.DatabaseError as exc:
            raise self.damaged(exc) from None
        except (ValueError, TypeError) as exc:
            raise StoreError(f"{self.path}: a stored run cannot be read ({exc}); the store was edited or "
                             "damaged: move it away, or rerun with --fresh") from None
        if altered:
            self.notes.append(f"{altered} stored runs failed their checksum (the store was edited or damaged) and "
                              "were not used")
        if cut_keys:  # removed, so that the run made again is the only row under its key
            try:
                for key in cut_keys:
                    if key is None:
                        self._db.execute("DELETE FROM runs WHERE run_key IS NULL")
                    else:
                        self._db.execute("DELETE FROM runs WHERE run_key = ? AND (code_id IS NULL OR status IS NULL "
                                         "OR solver IS NULL OR instance IS NULL)", (key,))
                self._db.commit()
            except sqlite3.DatabaseError:
                pass  # a store too damaged to edit: the rows stay unused
        if cut:
            self.notes.append(f"{cut} stored rows are incomplete (the store file was cut short or damaged) and were "
                              "not used")
        return out

    def count(self) -> int:
        try:
            return int(self._db.execute("SELECT count(*) FROM runs").fetchone()[0])
        except sqlite3.DatabaseError as exc:
            raise self.damaged(exc) from None

    def meta(self, key: str) -> Any:
        """The JSON value kept under ``key`` by :meth:`set_meta`, or None."""
        try:
            row = self._db.execute("SELECT value FROM meta WHERE key = ?", (key,)).fetchone()
        except sqlite3.DatabaseError as exc:
            raise self.damaged(exc) from None
        return None if row is None else json.loads(row[0])

    def history(self) -> dict[tuple[str, str], list[float]]:
        """(solver, matrix_hash) -> the seconds of its finished runs (computing and certificate), for
        the time left of a sweep before any run of it has finished."""
        out: dict[tuple[str, str], list[float]] = {}
        try:
            rows = self._db.execute("SELECT solver, matrix_hash, seconds, certificate_s, status FROM runs")
            for solver, matrix, seconds, certificate, status in rows:
                try:
                    value = float(seconds or 0.0) + float(certificate or 0.0)
                except (TypeError, ValueError):
                    continue
                if status != "skipped" and math.isfinite(value):
                    out.setdefault((str(solver), str(matrix)), []).append(value)
        except sqlite3.DatabaseError as exc:
            raise self.damaged(exc) from None
        return out

    def set_meta(self, key: str, value: Any) -> None:
        try:
            self._db.execute("INSERT OR REPLACE INTO meta VALUES (?, ?)", (key, json.dumps(value)))
            self._db.commit()
        except sqlite3.DatabaseError as exc:
            raise self.damaged(exc) from None
