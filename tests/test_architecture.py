"""The shape of the code base: layers point down, no import cycle, small functions.

The import graph is read with ``ast`` from every module of the package,
counting imports at module level *and* inside functions (a lazy import is
still a dependency).  ``import collabassess`` or ``from collabassess import
name`` (a name that is not a submodule, so it comes from the package's lazy
facade) is an edge to the bare package, which sits above every layer: inside
the package it is always a violation.  ``from collabassess import stats``
(a submodule) is an edge to ``collabassess.stats`` only; the package's own
``__init__`` runs before any of its submodules anyway, so that implicit run
is not an edge.

Function length is measured in *body lines*: the physical lines of a function
from the line after its signature (after its docstring, when it has one) to
its last line, blank and comment lines included, nested functions included.
A function may have at most ``MAX_BODY_LINES`` of them, unless the line
directly above its ``def`` (or above its first decorator) is a reason comment
of the form ``# long: <why>``; such comments are listed and checked too (a
reason on a function that is not long is stale and fails).
"""

from __future__ import annotations

import ast
import io
import tokenize
from collections.abc import Iterator
from pathlib import Path

import networkx as nx
import pytest

from tests.conftest import ROOT

PACKAGE = ROOT / "collabassess"

#: Lower numbers are lower layers; a module may import its own layer or lower ones.
LAYERS = {
    "_version": 0,
    "diagnostics": 0,
    "exception": 0,
    "levels": 0,
    "units": 0,
    "resources": 0,
    "fileio": 0,
    "results": 0,
    "streaming": 0,
    "draws": 0,
    "parallel": 0,
    "taskspec": 1,
    "plan": 2,
    "markov": 3,
    "economics": 3,
    "kinematics": 3,
    "engine": 4,
    "data": 5,
    "simulate": 5,
    "analysis": 6,
    "stats": 6,
    "export": 7,
    "report": 7,
    "api": 8,
    "cases": 9,
    "cli": 10,
    "__main__": 10,
}

#: Most body lines a function may have without a ``# long: <why>`` comment above its ``def``.
MAX_BODY_LINES = 60

#: The prefix of the one reason comment that lets a function be longer.
LONG_REASON = "# long:"


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _modules() -> dict[str, Path]:
    return {_module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def _resolve(target: str, known: set[str]) -> str:
    """The module of the package that ``target`` (a dotted name) lives in, or ``""``."""
    while target and target not in known:
        target = target.rpartition(".")[0]
    return target


def _import_targets(node: ast.Import | ast.ImportFrom, package: str, known: set[str]) -> set[str]:
    """Modules of the package one import statement depends on (see the module docstring)."""
    if isinstance(node, ast.Import):
        return {_resolve(alias.name, known) for alias in node.names}
    base = node.module or ""
    if node.level:
        parts = package.split(".")
        base = ".".join(parts[: len(parts) - node.level + 1] + ([base] if base else []))
    found = {_resolve(f"{base}.{alias.name}", known) for alias in node.names}
    if base != "collabassess":  # a subpackage's __init__ runs for it: a real dependency
        found.add(_resolve(base, known))
    return found


def _imports(name: str, path: Path, known: set[str]) -> set[str]:
    """Modules of the package that ``name`` imports anywhere in its file."""
    tree = ast.parse(path.read_text(), str(path))
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import | ast.ImportFrom):
            found |= _import_targets(node, package, known)
    return found - {"", name}


def import_graph() -> nx.DiGraph:
    modules = _modules()
    graph = nx.DiGraph()
    graph.add_nodes_from(modules)
    for name, path in modules.items():
        for target in _imports(name, path, set(modules)):
            graph.add_edge(name, target)
    return graph


def _layer(module: str) -> int:
    parts = module.split(".")
    if len(parts) == 1:
        return 11  # the package's own __init__: the typed, lazy facade
    return LAYERS[parts[1]]


def test_no_import_cycle() -> None:
    cycles = [sorted(c) for c in nx.strongly_connected_components(import_graph()) if len(c) > 1]
    assert not cycles, f"import cycles: {cycles}"


def test_every_module_sits_in_a_layer() -> None:
    unknown = sorted(m for m in _modules() if m != "collabassess" and m.split(".")[1] not in LAYERS)
    assert not unknown, f"give these a layer in LAYERS: {unknown}"


def test_layers_only_point_down() -> None:
    upward = [(a, b) for a, b in import_graph().edges if _layer(b) > _layer(a)]
    assert not upward, f"imports that point up a layer: {upward}"


def test_taskspec_needs_no_numpy_or_networkx() -> None:
    graph = import_graph()
    reach = set()
    for module in (m for m in graph if m.startswith("collabassess.taskspec")):
        reach |= {module} | nx.descendants(graph, module)
    for module in sorted(reach):
        source = _modules()[module].read_text()
        tree = ast.parse(source)
        for node in ast.walk(tree):
            names = (
                [a.name for a in node.names]
                if isinstance(node, ast.Import)
                else [node.module or ""]
                if isinstance(node, ast.ImportFrom)
                else []
            )
            for imported in names:
                assert imported.split(".")[0] not in {"numpy", "networkx", "scipy", "pandas"}, (
                    f"{module} imports {imported}: the spec layer reads and checks text only"
                )


