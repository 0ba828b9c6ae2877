"""Markdown and CSV text helpers shared by every rendered page: inert text, safe CSV cells, file
stems, number formats and tables."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pandas as pd

_FORMULA_START = ("=", "+", "-", "@", "\t", "\r")


# text allocbench renders from numbers itself, never from a file: "- 2 0" (UAV 1 idle) stays as it is
_RENDERED_BY_US = ("assignment",)


def safe_cell(text: Any) -> Any:
    """Text from a file must not run as a spreadsheet formula: prefix such cells with an apostrophe."""
    if isinstance(text, str) and text.startswith(_FORMULA_START):
        return "'" + text
    return text


def csv_safe(frame: pd.DataFrame) -> pd.DataFrame:
    """A copy of ``frame`` whose text cells cannot start a formula in a spreadsheet: every column
    that holds text (object, or pandas' ``str`` dtype since pandas 3), not a fixed list."""
    out = frame.copy()
    for column in out.columns:
        series = out[column]
        if column in _RENDERED_BY_US:
            continue
        if series.dtype == object or pd.api.types.is_string_dtype(series.dtype):
            out[column] = series.map(safe_cell).astype(object)
    return out


def md_text(text: Any) -> str:
    """Text from a file, made inert in Markdown: no HTML, no table breaks, no code spans, no links
    (``[x](javascript:...)`` in a name is text: the bracket that would close the link is escaped)."""
    import re
    text = (str(text).replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;").replace("|", "\\|")
            .replace("`", "'").replace("\n", " ").replace("\r", " "))
    # a "]" that would close a link's text ("](url)", "][ref]", "[ref]: url") is escaped; "[0, 11]" stays
    return re.sub(r"\](?=[(\[:])", r"\\]", text)


def file_stem(name: str) -> str:
    """A file-name-safe stem for an instance name: a short slug plus a hash of the whole name."""
    import hashlib
    import re
    slug = re.sub(r"[^A-Za-z0-9._-]+", "-", name.encode("utf-8", "replace").decode("ascii", "ignore"))
    slug = slug.strip("-.")[:48] or "instance"
    return f"{slug}-{hashlib.sha256(name.encode('utf-8', 'surrogatepass')).hexdigest()[:8]}"


def fmt(value: Any, spec: str) -> str:
    """One cell: '-' for none, 'yes'/'no', 'inf', '%' (3 decimals) or '%1' (1 decimal) as percent, else ``spec``."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    if isinstance(value, (bool, np.bool_)):
        return "yes" if value else "no"
    if isinstance(value, float) and math.isinf(value):
        return "inf"
    if spec in ("%", "%1"):
        text = f"{100 * value:.{3 if spec == '%' else 1}f}%"
        return text[1:] if text.startswith("-") and not text.strip("-0.%") else text  # "-0.000%" is 0
    if isinstance(value, str):
        return md_text(value)
    return format(value, spec) if spec else str(value)


def markdown_table(frame: pd.DataFrame, columns: dict[str, tuple[str, str]]) -> str:
    """``columns`` maps a frame column to (header, format spec); '%' renders a fraction as percent."""
    if frame.empty:
        return "_(none)_\n"
    head = "| " + " | ".join(h for h, _ in columns.values()) + " |"
    rule = "|" + "|".join("---" for _ in columns) + "|"
    body = ["| " + " | ".join(fmt(row[c], spec) for c, (_, spec) in columns.items()) + " |"
            for _, row in frame.iterrows()]
    return "\n".join([head, rule, *body]) + "\n"


def success_cell(row: Any) -> str:
    """A summary row's success rate with its Wilson interval, as a table cell."""
    if not isinstance(row["success_rate"], (int, float)) or not math.isfinite(row["success_rate"]):
        return "- (no proven optimum)"
    return f"{100 * row['success_rate']:.1f}% [{100 * row['success_ci_low']:.0f}, {100 * row['success_ci_high']:.0f}]"


def interval_cell(value: Any, low: Any, high: Any, spec: str) -> str:
    """A value with its bootstrap interval, or the value alone when there is none."""
    text = fmt(value, spec)
    if low is None or (isinstance(low, float) and math.isnan(low)):
        return text
    return f"{text} [{fmt(low, spec)}, {fmt(high, spec)}]"


def table_section(frame: pd.DataFrame, title: str, intro: str, columns: dict[str, tuple[str, str]],
                  level: int = 2) -> list[str]:
    """A section that opens with one table: its heading (``level`` #'s), its intro and the table;
    nothing when the table is empty."""
    if frame.empty:
        return []
    return [f"{'#' * level} {title}", "", intro, "", markdown_table(frame, columns)]
