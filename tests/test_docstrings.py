"""Every public name of the documented modules has a numpydoc docstring whose examples run.

A public name is one in the module's ``__all__`` that the module itself
defines (re-exports are documented where they are defined; constants have no
docstring of their own).  A function needs Parameters (when it takes any),
Returns or Yields, and Examples; a class needs Parameters or Attributes, and
Examples.  The sections are read by numpydoc's own parser, so a misspelt
heading or a missing underline counts as missing.
"""

from __future__ import annotations

import doctest
import importlib
import inspect
import warnings
from types import ModuleType

import pytest
from numpydoc import docscrape

from tests.conftest import ROOT

#: Every module of the analysis package is documented, a new one included.
ANALYSIS_MODULES = sorted(
    f"collabassess.analysis.{path.stem}"
    for path in (ROOT / "collabassess" / "analysis").glob("*.py")
    if path.stem != "__init__"
)
DOCUMENTED_MODULES = [
    "collabassess.stats",
    "collabassess.api",
    "collabassess.economics.cashflow",
    "collabassess.markov.chain",
    *ANALYSIS_MODULES,
]


def _public_objects(module: ModuleType) -> list[tuple[str, object]]:
    names = getattr(module, "__all__", [])
    objects = [(name, getattr(module, name)) for name in names]
    return [
        (name, obj)
        for name, obj in objects
        if (inspect.isclass(obj) or inspect.isfunction(obj)) and obj.__module__ == module.__name__
    ]


def _takes_parameters(function: object) -> bool:
    parameters = inspect.signature(function).parameters  # type: ignore[arg-type]
    return any(name not in ("self", "cls") for name in parameters)


def _missing_sections(obj: object) -> list[str]:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # numpydoc warns about sections it does not know
        if inspect.isclass(obj):
            doc = docscrape.ClassDoc(obj, config={"show_class_members": False})
            wanted = [("Parameters", "Attributes"), ("Examples",)]
        else:
            doc = docscrape.FunctionDoc(obj)
            wanted = [("Returns", "Yields"), ("Examples",)]
            if _takes_parameters(obj):
                wanted.insert(0, ("Parameters",))
    return [" or ".join(group) for group in wanted if not any(doc[s] for s in group)]


@pytest.mark.parametrize("module_name", DOCUMENTED_MODULES)
def test_public_names_have_numpydoc_sections(module_name: str) -> None:
    module = importlib.import_module(module_name)
    public = _public_objects(module)
    assert public, f"{module_name} defines no public function or class"
    gaps = {name: missing for name, obj in public if (missing := _missing_sections(obj))}
    assert not gaps, f"{module_name}: missing numpydoc sections {gaps}"


@pytest.mark.slow  # about a minute in all: every example evaluates a spec or fits a model
@pytest.mark.parametrize("module_name", DOCUMENTED_MODULES)
def test_docstring_examples_run(module_name: str, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(ROOT)  # the examples read specs/ and tests/fixtures/ by relative path
    module = importlib.import_module(module_name)
    result = doctest.testmod(module, optionflags=doctest.NORMALIZE_WHITESPACE)
    examples = sum(bool(_examples(obj)) for _, obj in _public_objects(module))
    assert result.failed == 0
    assert result.attempted >= examples > 0


def _examples(obj: object) -> str:
    return "\n".join(
        line for line in (inspect.getdoc(obj) or "").splitlines() if line.lstrip().startswith(">>>")
    )


def test_a_missing_section_is_seen() -> None:
    """The checker itself fails on a docstring without Returns and Examples."""

    def undocumented(x: float) -> float:
        """Twice x.

        Parameters
        ----------
        x : float
            A number.
        """
        return 2 * x

    assert _missing_sections(undocumented) == ["Returns or Yields", "Examples"]
