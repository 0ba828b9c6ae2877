"""The documentation cannot drift from the code: every Python block of each tutorial runs, in order, in a
scratch folder, and the site's generated reference pages hold what the code defines."""

from __future__ import annotations

import os
import re

import pytest
from helpers import ROOT

TUTORIALS = sorted((ROOT / "docs" / "tutorials").glob("*.md"))


def python_blocks(text: str) -> list[str]:
    return re.findall(r"```python\n(.*?)```", text, re.S)


@pytest.mark.parametrize("page", TUTORIALS, ids=[p.stem for p in TUTORIALS])
def test_every_python_block_of_a_tutorial_runs_in_order(page, tmp_path, monkeypatch, capsys):
    blocks = python_blocks(page.read_text())
    if not blocks:
        pytest.skip(f"{page.name} has no Python block")
    (tmp_path / "instances").symlink_to(ROOT / "instances")
    if page.stem == "first-sweep":  # its Python reads the sweep its shell block makes: make it here
        from allocbench.cli import main
        assert main(["run", "--instances", str(ROOT / "instances" / "paper" / "simple-r10.json"), "--runs", "2",
                     "--solvers", "lsa", "paper-de", "--out", str(tmp_path / "reports" / "first"), "--no-plots",
                     "--quiet"]) == 0
    monkeypatch.chdir(tmp_path)
    monkeypatch.syspath_prepend(str(tmp_path))
    namespace: dict = {"__name__": f"tutorial_{page.stem.replace('-', '_')}"}
    for number, code in enumerate(blocks, 1):
        exec(compile(code, f"{page.name} block {number}", "exec"), namespace)  # noqa: S102 - our own docs
    printed = capsys.readouterr().out
    # a block's `# expected` comment on a print line is what that line prints
    for code in blocks:
        for line in code.splitlines():
            if line.startswith("print(") and "#" in line:
                expected = line.split("#", 1)[1].split("(", 1)[0].strip()
                assert expected in printed, (page.name, line, printed)


def test_the_own_solver_tutorial_covers_every_kind_of_solution():
    text = (ROOT / "docs" / "tutorials" / "own-solver.md").read_text()
    for words in ("## lap", "## gap", "## routing", ".families = (", "problem.extra.legs", "`-1`", "evaluate("):
        assert words in text, words


def test_the_cli_reference_is_generated_from_the_parser():
    import importlib.util
    spec = importlib.util.spec_from_file_location("docs_hooks", ROOT / "docs" / "hooks.py")
    hooks = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(hooks)
    page = (ROOT / "docs" / "reference" / "cli.md").read_text()
    assert "<!-- cli-reference -->" in page
    text = hooks.on_page_markdown(page, None, None, None)
    from allocbench.cli_parser import build_parser
    verbs = next(a for a in build_parser()._actions if a.__class__.__name__ == "_SubParsersAction").choices
    for verb, sub in verbs.items():
        assert f"### allocbench {verb}" in text
        for action in sub._actions:
            for flag in action.option_strings:
                assert flag in text, (verb, flag)


def test_every_docs_page_is_in_the_site_and_links_resolve():
    nav = (ROOT / "mkdocs.yml").read_text()
    pages = sorted(p.relative_to(ROOT / "docs").as_posix() for p in (ROOT / "docs").rglob("*.md"))
    assert [p for p in pages if p not in nav] == []
    for page in pages:  # a page links to pages of the site; a file of the repository is named as code
        text = (ROOT / "docs" / page).read_text()
        for target in re.findall(r"\]\(([^)#:]+\.md)(?:#[^)]*)?\)", text):
            resolved = os.path.normpath(os.path.join(os.path.dirname(page), target))
            assert (ROOT / "docs" / resolved).is_file(), (page, target)


def test_the_readme_is_short_and_links_into_the_docs():
    readme = (ROOT / "README.md").read_text()
    assert len(readme.splitlines()) <= 250
    for target in re.findall(r"\]\((docs/[^)#]+)", readme):
        assert (ROOT / target).is_file(), target
