"""report.html in a real browser (Debian's headless Chromium; .ci/run installs it): it loads with no script
error, every in-page link resolves, the Summary's tables are in the DOM, its tables sort, and a screenshot
is not blank. Without Chromium on the machine the browser tests are skipped, saying so."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from html.parser import HTMLParser

import numpy as np
import pytest
from helpers import PAPER, ROOT, cli_here

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
# in CI (.ci/run installs chromium) a missing browser fails these tests; elsewhere they are skipped, saying why
needs_chromium = pytest.mark.skipif(CHROMIUM is None and not os.environ.get("CI"),
                                    reason="Debian's chromium is not installed (.ci/run installs it)")


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    folder = tmp_path_factory.mktemp("html-instances")
    for path in (PAPER / "simple-r10.json", PAPER / "complex-one-zone.json",
                 ROOT / "instances" / "orlib" / "gap1-1.json"):
        shutil.copy(path, folder / path.name)
    out = tmp_path_factory.mktemp("html-out")
    proc = cli_here("run", "--instances", folder, "--out", out, "--runs", "3", "--solvers", "lsa", "gap-lagrange",
                    "paper-de", "random-search", "greedy", "--quiet")
    assert proc.returncode == 0, proc.stderr
    return out


class _Page(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.ids: set[str] = set()
        self.links: list[str] = []
        self.sources: list[str] = []

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if "id" in attrs:
            self.ids.add(attrs["id"])
        if tag == "a" and attrs.get("href", "").startswith("#"):
            self.links.append(attrs["href"][1:])
        if tag in ("img", "script", "link") and (attrs.get("src") or attrs.get("href")):
            self.sources.append(attrs.get("src") or attrs.get("href"))


def test_run_writes_a_self_contained_report_html(sweep):
    page = (sweep / "report.html").read_text()
    parsed = _Page()
    parsed.feed(page)
    assert parsed.links and all(link in parsed.ids for link in parsed.links)  # every in-page link resolves
    assert not [s for s in parsed.sources if re.match(r"(https?:)?//", s)]  # nothing from the network
    assert all((sweep / s).is_file() for s in parsed.sources)  # the figures are the report's own files
    assert '<nav aria-label="contents">' in page and 'id="summary"' in page


def _dom(url: str, tmp_path) -> str:
    assert CHROMIUM is not None, "chromium is not installed: .ci/run installs Debian's chromium package"
    proc = subprocess.run([CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--virtual-time-budget=5000",
                           f"--user-data-dir={tmp_path / 'profile'}", "--dump-dom", url],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return proc.stdout


@needs_chromium
def test_report_html_renders_in_chromium_without_script_errors(sweep, tmp_path):
    dom = _dom((sweep / "report.html").as_uri(), tmp_path)
    assert 'data-ready="yes"' in dom  # the page's script ran to its end
    assert 'data-script-errors="' not in dom  # the page's error handler sets it on any script error
    summary = dom.split('id="summary"', 1)[1].split("<h2", 1)[0]
    assert summary.count("<table") >= 1 and "<th" in summary  # the Summary's tables are in the DOM
    parsed = _Page()
    parsed.feed(dom)
    assert all(link in parsed.ids for link in parsed.links)


@needs_chromium
def test_report_html_tables_sort_on_a_click(sweep, tmp_path):
    """The page's own sort, driven in the browser: a click on a numeric header orders its column."""
    page = (sweep / "report.html").read_text()
    probe = ("<script>document.addEventListener('DOMContentLoaded', function () {"
             "var pick = null;"
             "document.querySelectorAll('main table').forEach(function (table) {"
             " if (pick || !table.tBodies[0] || table.tBodies[0].rows.length < 3) return;"
             " Array.prototype.forEach.call(table.tHead.rows[0].children, function (th, i) {"
             "  if (pick) return;"
             "  var cells = Array.prototype.map.call(table.tBodies[0].rows, function (r) { return r.children[i].textContent.trim(); });"
             "  var distinct = new Set(cells).size;"
             "  if (distinct > 2 && cells.every(function (c) { return /^[-+]?\\d[\\d.,]*(e[-+]?\\d+)?%?$/i.test(c); })) pick = [th, i];"
             " }); });"
             "if (!pick) return; pick[0].click();"
             "var v = Array.prototype.map.call(pick[0].closest('table').tBodies[0].rows, function (r) { return r.children[pick[1]].textContent.trim(); });"
             "document.documentElement.setAttribute('data-sorted-column', JSON.stringify(v)); });</script></body>")
    probed = tmp_path / "probe.html"
    probed.write_text(page.replace("</body>", probe, 1))
    shutil.copytree(sweep / "plots", tmp_path / "plots", dirs_exist_ok=True)
    dom = _dom(probed.as_uri(), tmp_path)
    found = re.search(r'data-sorted-column="([^"]*)"', dom)
    assert found, "the probe did not run"
    import html
    import json
    values = json.loads(html.unescape(found.group(1)))
    numbers = [float(re.sub(r"[%,]", "", v)) for v in values]
    assert len(set(numbers)) > 2 and numbers == sorted(numbers)


@needs_chromium
def test_report_html_screenshot_is_not_blank(sweep, tmp_path):
    assert CHROMIUM is not None, "chromium is not installed: .ci/run installs Debian's chromium package"
    shot = tmp_path / "shot.png"
    proc = subprocess.run([CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
                           "--virtual-time-budget=10000",
                           f"--user-data-dir={tmp_path / 'profile'}", "--window-size=1280,900",
                           f"--screenshot={shot}", (sweep / "report.html").as_uri()],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0 and shot.is_file(), proc.stderr[-2000:]
    import matplotlib.image
    pixels = matplotlib.image.imread(shot)
    assert pixels.shape[0] >= 800 and pixels.shape[1] >= 1200
    assert float(np.std(pixels[..., :3])) > 0.05  # text, tables and the sidebar, not one colour


def test_compare_writes_compare_html(sweep, tmp_path):
    out = tmp_path / "cmp"
    proc = cli_here("compare", sweep, sweep, "--out", out)
    assert proc.returncode == 0, proc.stderr
    assert (out / "compare.html").read_text().startswith("<!DOCTYPE html>")