@pytest.mark.parametrize("module", sorted(_modules()))
def test_module_states_its_public_names(module: str) -> None:
    path = _modules()[module]
    tree = ast.parse(path.read_text())
    if not tree.body or path.name == "__main__.py":
        return
    if path.name == "__init__.py" and len(tree.body) == 1:
        return  # a package docstring only
    names = {
        t.id
        for node in tree.body
        if isinstance(node, ast.Assign | ast.AnnAssign)
        for t in (node.targets if isinstance(node, ast.Assign) else [node.target])
        if isinstance(t, ast.Name)
    }
    assert "__all__" in names, f"{module} has no __all__"


def test_an_import_of_the_bare_package_is_an_edge_to_it(tmp_path: Path) -> None:
    known = set(_modules())
    module = tmp_path / "probe.py"
    cases = {
        "import collabassess": {"collabassess"},
        "from collabassess import spec_files": {"collabassess"},
        "from collabassess import stats": {"collabassess.stats"},
        "import collabassess.stats": {"collabassess.stats"},
        "from collabassess.engine import evaluate": {
            "collabassess.engine",
            "collabassess.engine.evaluate",
        },
        "from .. import units": {"collabassess.units"},
        "from .. import load": {"collabassess"},
        "from . import check": {"collabassess.engine", "collabassess.engine.check"},
    }
    for source, expected in cases.items():
        module.write_text(source + "\n")
        assert _imports("collabassess.engine.probe", module, known) == expected, source
    # The bare package sits above every layer, so an edge to it points up from anywhere.
    assert _layer("collabassess") > max(LAYERS.values())


def _code_tokens(source: str) -> list[tokenize.TokenInfo]:
    return list(tokenize.generate_tokens(io.StringIO(source).readline))


def _signature_end(tokens: list[tokenize.TokenInfo], node: ast.AST) -> int:
    """The line of the colon that ends the signature of the ``def`` that ``node`` is."""
    assert isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef)
    at = next(i for i, t in enumerate(tokens) if t.start >= (node.lineno, node.col_offset))
    depth = 0
    for token in tokens[at:]:
        if token.type == tokenize.OP and token.string in "([{":
            depth += 1
        elif token.type == tokenize.OP and token.string in ")]}":
            depth -= 1
        elif token.type == tokenize.OP and token.string == ":" and depth == 0:
            return token.start[0]
    raise AssertionError(f"no signature end for the def on line {node.lineno}")


def body_lines(
    tokens: list[tokenize.TokenInfo], node: ast.FunctionDef | ast.AsyncFunctionDef
) -> int:
    """Physical lines below the signature and docstring, blank and comment lines included."""
    first = node.body[0]
    has_docstring = (
        isinstance(first, ast.Expr)
        and isinstance(first.value, ast.Constant)
        and isinstance(first.value.value, str)
    )
    after = first.end_lineno if has_docstring else _signature_end(tokens, node)
    assert after is not None and node.end_lineno is not None
    return max(0, node.end_lineno - after)


def _functions(
    tree: ast.AST, prefix: str
) -> Iterator[tuple[str, ast.FunctionDef | ast.AsyncFunctionDef]]:
    """Every function in ``tree`` with its qualified name (``module.Class.method.inner``)."""
    for child in ast.iter_child_nodes(tree):
        name = getattr(child, "name", None)
        if isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef):
            yield f"{prefix}.{name}", child
        inner = f"{prefix}.{name}" if name else prefix
        yield from _functions(child, inner)


def function_lengths() -> dict[str, tuple[int, str | None]]:
    """Each function's body lines and its ``# long:`` reason (None without one)."""
    out: dict[str, tuple[int, str | None]] = {}
    for module, path in _modules().items():
        source = path.read_text()
        lines, tokens = source.splitlines(), _code_tokens(source)
        for qualified, node in _functions(ast.parse(source), module):
            start = node.decorator_list[0].lineno if node.decorator_list else node.lineno
            above = lines[start - 2].strip() if start >= 2 else ""
            reason = (
                above.removeprefix(LONG_REASON).strip() if above.startswith(LONG_REASON) else None
            )
            out[qualified] = (body_lines(tokens, node), reason)
    return out


def test_functions_are_short_or_say_why() -> None:
    long = [
        f"{name} ({length} body lines)"
        for name, (length, reason) in sorted(function_lengths().items())
        if length > MAX_BODY_LINES and reason is None
    ]
    assert not long, (
        f"functions with more than {MAX_BODY_LINES} body lines and no {LONG_REASON!r} comment "
        f"on the line above the def: {long}"
    )


def test_every_long_reason_is_current_and_says_something() -> None:
    lengths = function_lengths()
    reasons = {name: (n, why) for name, (n, why) in lengths.items() if why is not None}
    empty = sorted(name for name, (_, why) in reasons.items() if not why)
    stale = sorted(name for name, (n, _) in reasons.items() if n <= MAX_BODY_LINES)
    assert not empty, f"a {LONG_REASON!r} comment must say why: {empty}"
    assert not stale, f"these are no longer long; drop their {LONG_REASON!r} comment: {stale}"


def test_body_lines_count_what_the_rule_says() -> None:
    source = (
        "def short(a,\n"
        "          b): return a\n"
        "\n"
        "@staticmethod\n"
        "def documented(\n"
        "    x: dict[str, int] = {'a': 1},\n"
        ") -> int:\n"
        '    """Doc\n'
        '    string."""\n'
        "    # a comment counts\n"
        "\n"
        "    def inner() -> int:\n"
        "        return 1\n"
        "    return inner()\n"
    )
    tokens = _code_tokens(source)
    found = dict(_functions(ast.parse(source), "m"))
    assert body_lines(tokens, found["m.short"]) == 0
    assert body_lines(tokens, found["m.documented"]) == 5
    assert body_lines(tokens, found["m.documented.inner"]) == 1
