"""report.html beside report.md: one self-contained page to read in a browser (Markdown stays the archival
format). A sidebar holds the table of contents, tables sort by a click on their header, long sections are
collapsed, and the figures are the report's own local files: nothing is fetched from the network."""

from __future__ import annotations

import html
import re
from pathlib import Path

COLLAPSE_FROM_CHARS = 40_000  # a section whose HTML is longer starts collapsed (the appendix's tables)

_STYLE = """
body { margin: 0; font: 15px/1.5 system-ui, sans-serif; color: #1b1b1b; }
nav { position: fixed; top: 0; left: 0; bottom: 0; width: 18rem; overflow-y: auto; padding: 1rem;
      background: #f4f5f7; border-right: 1px solid #d8dbe0; box-sizing: border-box; font-size: 13px; }
nav ul { padding-left: 1rem; margin: 0.2rem 0; } nav > div > ul { padding-left: 0; } nav li { list-style: none; }
nav a { color: #1f4e99; text-decoration: none; } nav a:hover { text-decoration: underline; }
main { margin-left: 18rem; padding: 1rem 2rem 4rem; max-width: 80rem; }
table { border-collapse: collapse; margin: 0.8rem 0; font-size: 13px; display: block; overflow-x: auto; }
th, td { border: 1px solid #d8dbe0; padding: 0.2rem 0.5rem; text-align: left; vertical-align: top; }
th { background: #eef0f3; cursor: pointer; user-select: none; position: sticky; top: 0; }
th[data-sorted="asc"]::after { content: " \\25B2"; } th[data-sorted="desc"]::after { content: " \\25BC"; }
img { max-width: 100%; height: auto; } code { background: #f4f5f7; padding: 0 0.2rem; }
details > summary { cursor: pointer; color: #1f4e99; margin: 0.5rem 0; }
"""

_SCRIPT = """
window.__errors = [];
window.addEventListener('error', function (e) {
  window.__errors.push(String(e.message));
  document.documentElement.setAttribute('data-script-errors', window.__errors.join(' | '));
});
function cellValue(row, index) {
  var cell = row.children[index]; var text = cell ? cell.textContent.trim() : '';
  var number = parseFloat(text.replace(/[%,]/g, ''));
  return isNaN(number) || !/^[-+]?[\\d.,]+(e[-+]?\\d+)?%?/i.test(text) ? {text: text} : {number: number, text: text};
}
function sortBy(th) {
  var table = th.closest('table'); var body = table.tBodies[0]; if (!body) return;
  var index = Array.prototype.indexOf.call(th.parentNode.children, th);
  var order = th.getAttribute('data-sorted') === 'asc' ? 'desc' : 'asc';
  Array.prototype.forEach.call(th.parentNode.children, function (h) { h.removeAttribute('data-sorted'); });
  th.setAttribute('data-sorted', order);
  var rows = Array.prototype.slice.call(body.rows);
  rows.sort(function (a, b) {
    var x = cellValue(a, index), y = cellValue(b, index), sign = order === 'asc' ? 1 : -1;
    if (x.number !== undefined && y.number !== undefined) return sign * (x.number - y.number);
    if (x.number !== undefined) return -1; if (y.number !== undefined) return 1;
    return sign * x.text.localeCompare(y.text);
  });
  rows.forEach(function (row) { body.appendChild(row); });
}
function openTarget() {
  var id = decodeURIComponent(location.hash.slice(1)); if (!id) return;
  var target = document.getElementById(id);
  for (var node = target; node; node = node.parentElement) { if (node.tagName === 'DETAILS') node.open = true; }
  if (target) target.scrollIntoView();
}
document.addEventListener('DOMContentLoaded', function () {
  document.querySelectorAll('th').forEach(function (th) {
    th.title = 'sort by this column'; th.addEventListener('click', function () { sortBy(th); });
  });
  window.addEventListener('hashchange', openTarget); openTarget();
  document.documentElement.setAttribute('data-ready', 'yes');
});
"""


def _collapse_long_sections(body: str) -> str:
    """Each h2 section longer than :data:`COLLAPSE_FROM_CHARS` keeps its heading and folds its content."""
    parts = re.split(r"(?=<h2[ >])", body)
    out = []
    for part in parts:
        heading = re.match(r"(<h2[^>]*>.*?</h2>)(.*)", part, re.S)
        if heading and len(part) > COLLAPSE_FROM_CHARS:
            tables = heading.group(2).count("<table")
            label = f"show this section ({tables} tables)" if tables else "show this section"
            part = f"{heading.group(1)}<details><summary>{label}</summary>{heading.group(2)}</details>"
        out.append(part)
    return "".join(out)


def markdown_to_html(text: str, title: str) -> str:
    """The page of a Markdown report: the sidebar's table of contents, the body, the inline style and script."""
    import markdown
    converter = markdown.Markdown(extensions=["tables", "fenced_code", "toc"],
                                  extension_configs={"toc": {"toc_depth": "2-3"}})
    body = _collapse_long_sections(converter.convert(text))
    toc = getattr(converter, "toc", "")
    return (f"<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">"
            f"<title>{html.escape(title)}</title><style>{_STYLE}</style><script>{_SCRIPT}</script></head>\n"
            f"<body><nav aria-label=\"contents\"><strong>Contents</strong>{toc}</nav>\n"
            f"<main>{body}</main></body></html>\n")


def write_html(markdown_path: Path) -> Path:
    """Write ``report.html`` (or ``NAME.html``) beside the Markdown file; its path."""
    target = markdown_path.with_suffix(".html")
    text = markdown_path.read_text()
    first = next((line[2:].strip() for line in text.splitlines() if line.startswith("# ")), markdown_path.stem)
    target.write_text(markdown_to_html(text, first))
    return target
