"""What the package says it exports is there (pydantic's manner).

- Every name in ``__all__`` and ``dir()`` of the package *and of every subpackage*
  resolves.
- A facade re-exports its submodules' names whole: the package re-exports
  ``api.__all__`` and ``exception.__all__`` (every error of the family), each name
  the very object of its module, and every name of the package's ``__all__`` is a
  public name of some module (or a module) — nothing is invented at the top.
- Every subpackage is a namespace (its ``__all__`` is empty and its ``__init__``
  defines nothing public but its submodules), so each public name has one import
  path, its module's; a subpackage that becomes a facade must re-export its
  submodules' ``__all__`` whole (submodule ``__all__`` ⊆ package ``__all__``).
- Every module's ``__all__`` lists names the module really defines, once.
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
from types import ModuleType

import pytest

import collabassess


def _modules() -> list[str]:
    return sorted(
        m.name
        for m in pkgutil.walk_packages(collabassess.__path__, "collabassess.")
        if m.name != "collabassess.__main__"
    )


def _packages() -> list[str]:
    found = pkgutil.walk_packages(collabassess.__path__, "collabassess.")
    return ["collabassess", *sorted(m.name for m in found if m.ispkg)]


def _submodules(package: ModuleType) -> list[ModuleType]:
    found = pkgutil.iter_modules(package.__path__, package.__name__ + ".")
    return [importlib.import_module(m.name) for m in found if not m.name.endswith("__main__")]


@pytest.mark.parametrize("name", sorted(set(collabassess.__all__) | set(dir(collabassess))))
def test_every_public_name_of_the_package_resolves(name: str) -> None:
    assert getattr(collabassess, name) is not None


def test_the_package_lists_only_its_public_names() -> None:
    import collabassess.api  # loaded names stay out of dir() too

    assert dir(collabassess) == sorted(collabassess.__all__)
    assert collabassess.api is not None


@pytest.mark.parametrize("package_name", _packages())
def test_every_name_of_every_package_resolves(package_name: str) -> None:
    package = importlib.import_module(package_name)
    unresolved = []
    for name in sorted(set(package.__all__) | set(dir(package))):
        try:
            getattr(package, name)
        except AttributeError:
            unresolved.append(name)
    assert not unresolved, f"{package_name} lists names it cannot give: {unresolved}"


@pytest.mark.parametrize("package_name", _packages()[1:])
def test_a_subpackage_is_a_namespace_or_re_exports_its_modules_whole(package_name: str) -> None:
    package = importlib.import_module(package_name)
    modules = _submodules(package)
    if not package.__all__:
        public = [
            n for n, v in vars(package).items() if not n.startswith("_") and not inspect.ismodule(v)
        ]
        assert not public, f"{package_name} is a namespace but defines {public}: import them "
        "from their module, or make the package a facade with an __all__"
        return
    for module in modules:
        missing = sorted(set(module.__all__) - set(package.__all__))
        assert not missing, f"{package_name}.__all__ leaves out {module.__name__}'s {missing}"
        for name in module.__all__:
            assert getattr(package, name) is getattr(module, name), f"{package_name}.{name}"


def test_the_package_re_exports_every_error_and_invents_no_name() -> None:
    from collabassess import exception

    assert set(exception.__all__) <= set(collabassess.__all__)
    for name in exception.__all__:
        assert getattr(collabassess, name) is getattr(exception, name)
    exported_by_modules = {
        id(getattr(module, name))
        for module_name in _modules()
        for module in [importlib.import_module(module_name)]
        for name in module.__all__
    }
    invented = [
        name
        for name in collabassess.__all__
        if id(getattr(collabassess, name)) not in exported_by_modules
        and not inspect.ismodule(getattr(collabassess, name))
    ]
    assert not invented, f"the package exports names no module lists in its __all__: {invented}"


def test_the_api_facade_is_re_exported_whole() -> None:
    from collabassess import api

    assert set(api.__all__) <= set(collabassess.__all__)
    for name in api.__all__:
        assert getattr(collabassess, name) is getattr(api, name)


def test_an_unknown_name_is_an_attribute_error() -> None:
    with pytest.raises(AttributeError, match="no attribute 'nothing_here'"):
        _ = collabassess.nothing_here  # type: ignore[attr-defined]


@pytest.mark.parametrize("module_name", _modules())
def test_every_module_all_lists_real_names(module_name: str) -> None:
    module = importlib.import_module(module_name)
    names = getattr(module, "__all__", None)
    assert names is not None, f"{module_name} states no __all__"
    missing = [n for n in names if not hasattr(module, n)]
    assert not missing, f"{module_name}.__all__ names what it does not define: {missing}"
    assert len(names) == len(set(names)), f"{module_name}.__all__ repeats a name"
