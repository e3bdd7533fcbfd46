"""Every module's docstring examples run: ``pytest --doctest-modules collabassess``, in CI.

This file is part of the README's test command, so CI runs every example of the package
(one case per module, the package's own ``__init__`` included; ``__main__`` only starts the
CLI).  Each module's examples run the way ``doctest.testmod`` runs them (a copy of the
module's globals, no option flags), with the output made stable:

- numpy's print options are fixed to numpy's defaults for the run (another test may have
  changed them), so an example that prints an array prints it the same way everywhere;
- the examples run from the repository root, since they name bundled specs by their path;
- the optional packages (``OPTIONAL``) not yet imported are made unimportable for the run,
  so every example shows what a core install prints (one an earlier test imported stays:
  pandas, for one, keeps using pyarrow once it has seen it).

No module is skipped: every optional package is imported inside the function that needs it
and no example calls such a function.  An example that must, one day, goes into
``NEEDS_OPTIONAL`` with its reason; its module then runs with that package importable.
"""

from __future__ import annotations

import doctest
import importlib
import os
import pkgutil
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from types import ModuleType

import numpy as np
import pytest

import collabassess
from tests.conftest import ROOT

#: Packages outside the core install (the extras of pyproject.toml) an example must not need.
OPTIONAL = ("pyarrow", "distributed", "dask", "rosbags", "playwright", "stormpy", "numpy_financial")

#: Modules whose examples need an optional package: module -> (package, why).  Empty today.
NEEDS_OPTIONAL: dict[str, tuple[str, str]] = {}

#: numpy's own defaults (numpy.get_printoptions() of a fresh interpreter).
PRINT_OPTIONS = {
    "precision": 8,
    "threshold": 1000,
    "edgeitems": 3,
    "linewidth": 75,
    "suppress": False,
    "nanstr": "nan",
    "infstr": "inf",
    "sign": "-",
    "floatmode": "maxprec",
    "legacy": False,
}


def _module_names() -> list[str]:
    found = pkgutil.walk_packages(collabassess.__path__, "collabassess.")
    return ["collabassess", *sorted(m.name for m in found if m.name != "collabassess.__main__")]


@contextmanager
def _stable_run(allowed: set[str]) -> Iterator[None]:
    """Repository root as working directory, numpy's default print options, no extras."""
    cwd, saved = os.getcwd(), {name: sys.modules.get(name) for name in OPTIONAL}
    try:
        os.chdir(ROOT)
        # A package another test already imported stays: third parties hold on to it
        # (pandas picks pyarrow-backed strings at import and imports pyarrow lazily later),
        # so hiding it would break them, not the example.
        for name in set(OPTIONAL) - allowed - {n for n, m in saved.items() if m is not None}:
            sys.modules[name] = None  # type: ignore[assignment]  # `import name` fails
        with np.printoptions(**PRINT_OPTIONS):  # type: ignore[arg-type]
            yield
    finally:
        os.chdir(cwd)
        for name, module in saved.items():
            if module is None:
                sys.modules.pop(name, None)
            else:
                sys.modules[name] = module


def run_examples(module: ModuleType) -> tuple[int, int, str]:
    """Run ``module``'s examples as ``doctest.testmod`` does: (tried, failed, the report)."""
    runner = doctest.DocTestRunner(verbose=False)
    report: list[str] = []
    needs = NEEDS_OPTIONAL.get(module.__name__)
    with _stable_run({needs[0]} if needs else set()):
        for test in doctest.DocTestFinder().find(module, module.__name__):
            runner.run(test, out=report.append)
    return runner.tries, runner.failures, "".join(report)


@pytest.mark.parametrize("name", _module_names())
def test_the_examples_of_every_module_run(name: str) -> None:
    if name in NEEDS_OPTIONAL:
        package, why = NEEDS_OPTIONAL[name]
        pytest.importorskip(package, reason=f"{name}'s examples need {package}: {why}")
    _, failed, report = run_examples(importlib.import_module(name))
    assert failed == 0, report


def test_the_examples_are_found() -> None:
    finder = doctest.DocTestFinder()
    found = {
        name: sum(len(t.examples) for t in finder.find(module, name))
        for name in _module_names()
        for module in [importlib.import_module(name)]
    }
    for name in ("collabassess", "collabassess.api", "collabassess.stats"):
        assert found[name] > 0, f"no examples found in {name}"
    assert sum(found.values()) >= 100, sum(found.values())


def test_printing_is_fixed_and_extras_are_blocked(monkeypatch: pytest.MonkeyPatch) -> None:
    # An extra another test imported stays importable (see _stable_run): forget rosbags
    # for this test, so that it is blocked as in a fresh interpreter.
    monkeypatch.delitem(sys.modules, "rosbags", raising=False)
    probe = ModuleType("collabassess_probe")
    probe.__doc__ = "\n".join(
        [
            ">>> import numpy as np",
            ">>> np.arange(3) / 3",
            "array([0.        , 0.33333333, 0.66666667])",
        ]
    )
    with np.printoptions(precision=2):  # as another test might leave them
        tried, failed, report = run_examples(probe)
    assert (tried, failed) == (2, 0), report
    probe.__doc__ = ">>> import rosbags\n"
    tried, failed, report = run_examples(probe)
    assert (tried, failed) == (1, 1) and "ModuleNotFoundError" in report, report
    assert all(sys.modules.get(name, "absent") is not None for name in OPTIONAL)  # restored
