"""Solver parameters: ``NAME[key=value,...]`` labels, parsed and checked against what a solver declares.

A registered solver declares its parameters with their defaults (and, for text parameters, the
allowed choices); a value must have the default's type. ``budget`` is reserved: it overrides the
sweep's evaluation budget for that solver alone. A user callable declares nothing, so its
parameters are passed through as given (``problem.params``).
"""

from __future__ import annotations

import json
import math
import re
from typing import Any

RESERVED = ("budget",)
_LABEL = re.compile(r"^(?P<name>[^\[\]]+?)(?:\[(?P<params>.*)\])?$", re.S)


def split_label(label: str) -> tuple[str, dict[str, Any]]:
    """``"paper-de[tie_break=random,F=0.7]"`` -> ``("paper-de", {"tie_break": "random", "F": 0.7})``.

    Values are read as JSON where they parse (numbers, true/false, quoted strings), else as text.
    """
    match = _LABEL.match(label.strip())
    if not match:
        raise ValueError(f"solver {label!r}: expected NAME or NAME[key=value,...]")
    name, body = match.group("name").strip(), match.group("params")
    params: dict[str, Any] = {}
    if body is None or not body.strip():
        return name, params
    for item in body.split(","):
        key, sep, text = item.partition("=")
        key, text = key.strip(), text.strip()
        if not sep or not key:
            raise ValueError(f"solver {label!r}: parameter {item.strip()!r} is not key=value")
        if key in params:
            raise ValueError(f"solver {label!r}: parameter {key!r} given twice")
        try:
            params[key] = json.loads(text)
        except ValueError:
            params[key] = text
    return name, params


def label(name: str, params: dict[str, Any]) -> str:
    """The canonical label of a configured solver (keys sorted; no brackets without parameters)."""
    if not params:
        return name
    return f"{name}[{','.join(f'{k}={_text(v)}' for k, v in sorted(params.items()))}]"


def _text(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    return str(value)


def check_params(solver: str, declared: dict[str, Any], choices: dict[str, tuple[Any, ...]],
                 given: dict[str, Any]) -> dict[str, Any]:
    """The given parameters, checked by name, type and choice; the defaults are not filled in."""
    from allocbench.solvers.base import did_you_mean
    out: dict[str, Any] = {}
    for key, value in given.items():
        if key == "budget":
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"solver {solver}: parameter budget must be a whole number >= 1, got {value!r}")
            out[key] = value
            continue
        if key not in declared:
            known = ", ".join(list(declared) + list(RESERVED))
            raise ValueError(f"solver {solver}: unknown parameter {key!r}{did_you_mean(key, declared)} "
                             f"(parameters: {known})")
        out[key] = _checked(solver, key, declared[key], choices.get(key), value)
    return out


def _checked(solver: str, key: str, default: Any, allowed: tuple[Any, ...] | None, value: Any) -> Any:
    where = f"solver {solver}: parameter {key}"
    if allowed is not None:
        for option in allowed:
            if value == option and type(value) is type(option) or (isinstance(option, type) and _is(value, option)):
                return value
        shown = ", ".join(o.__name__ if isinstance(o, type) else repr(o) for o in allowed)
        raise ValueError(f"{where} must be one of {shown}, got {value!r}")
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise ValueError(f"{where} must be true or false, got {value!r}")
        return value
    if isinstance(default, int):
        if isinstance(value, bool) or not isinstance(value, int):
            raise ValueError(f"{where} must be a whole number, got {value!r}")
        return value
    if isinstance(default, float):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ValueError(f"{where} must be a finite number, got {value!r}")
        return float(value)
    if isinstance(default, str) and not isinstance(value, str):
        raise ValueError(f"{where} must be text, got {value!r}")
    return value


def _is(value: Any, kind: type) -> bool:
    return isinstance(value, kind) and not (kind is int and isinstance(value, bool))
