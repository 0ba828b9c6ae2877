"""mkdocs hooks: the reference pages' generated parts, written from the code at every build, never by hand.

``<!-- cli-reference -->`` becomes the help of every verb of the argparse tree, and each
``<!-- columns:NAME -->`` ... ``<!-- /columns:NAME -->`` block the table of that file's columns
(:mod:`allocbench.analysis.columns`)."""

from __future__ import annotations

import argparse
from typing import Any


def cli_reference() -> str:
    """Markdown of ``allocbench --help`` and of each verb's ``--help``, in the parser's order."""
    from allocbench.cli_parser import build_parser
    parser = build_parser(describe_solvers=True)
    parts = ["```text", parser.format_help().rstrip(), "```", ""]
    verbs = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))  # noqa: SLF001
    for name, sub in verbs.choices.items():
        parts += [f"### allocbench {name}", "", "```text", sub.format_help().rstrip(), "```", ""]
    return "\n".join(parts)


def on_page_markdown(markdown: str, page: Any, config: Any, files: Any) -> str:
    """Fill the generated parts of a page."""
    if "<!-- cli-reference -->" in markdown:
        import os
        os.environ.setdefault("COLUMNS", "100")  # argparse wraps its help at the terminal's width
        markdown = markdown.replace("<!-- cli-reference -->", cli_reference())
    if "<!-- columns:" in markdown:
        from allocbench.analysis.columns import readme_with_columns
        markdown = readme_with_columns(markdown)
    return markdown
