"""One family of errors and of warnings: every raise, every class, every warning in it.

The walk reads the package's source (ast), so a new ``raise ValueError`` or a
new ``class FooError(Exception)`` outside ``collabassess/exception.py`` fails
here, unless the allowlist names it with its reason.
"""

from __future__ import annotations

import ast
import builtins
import inspect
import pickle
import warnings
from pathlib import Path

import pytest

import collabassess
from collabassess import exception
from collabassess.exception import (
    ChainError,
    CollabassessError,
    CollabassessWarning,
    NumericalWarning,
    ParameterError,
    ParameterTypeError,
)
from tests.conftest import SPECS

PACKAGE = Path(collabassess.__file__).parent
BUILTIN_ERRORS = {
    name
    for name, value in vars(builtins).items()
    if isinstance(value, type) and issubclass(value, BaseException)
}
#: Built-in raises that stay, each with its reason: (path, line's exception) -> reason.
RAISE_ALLOWED = {
    ("__init__.py", "AttributeError"): "a module __getattr__ must raise AttributeError",
    ("results/__init__.py", "AttributeError"): "a module __getattr__ must raise AttributeError",
    ("cli/app.py", "KeyError"): "a Mapping's __getitem__ must raise KeyError for a missing key",
    ("cli/app.py", "AttributeError"): "a module __getattr__ must raise AttributeError",
    ("markov/concurrent.py", "IndexError"): "Sequence.__getitem__: iteration stops on IndexError",
    ("fileio.py", "KeyboardInterrupt"): "a signal handler ends the write as Ctrl-C does",
    # Pydantic catches a validator's ValueError and makes it a located finding of the
    # spec: a family class would be caught the same and never reach a caller as itself.
    ("taskspec/models.py", "ValueError"): "pydantic validators raise ValueError",
}
#: Exception classes defined outside exception.py that stay, with the reason.
CLASS_ALLOWED = {
    ("taskspec/yamlsource.py", "_NotPlain"): (
        "private control flow of the YAML fast path: raised and caught inside the module, "
        "where the text goes to the position-tracking builder instead"
    ),
    ("taskspec/yamlsource.py", "_Unusable"): (
        "private control flow of the YAML reader: raised and caught inside the module, "
        "where it becomes a SpecUnusable"
    ),
}


class _WithoutMutants(ast.NodeTransformer):
    """Drops mutmut's mutated copies of functions (``x_f__mutmut_3``), present in a mutation run."""

    def visit_FunctionDef(self, node: ast.FunctionDef) -> ast.AST | None:
        return None if "__mutmut_" in node.name else self.generic_visit(node)


def _sources() -> list[tuple[str, ast.Module]]:
    return [
        (
            path.relative_to(PACKAGE).as_posix(),
            _WithoutMutants().visit(ast.parse(path.read_text(encoding="utf-8"))),
        )
        for path in sorted(PACKAGE.rglob("*.py"))
    ]


def _raised_name(node: ast.Raise) -> str | None:
    target = node.exc.func if isinstance(node.exc, ast.Call) else node.exc
    return target.id if isinstance(target, ast.Name) else None


def _base_names(node: ast.ClassDef) -> list[str]:
    names = []
    for base in node.bases:
        if isinstance(base, ast.Name):
            names.append(base.id)
        elif isinstance(base, ast.Attribute):
            names.append(base.attr)
    return names


def _is_exception_class(node: ast.ClassDef) -> bool:
    family = set(exception.__all__) | BUILTIN_ERRORS
    return any(name in family or name.endswith(("Error", "Warning")) for name in _base_names(node))


def test_no_plain_builtin_raise_outside_the_allowlist() -> None:
    found = {
        (path, name, node.lineno)
        for path, tree in _sources()
        for node in ast.walk(tree)
        if isinstance(node, ast.Raise) and node.exc is not None
        if (name := _raised_name(node)) in BUILTIN_ERRORS
    }
    unexplained = sorted(f for f in found if (f[0], f[1]) not in RAISE_ALLOWED)
    assert unexplained == [], "raise one of collabassess.exception's classes instead"
    # Every allowance is still used: a stale one would hide a new raise there.
    assert {(path, name) for path, name, _ in found} == set(RAISE_ALLOWED)


def test_every_exception_class_lives_in_exception_py() -> None:
    defined = {
        (path, node.name)
        for path, tree in _sources()
        if path != "exception.py"
        for node in ast.walk(tree)
        if isinstance(node, ast.ClassDef) and _is_exception_class(node)
    }
    assert defined == set(CLASS_ALLOWED)


def test_the_walk_sees_a_plain_raise_and_a_stray_class() -> None:
    # The checks above can fail: on code with the defects, the same helpers find them.
    tree = ast.parse("class Oops(ValueError):\n    pass\n\nraise TypeError('x')\n")
    raises = [n for n in ast.walk(tree) if isinstance(n, ast.Raise)]
    classes = [n for n in ast.walk(tree) if isinstance(n, ast.ClassDef)]
    assert [_raised_name(r) for r in raises] == ["TypeError"]
    assert [_is_exception_class(c) for c in classes] == [True]


def _family() -> list[type[BaseException]]:
    return [
        member
        for _, member in inspect.getmembers(exception, inspect.isclass)
        if issubclass(member, BaseException) and member.__module__ == exception.__name__
    ]


def test_every_class_of_the_module_is_exported_and_in_one_of_two_families() -> None:
    family = _family()
    assert {c.__name__ for c in family} == set(exception.__all__)
    for member in family:
        assert issubclass(member, CollabassessError | CollabassessWarning), member
    assert issubclass(NumericalWarning, CollabassessWarning)
    assert issubclass(CollabassessWarning, UserWarning)


