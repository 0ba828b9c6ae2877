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
def test_every_python_block_of_a_tutorial_runs_in_order(page, tmp_path):
    """The page's Python blocks, in order, as one script in a fresh interpreter (a tutorial registers
    families and solvers: never in the test process), from a scratch folder beside the instances."""
    import subprocess
    import sys
    blocks = python_blocks(page.read_text())
    if not blocks:
        pytest.skip(f"{page.name} has no Python block")
    (tmp_path / "instances").symlink_to(ROOT / "instances")
    if page.stem == "first-sweep":  # its Python reads the sweep its shell block makes: make it here
        from allocbench.cli import main
        assert main(["run", "--instances", str(ROOT / "instances" / "paper" / "simple-r10.json"), "--runs", "2",
                     "--solvers", "lsa", "paper-de", "--out", str(tmp_path / "reports" / "first"), "--no-plots",
                     "--quiet"]) == 0
    script = tmp_path / f"{page.stem}.py"
    script.write_text("\n".join(f"# block {number}\n{code}" for number, code in enumerate(blocks, 1)))
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), str(tmp_path)]))
    proc = subprocess.run([sys.executable, str(script)], cwd=tmp_path, capture_output=True, text=True, env=env,
                          timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    # a print line's trailing comment is what it prints (the first words of it)
    for code in blocks:
        for line in code.splitlines():
            if line.startswith("print(") and "#" in line:
                expected = line.split("#", 1)[1].split("(", 1)[0].strip()
                assert expected in proc.stdout, (page.name, line, proc.stdout)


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
