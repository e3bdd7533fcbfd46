"""docs/architecture.md names modules and functions that exist.

Every backticked dotted name in it (``cli.evaluate_cmd.run_evaluate``,
``engine.check.load_spec``, ``report/console.TableStyle``) must resolve to a
module or an attribute of one, in ``collabassess`` (or ``tests``, or an
installed package such as ``numpy``), so the page cannot drift from the code.
"""

from __future__ import annotations

import importlib
import re
from types import ModuleType

from tests.conftest import ROOT

DOC = ROOT / "docs" / "architecture.md"
NAME = re.compile(r"`([A-Za-z_][A-Za-z0-9_]*(?:[./][A-Za-z_][A-Za-z0-9_]*)+)`")


def _resolves(dotted: str) -> bool:
    """Import the longest module prefix, then walk the attributes that remain."""
    parts = dotted.split(".")
    for split in range(len(parts), 0, -1):
        try:
            target: ModuleType | object = importlib.import_module(".".join(parts[:split]))
        except ImportError:
            continue
        for attribute in parts[split:]:
            if not hasattr(target, attribute):
                return False
            target = getattr(target, attribute)
        return True
    return False


def named() -> list[str]:
    """The dotted names of the page (paths of files, ``x.py`` and ``x.md``, left out)."""
    names = []
    for match in NAME.finditer(DOC.read_text()):
        token = match.group(1)
        if token.endswith((".py", ".md", ".json", ".yaml")):
            continue
        names.append(token.replace("/", "."))
    return sorted(set(names))


def test_every_name_the_page_gives_exists() -> None:
    names = named()
    assert len(names) >= 30  # the evaluate path alone names this many
    missing = [n for n in names if not (_resolves(f"collabassess.{n}") or _resolves(n))]
    assert not missing, f"docs/architecture.md names what does not exist: {missing}"


def test_the_check_fails_on_a_name_that_is_gone() -> None:
    assert _resolves("collabassess.cli.evaluate_cmd.run_evaluate")
    assert not _resolves("collabassess.cli.evaluate_cmd.no_such_function")
    assert not _resolves("collabassess.no_such_module.f")


def test_the_evaluate_path_is_the_one_the_code_takes() -> None:
    text = DOC.read_text()
    path = text[text.index("## The path of `collabassess evaluate SPEC`") :]
    order = [
        "cli.evaluate_cmd.evaluate",
        "cli.evaluate_cmd.EvaluateRequest",
        "cli.evaluate_cmd.run_evaluate",
        "engine.check.load_spec",
        "engine.sweep.sweep_spec",
        "engine.materialise.evaluation_results",
        "report.evaluation.render_table",
    ]
    positions = [path.index(f"`{name}`") for name in order]
    assert positions == sorted(positions)
