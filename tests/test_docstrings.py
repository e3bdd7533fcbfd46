"""Every public name of the documented modules has a numpydoc docstring with examples.

A public name is one in the module's ``__all__`` that the module itself
defines (re-exports are documented where they are defined; constants have no
docstring of their own).  A function needs Parameters (when it takes any),
Returns or Yields, and Examples; a class needs Parameters or Attributes, and
Examples; the Examples hold at least one ``>>>`` line.  The sections are read
by numpydoc's own parser, so a misspelt heading or a missing underline counts
as missing.  The examples themselves run in tests/test_doctests.py, with every
other module's.
"""

from __future__ import annotations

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
    missing = [" or ".join(group) for group in wanted if not any(doc[s] for s in group)]
    if doc["Examples"] and not any(line.lstrip().startswith(">>>") for line in doc["Examples"]):
        missing.append("an example to run (>>>)")  # prose alone is not checked by doctest
    return missing


@pytest.mark.parametrize("module_name", DOCUMENTED_MODULES)
def test_public_names_have_numpydoc_sections(module_name: str) -> None:
    module = importlib.import_module(module_name)
    public = _public_objects(module)
    assert public, f"{module_name} defines no public function or class"
    gaps = {name: missing for name, obj in public if (missing := _missing_sections(obj))}
    assert not gaps, f"{module_name}: missing numpydoc sections {gaps}"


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

    def told(x: float) -> float:
        """Twice x.

        Parameters
        ----------
        x : float
            A number.

        Returns
        -------
        float
            2 x.

        Examples
        --------
        Twice 2 is 4.
        """
        return 2 * x

    assert _missing_sections(told) == ["an example to run (>>>)"]
