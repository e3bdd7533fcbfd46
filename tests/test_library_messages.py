"""The library speaks in its own keywords; the command line shows the user's flags.

A library error names the argument at fault by the keyword a Python caller
passes (``input_draws``, ``levels='A=...'``, ``force=True``) and sets
``parameter``; ``collabassess.cli.errors`` writes those keywords as the
flags the user typed.  The walk below reads every string constant of the
core library (everything outside ``cli/`` and ``report/``; docstrings
skipped) and fails on a real flag of the command line, unless the allowlist
names the module and flag with its reason.  The flags are taken from the
typer app itself, so a new option is covered without editing this file.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

import collabassess
from tests.conftest import SPECS, run_cli
from tests.test_data_cv import SPEC as CV_SPEC
from tests.test_data_cv import SPREAD, _rows, _write

PACKAGE = Path(collabassess.__file__).parent
#: The layers that talk to a command-line user, where flags belong.
COMMAND_LINE_LAYERS = ("cli/", "report/")
FLAG = re.compile(r"(?<![\w-])(--[a-z][a-z0-9-]*)")

_SPEC_HINT = (
    "a spec finding's hint, advice to the user of another command (validate tells how "
    "to run evaluate): it is no error of the call that raised it"
)
#: (module, flag) -> why that string keeps the flag.
ALLOWED = {
    ("engine/check.py", "--semantics"): _SPEC_HINT,
    ("plan/warnings.py", "--semantics"): _SPEC_HINT,
    ("engine/refusals.py", "--semantics"): _SPEC_HINT,
    ("engine/refusals.py", "--where"): _SPEC_HINT,
    ("engine/refusals.py", "--scheduler"): _SPEC_HINT,
    ("analysis/compare.py", "--data"): "advice to run another command (evaluate --data)",
    ("analysis/compare.py", "--save-draws"): "advice to run another command (evaluate)",
    ("analysis/study.py", "--top"): "advice to sweep with another command (evaluate --top)",
    ("analysis/design.py", "--levels"): "a note of the result (how a factor was read), no error",
    ("analysis/design.py", "--categorical"): "a note of the result, no error",
    ("analysis/design.py", "--continuous"): "a note of the result, no error",
    ("taskspec/models.py", "--input-draws"): (
        "a field description of the spec's JSON schema, written for the spec's author"
    ),
}


def _command_line_flags() -> set[str]:
    import typer

    from collabassess.cli.app import app

    flags: set[str] = set()

    def walk(command: object) -> None:
        for param in getattr(command, "params", []):
            flags.update(o for o in [*param.opts, *param.secondary_opts] if o.startswith("--"))
        for sub in getattr(command, "commands", {}).values():
            walk(sub)

    walk(typer.main.get_command(app))
    return flags - {"--help"}


def _docstrings(tree: ast.Module) -> set[int]:
    owners = (ast.Module, ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)
    return {
        id(node.body[0].value)
        for node in ast.walk(tree)
        if isinstance(node, owners) and node.body
        if isinstance(node.body[0], ast.Expr) and isinstance(node.body[0].value, ast.Constant)
    }


def _flags_in(source: str, flags: set[str]) -> set[tuple[str, int]]:
    """Each (flag, line) a string constant of ``source`` names, docstrings left out."""
    tree = ast.parse(source)
    docs = _docstrings(tree)
    return {
        (flag, node.lineno)
        for node in ast.walk(tree)
        if isinstance(node, ast.Constant) and isinstance(node.value, str) and id(node) not in docs
        for flag in FLAG.findall(node.value)
        if flag in flags
    }


def _library_flags() -> set[tuple[str, str, int]]:
    flags = _command_line_flags()
    return {
        (path.relative_to(PACKAGE).as_posix(), flag, line)
        for path in sorted(PACKAGE.rglob("*.py"))
        if not path.relative_to(PACKAGE).as_posix().startswith(COMMAND_LINE_LAYERS)
        for flag, line in _flags_in(path.read_text(encoding="utf-8"), flags)
    }


def test_the_flags_come_from_every_command_of_the_app() -> None:
    flags = _command_line_flags()
    # A flag of evaluate, of anova, of a subcommand of simulate, of report.
    assert {"--input-draws", "--levels", "--replicates", "--ttest", "--force"} <= flags


def test_no_library_message_names_a_command_line_flag() -> None:
    found = _library_flags()
    unexplained = sorted(f for f in found if (f[0], f[1]) not in ALLOWED)
    assert unexplained == [], "name the library keyword and set parameter= instead"
    # Every allowance is still used: a stale one would hide a new flag there.
    assert {(path, flag) for path, flag, _ in found} == set(ALLOWED)


def test_the_walk_finds_a_flag_in_a_message_and_skips_docstrings() -> None:
    source = (
        '"""Run with --force."""\n\ndef f():\n    """--levels"""\n    raise E("pass --force")\n'
    )
    assert _flags_in(source, {"--force", "--levels"}) == {("--force", 5)}


def _factorial_csv(tmp_path: Path) -> Path:
    rows = [
        f"{a},{b},{10 + i + 3 * (a == 'hi')}"
        for i, (a, b) in enumerate([("lo", "lo"), ("hi", "lo"), ("lo", "hi"), ("hi", "hi")] * 2)
    ]
    path = tmp_path / "runs.csv"
    path.write_text("A,B,y\n" + "\n".join(rows) + "\n")
    return path


ANOVA = "anova {csv} --factors A,B --response y"
WHATIF = "whatif {specs}/pih.yaml -t RD-T1 --subplan SP1"
#: (id, command line, what stderr says, the keyword it must not show); {csv}, {tmp}, {specs}.
FLAGGED = [
    ("input-draws", "evaluate {specs}/kitting-ranges.yaml --input-draws 0",
     "--input-draws 0 must be at least 1", "input_draws"),
    ("ranges", "evaluate {specs}/pih.yaml --input-draws 10",
     "--input-draws needs inputs given as ranges", "input_draws"),
    ("levels", f"{ANOVA} --levels A=1", "--levels A=1: write FACTOR=LOW:HIGH", "levels="),
    ("categorical", f"{ANOVA} --categorical X",
     "--categorical X names a column that is not one of --factors A,B", "categorical="),
    ("where", f"{ANOVA} --where nothing", "cannot read --where nothing", "where="),
    ("where-column", f"{ANOVA} --where Z=1", "--where Z=1 names 'Z', which is not a column",
     "where="),
    ("round", f"{ANOVA} --round 30", "--round 30: give 0 to 15 decimals", "round_digits"),
    ("replicates", "simulate pih --replicates 1 -o {tmp}/pih", "--replicates 1 must be at least 2",
     "replicates="),
    ("jobs", "simulate pih --jobs 0 -o {tmp}/pih", "--jobs 0 must be at least 1", "jobs="),
    ("success", f"{WHATIF} --success 1.5", "error: --success 1.5 must lie in [0, 1]\n",
     "success_new"),
    ("max-delta", f"{WHATIF} --success 1 --max-delta -1", "error: --max-delta -1.0 must be > 0 s\n",
     "max_delta"),
    ("terms", f"{ANOVA} --terms A,X",
     "error: --terms A,X names 'X', which is not one of the factors A, B\n", "terms="),
]  # fmt: skip


@pytest.mark.parametrize(
    ("line", "said", "keyword"), [c[1:] for c in FLAGGED], ids=[c[0] for c in FLAGGED]
)
def test_the_command_line_still_prints_the_flag(
    tmp_path: Path, line: str, said: str, keyword: str
) -> None:
    csv = _factorial_csv(tmp_path)
    result = run_cli(*line.format(csv=csv, tmp=tmp_path, specs=SPECS).split())
    assert result.returncode == 2, result.stderr
    assert said in result.stderr and keyword not in result.stderr, result.stderr
    assert "Traceback" not in result.stderr


def test_an_unreplicated_model_of_every_term_is_refused_by_keyword() -> None:
    import numpy as np

    from collabassess.analysis.anova import factorial_anova
    from collabassess.exception import AnalysisError

    levels = np.array([[0, 0], [1, 0], [0, 1], [1, 1]], dtype=bool)
    with pytest.raises(AnalysisError) as refused:
        factorial_anova(
            np.array([1.0, 2.0, 3.0, 5.0]), levels, ["A", "B"], terms=[("A",), ("B",), ("A", "B")]
        )
    assert refused.value.parameter == "terms"
    assert str(refused.value).endswith(
        "leave at least one term out of terms='...' (it is pooled as error)"
    )


def test_the_deterministic_column_hint_shows_the_flags(tmp_path: Path) -> None:
    data = _write(tmp_path / "r.csv", _rows(SPREAD | {"A4": 0.0}))
    result = run_cli("evaluate", str(CV_SPEC), "--data", str(data), "--semantics", "concurrent")
    assert result.returncode == 2, result.stderr
    assert (
        "hint: fix every cv with --cv ..., record the times at their real resolution, "
        "or evaluate with --semantics thesis\n"
    ) in result.stderr
    assert "semantics=" not in result.stderr and "cv=" not in result.stderr


def test_an_existing_output_asks_for_force(tmp_path: Path) -> None:
    target = tmp_path / "out.json"
    target.write_text("mine")
    result = run_cli("evaluate", str(SPECS / "pih.yaml"), "-f", "json", "-o", str(target))
    assert result.returncode == 2, result.stderr
    assert "exists; pass --force to overwrite it" in result.stderr
    assert "force=True" not in result.stderr and target.read_text() == "mine"


def test_a_csv_finding_shows_assignments_as_flags_and_columns_as_written() -> None:
    from collabassess.cli.errors import as_flags

    hint = (
        "analyse each group apart with by='COLUMN' (for example by='task_plan'), or keep "
        "the rows that have the factor with where='COLUMN=VALUE'; column task_plan"
    )
    assert as_flags(hint, bare=False) == (
        "analyse each group apart with --by COLUMN (for example --by task_plan), or keep "
        "the rows that have the factor with --where COLUMN=VALUE; column task_plan"
    )
    # The same text through the full rewrite would turn the column into a flag.
    assert "--task-plan" in as_flags(hint)


def test_a_keyword_inside_a_path_stays_part_of_the_path() -> None:
    from collabassess.cli.errors import as_flags

    message = "/runs/max_states/task_plan.json exists; pass force=True to overwrite it"
    assert (
        as_flags(message) == "/runs/max_states/task_plan.json exists; pass --force to overwrite it"
    )


def test_the_simulation_counts_are_the_library_s_to_check_before_it_connects() -> None:
    from collabassess.cases.pih.run import simulate_runs
    from collabassess.exception import ParameterError

    # An unsupported scheduler would be refused on connecting: the counts come first.
    for replicates, jobs, said in ((1, 1, "replicates=1"), (2, 0, "jobs=0")):
        with pytest.raises(ParameterError, match=said) as caught:
            simulate_runs(7, replicates, jobs, scheduler="ucx://127.0.0.1:1")
        assert caught.value.parameter == said.split("=")[0]


def test_input_draws_are_refused_before_the_first_evaluation(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import numpy as np

    from collabassess.engine import inputs
    from collabassess.engine.check import load_spec
    from collabassess.exception import AnalysisError

    def no_work(*_: object, **__: object) -> None:
        raise AssertionError("evaluated before the draws were checked")

    monkeypatch.setattr(inputs, "_evaluator", no_work)
    spec = load_spec(SPECS / "kitting-ranges.yaml")
    with pytest.raises(AnalysisError, match="input_draws=0 must be at least 1") as caught:
        inputs.input_uncertainty(spec, 0, rng=np.random.default_rng(1))
    assert caught.value.parameter == "input_draws"


def test_a_keyword_inside_a_quoted_value_stays_the_users_text(tmp_path: Path) -> None:
    """``where='subplan=SP1'`` reads ``--where subplan=SP1``, and that command works.

    The keywords were rewritten one after another, so ``subplan=`` inside the
    value became ``--subplan SP1``, which ``--where`` refuses.
    """
    table = tmp_path / "sp.csv"
    rows = [
        f"E{e},{k},SP{s},{1 + e + s + 0.1 * k}" for e in (1, 2) for s in (1, 2) for k in range(3)
    ]
    table.write_text("experiment,replicate,subplan,time\n" + "\n".join(rows) + "\n")
    args = ["ttest", str(table), "--response", "time", "--group", "experiment"]
    args += ["--a", "E1", "--b", "E2"]
    pooled = run_cli(*args)
    assert pooled.returncode == 2, pooled.stderr
    assert "keep one with --where subplan=SP1, or pass --pool" in pooled.stderr
    kept = run_cli(*args, "--where", "subplan=SP1")
    assert kept.returncode == 0, kept.stderr
