"""The examples in the docs and docstrings run (doctest)."""

from __future__ import annotations

import doctest
import os
from pathlib import Path

from tests.conftest import ROOT


def test_api_docs_examples_run() -> None:
    cwd = os.getcwd()
    os.chdir(ROOT)
    try:
        result = doctest.testfile(
            str(ROOT / "docs" / "api.md"),
            module_relative=False,
            optionflags=doctest.NORMALIZE_WHITESPACE,
        )
    finally:
        os.chdir(cwd)
    assert result.attempted > 10 and result.failed == 0


def _words(text: str) -> list[str]:
    return text.split()


def test_generated_references_are_current() -> None:
    from collabassess.cli.app import cli_reference_markdown
    from collabassess.taskspec.schema import reference_markdown

    hint = "regenerate: see docs/README.md"
    assert _words((ROOT / "docs" / "spec-reference.md").read_text()) == _words(
        reference_markdown()
    ), hint
    assert _words((ROOT / "docs" / "cli.md").read_text()) == _words(cli_reference_markdown()), hint


def test_pre_commit_hook_definition() -> None:
    import yaml

    hooks = yaml.safe_load((ROOT / ".pre-commit-hooks.yaml").read_text())
    (hook,) = hooks
    assert hook["id"] == "collabassess-validate"
    assert hook["entry"] == "collabassess validate" and hook["language"] == "python"
    import re

    for spec in ("specs/pih.yaml", "cell/specs/a.yml", "weld.spec.yaml", "x/cell.collab.yml"):
        assert re.search(hook["files"], spec), spec
    for other in ("runs.csv", ".github/workflows/ci.yml", "docker-compose.yaml", "specs.yaml"):
        assert not re.search(hook["files"], other), other


def test_repository_pre_commit_config_runs_the_checks() -> None:
    import yaml

    config = yaml.safe_load((ROOT / ".pre-commit-config.yaml").read_text())
    ids = [hook["id"] for repo in config["repos"] for hook in repo["hooks"]]
    assert ids == ["ruff", "ruff-format", "mypy", "collabassess-validate"]
    ruff_rev = next(r["rev"] for r in config["repos"] if "ruff" in r["repo"])
    pyproject = (ROOT / "pyproject.toml").read_text()
    assert f'"ruff=={ruff_rev.removeprefix("v")}"' in pyproject  # one ruff for hooks and CI


def _doc_pages() -> list[Path]:
    return [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def test_docs_install_from_the_repository_not_the_package_index() -> None:
    """collabassess is not published: no page may tell a user to pip install it by name."""
    import re

    by_name = re.compile(r"pip install\s+['\"]?collabassess(\[[^\]]*\])?['\"]?(?!\s*@)(\s|$)")
    offenders = [
        f"{page.name}:{n}"
        for page in _doc_pages()
        for n, line in enumerate(page.read_text().splitlines(), 1)
        if by_name.search(line)
    ]
    assert not offenders, offenders


def test_markdown_tables_have_a_header_and_a_separator() -> None:
    """Every block of table rows opens with a header row and a |---| row, and keeps its width."""
    import re

    broken = []
    for page in _doc_pages():
        lines = page.read_text().splitlines()
        fenced = False
        block: list[tuple[int, str]] = []
        for n, line in enumerate([*lines, ""], 1):
            fenced ^= line.startswith("```")
            if line.startswith("|") and not fenced:
                block.append((n, line))
                continue
            if block:
                cells = [len(re.split(r"(?<!\\)\|", row)) for _, row in block]
                separator = len(block) > 1 and re.fullmatch(r"[|:\- ]+", block[1][1])
                if not separator or len(set(cells)) != 1:
                    broken.append(f"{page.name}:{block[0][0]}")
                block = []
    assert not broken, broken