def test_the_moved_classes_are_the_same_objects_where_they_were() -> None:
    from collabassess.analysis.design import DesignError
    from collabassess.cli.errors import UsageProblem
    from collabassess.fileio import OutputExists, OutputRefused

    assert DesignError is exception.DesignError and UsageProblem is exception.UsageProblem
    assert (OutputExists, OutputRefused) == (exception.OutputExists, exception.OutputRefused)


def _example(cls: type[BaseException]) -> BaseException:
    """An instance of ``cls``, built from its own ``__init__``'s parameters."""
    if issubclass(cls, Warning):
        return cls("a warning")
    parameters = list(inspect.signature(cls.__init__).parameters.values())[1:]
    positional = [
        p for p in parameters if p.kind is p.POSITIONAL_OR_KEYWORD and p.default is p.empty
    ]
    if [p.name for p in positional] == ["diagnostics"]:
        return cls([])  # type: ignore[call-arg]
    values = {"row": 3, "limit": 7, "path": ("a", 0)}
    args = [values.get(p.name, f"<{p.name}>") for p in positional]
    return cls(*args) if args else cls("a message", parameter="max_states")  # type: ignore[call-arg]


@pytest.mark.parametrize("cls", _family(), ids=lambda c: c.__name__)
def test_every_error_pickles_with_its_attributes(cls: type[BaseException]) -> None:
    # A worker process's error reaches the parent by pickle; the default would call
    # cls(*args), which fails for an __init__ that takes more than the message.
    error = _example(cls)
    again = pickle.loads(pickle.dumps(error))
    assert type(again) is cls and str(again) == str(error)
    assert vars(again) == vars(error)


def test_value_and_type_errors_stay_catchable_as_such() -> None:
    from collabassess.levels import parse_variant_text
    from collabassess.parallel import LocalRunner
    from collabassess.units import parse_duration

    for call in (lambda: parse_duration("soon"), lambda: parse_variant_text("SA")):
        with pytest.raises(ValueError):
            call()
    with pytest.raises(ParameterError) as caught:
        LocalRunner(0)
    assert caught.value.parameter == "jobs" and "jobs=0" in str(caught.value)
    assert issubclass(ParameterTypeError, TypeError) and issubclass(ChainError, ValueError)


def test_no_warning_is_issued_outside_the_family() -> None:
    # Every warnings.warn in the package names a CollabassessWarning class.
    family = {c.__name__ for c in _family() if issubclass(c, Warning)}
    for path, tree in _sources():
        for node in ast.walk(tree):
            if not (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)):
                continue
            if node.func.attr != "warn" or not node.args:
                continue
            category = node.args[1] if len(node.args) > 1 else None
            keyword = next((k.value for k in node.keywords if k.arg == "category"), None)
            named = category or keyword
            assert isinstance(named, ast.Name), (path, node.lineno)
            if path == "parallel.py" and named.id == "category":
                continue  # a worker's warning raised again here, in the category it had
            assert named.id in family, (path, node.lineno)


def test_a_collabassess_warning_is_a_user_warning_that_filters_can_silence() -> None:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("ignore", CollabassessWarning)
        warnings.warn("quiet", NumericalWarning, stacklevel=1)
    assert caught == []


def test_each_former_plain_raise_is_now_its_family_class() -> None:
    import pandas as pd

    from collabassess.data.table import source_of
    from collabassess.exception import LimitError, SelectionError
    from collabassess.plan.variants import MAX_FACTORS, select_variants, variant_matrix
    from collabassess.report.jsonout import stamped
    from collabassess.streaming import BestRows
    from collabassess.units import parse_duration

    with pytest.raises(LimitError, match="at most 24"):
        variant_matrix(25)
    with pytest.raises(LimitError, match=f"at most {MAX_FACTORS}"):
        select_variants(tuple(f"S{i}" for i in range(MAX_FACTORS + 1)), None)
    with pytest.raises(ParameterError, match="envelope") as envelope:
        stamped("ttest", {"format": "mine"})
    assert envelope.value.parameter == "body"
    with pytest.raises(ParameterError) as rows:
        BestRows(0)
    assert rows.value.parameter == "size"
    with pytest.raises(ParameterTypeError, match="read_table"):
        source_of(pd.DataFrame())
    with pytest.raises(ParameterError, match="finite and > 0"):
        parse_duration("0s")
    assert issubclass(SelectionError, ParameterError)


def test_a_variant_the_evaluation_lacks_is_a_selection_error() -> None:
    from collabassess.engine.check import load_spec
    from collabassess.engine.evaluate import evaluate_spec
    from collabassess.engine.verdict import locate_variant
    from collabassess.exception import SelectionError

    evaluation = evaluate_spec(load_spec(SPECS / "pih.yaml"))
    plan = evaluation.plans[0]
    with pytest.raises(SelectionError, match="is not in the evaluation") as caught:
        locate_variant(evaluation, plan.plan_id + "-missing", {})
    assert caught.value.parameter == "variant"


def test_a_validator_value_error_becomes_a_located_spec_finding() -> None:
    # Why models.py keeps its plain ValueError: pydantic reports it as a finding.
    from collabassess.engine.check import load_spec_text
    from collabassess.exception import SpecInvalid

    text = (SPECS / "pih.yaml").read_text()
    first_time = next(line for line in text.splitlines() if "time:" in line)
    broken = text.replace(first_time, first_time.split("time:")[0] + "time: 1.0e-300}", 1)
    with pytest.raises(SpecInvalid) as caught:
        load_spec_text(broken, "pih.yaml")
    assert any("below" in d.message and d.line for d in caught.value.diagnostics)
