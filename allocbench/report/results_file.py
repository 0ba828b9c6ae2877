"""Read the results.csv of an output folder back, refusing a damaged or foreign file in one line."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from allocbench.core.failures import first_line

NUMERIC = ("cost", "optimum", "gap", "seconds", "nfe", "nfe_to_best", "repetition", "seed", "budget")
FLAGS = ("success", "proven")


class ResultsFileError(ValueError):
    """results.csv cannot be read as allocbench wrote it (empty, not CSV, not UTF-8, columns missing)."""


def read_results_csv(path: Path, required: set[str]) -> pd.DataFrame:
    """results.csv with ``required`` columns checked: numbers as numbers, flags as booleans."""
    try:
        frame = pd.read_csv(path)
    except pd.errors.EmptyDataError:
        raise ResultsFileError(f"{path}: is empty (not a results.csv written by allocbench run)") from None
    except UnicodeDecodeError:
        raise ResultsFileError(f"{path}: is not UTF-8 text (not a results.csv written by allocbench run)") from None
    except (pd.errors.ParserError, ValueError, OSError, RecursionError) as exc:
        raise ResultsFileError(f"{path}: cannot be read as CSV ({first_line(exc)})") from None
    missing = required - set(frame.columns)
    if missing:
        raise ResultsFileError(f"{path}: lacks the columns {', '.join(sorted(missing))} (not a results.csv "
                               "written by allocbench run)")
    for column in required:
        if column in NUMERIC:
            try:
                frame[column] = pd.to_numeric(frame[column], errors="raise").astype(float)
            except (ValueError, TypeError):
                raise ResultsFileError(f"{path}: column {column} holds a value that is not a number") from None
        elif column in FLAGS:
            # True == 1 and False == 0 as keys: the booleans also read the integers 1 and 0
            values = frame[column].map(lambda v: {"True": True, "False": False, True: True, False: False}.get(v, None)
                                       if not pd.isna(v) else False)
            if values.isna().any():
                raise ResultsFileError(f"{path}: column {column} holds a value that is not True or False")
            frame[column] = values.astype(bool)
        else:
            frame[column] = frame[column].astype(str)
    return frame
