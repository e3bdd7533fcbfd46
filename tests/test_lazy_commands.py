"""Commands built on demand make the same command line as every command built at once.

``collabassess.cli.app`` imports a command's module only when the command is
asked for.  The oracle here is the eager construction: one Typer app with
every module's ``register`` called up front, the way the app was built before.
"""

from __future__ import annotations

import importlib
import subprocess
import sys
from pathlib import Path

import pytest
import typer
from typer.testing import CliRunner

from collabassess.cli import app as cli_app

ROOT = Path(__file__).resolve().parents[1]
ENV = {"COLUMNS": "100", "NO_COLOR": "1", "TERM": "dumb"}


def _eager_app() -> typer.Typer:
    eager = typer.Typer(
        name="collabassess",
        help=cli_app.app.info.help,
        no_args_is_help=True,
        add_completion=True,
        context_settings={"help_option_names": ["-h", "--help"]},
        pretty_exceptions_enable=False,
        rich_markup_mode=None,
    )
    eager.callback()(cli_app._root)
    for module in cli_app.COMMAND_MODULES.values():
        importlib.import_module(f"collabassess.cli.{module}").register(eager)
    return eager


def _outcome(application: typer.Typer, argv: list[str]) -> tuple[int, str, str]:
    result = CliRunner().invoke(application, argv, prog_name="collabassess", env=ENV)
    return result.exit_code, result.stdout, result.stderr


EAGER = _eager_app()


def test_the_table_names_every_command_module_once() -> None:
    modules = sorted(p.stem for p in (ROOT / "collabassess" / "cli").glob("*_cmd.py"))
    assert sorted(cli_app.COMMAND_MODULES.values()) == modules
    eager_names = list(typer.main.get_command(EAGER).commands)  # type: ignore[attr-defined]
    assert list(cli_app.COMMAND_MODULES) == eager_names  # the same --help order


@pytest.mark.parametrize("name", [None, *cli_app.command_names()])
def test_every_help_text_is_the_eager_one(name: str | None) -> None:
    argv = [*(name.split() if name else []), "--help"]
    assert _outcome(cli_app.app, argv) == _outcome(EAGER, argv)


@pytest.mark.parametrize(
    "argv",
    [
        [],
        ["evalute"],
        ["--version"],
        ["evaluate", "--no-such-flag"],
        ["simulate"],
        ["simulate", "pih", "--replicates", "0"],
        ["ttest", "--stats", "1,2,3", "--stats", "2,2,3"],
        ["validate", "no/such/file.yaml"],
    ],
)
def test_usage_errors_and_answers_are_the_eager_ones(argv: list[str]) -> None:
    assert _outcome(cli_app.app, argv) == _outcome(EAGER, argv)


def test_a_command_builds_only_its_own_module() -> None:
    probe = (
        "import sys\n"
        "from collabassess.cli.app import main\n"
        "sys.argv = ['collabassess', 'ttest', '--help']\n"
        "try:\n"
        "    main()\n"
        "except SystemExit:\n"
        "    pass\n"
        "print('built:', *(m for m in sys.modules if m.endswith('_cmd')), file=sys.stderr)\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", probe], cwd=ROOT, capture_output=True, text=True, check=True
    )
    assert "Usage: collabassess ttest" in done.stdout
    assert done.stderr.splitlines()[-1] == "built: collabassess.cli.ttest_cmd"


def test_a_command_is_built_once_and_its_replacement_kept() -> None:
    group = typer.main.get_command(cli_app.app)
    commands = group.commands  # type: ignore[attr-defined]
    first = commands["schema"]
    assert commands["schema"] is first and "schema" in commands and "nothing" not in commands
    assert commands.get("nothing") is None and len(commands) == len(cli_app.COMMAND_MODULES)
    commands["extra"] = first
    assert list(commands)[-1] == "extra" and commands["extra"] is first
    del commands["extra"]
    assert "extra" not in commands and len(commands) == len(cli_app.COMMAND_MODULES)
