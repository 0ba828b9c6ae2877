"""Switches for the numba kernels: the compiled function of a kernel module, or None where numba
cannot be imported or the compiled paths were switched off in this process (a kernel that could
not be compiled); the caller then runs its numpy path, which makes the same runs bit for bit.
Compiling the kernels before a run's clock starts is :mod:`allocbench.solvers.warmup`'s work."""

from __future__ import annotations

import importlib
from typing import Any

_OFF: list[str] = []  # why the compiled paths are switched off in this process (empty: on)


def kernel(module: str, name: str) -> Any:
    """The compiled function ``name`` of ``module``, or None where numba cannot be imported or
    the compiled paths are switched off (the caller then runs its numpy path)."""
    if _OFF:
        return None
    try:
        return getattr(importlib.import_module(module), name)
    except ImportError:
        return None


def switched_off() -> str:
    """Why the compiled paths are off in this process ('' when they are on)."""
    return _OFF[0] if _OFF else ""


def switch_off(why: str) -> None:
    """Run the numpy paths from now on in this process (a kernel could not be compiled)."""
    if not _OFF:
        _OFF.append(why)
