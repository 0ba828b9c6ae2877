"""One line for an exception, as failed runs, figures and refused files report it."""

from __future__ import annotations

import traceback


def first_line(exc: BaseException) -> str:
    """'ValueError: the first line of its message', or the exception's type alone."""
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0]}" if text else type(exc).__name__


def describe_failure(exc: BaseException) -> str:
    """'ZeroDivisionError: division by zero (at mysolver.py:12, in solve)': the exception and the
    line that raised it, for a failed run's message."""
    frames = traceback.extract_tb(exc.__traceback__) if exc.__traceback__ else []
    where = f" (at {frames[-1].filename}:{frames[-1].lineno}, in {frames[-1].name})" if frames else ""
    return first_line(exc) + where
