"""Commands built on demand make the same command line as every command built at once.

``collabassess.cli.app`` imports a command's module only when the command is
asked for.  The oracle here is the eager construction: one Typer app with
every module's ``register`` called up front, the way the app was built before.
"""

from __future__ import annotations

import importlib
from pathlib import Path

import pytest
import typer
from typer.testing import CliRunner

from collabassess.cli import app as cli_app
from tests.test_startup import _run_in_process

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


@pytest.mark.parametrize(
    "line",
    [
        "collabassess ",
        "collabassess ev",
        "collabassess --",
        "collabassess simulate ",
        "collabassess simulate p",
        "collabassess evaluate --ta",
        "collabassess simulate pih --",
    ],
)
def test_completion_offers_what_the_eager_app_offers(line: str) -> None:
    env = ENV | {
        "_COLLABASSESS_COMPLETE": "complete_bash",
        "COMP_WORDS": line,
        "COMP_CWORD": str(len(line.split(" ")) - 1),
    }
    lazy, eager = (
        CliRunner().invoke(application, [], prog_name="collabassess", env=env)
        for application in (cli_app.app, EAGER)
    )
    assert lazy.stdout.split() and (lazy.exit_code, lazy.stdout) == (eager.exit_code, eager.stdout)


def test_a_command_builds_only_its_own_module() -> None:
    out, loaded = _run_in_process(["ttest", "--help"])
    assert "Usage: collabassess ttest" in out
    assert sorted(m for m in loaded if m.endswith("_cmd")) == ["collabassess.cli.ttest_cmd"]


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


def test_a_broken_command_module_fails_loudly_not_as_no_such_command(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import collabassess.cli.ttest_cmd as ttest_cmd

    def broken(app: typer.Typer) -> None:
        raise KeyError("a bug while registering")

    monkeypatch.setattr(ttest_cmd, "register", broken)
    result = CliRunner().invoke(cli_app.app, ["ttest", "--help"], prog_name="collabassess")
    assert isinstance(result.exception, KeyError) and "No such command" not in result.output


def test_commands_registered_on_the_group_itself_are_kept() -> None:
    extended = typer.Typer(cls=cli_app._LazyGroup)
    extended.callback()(cli_app._root)
    extended.command("extra")(lambda: typer.echo("extra ran"))
    assert _outcome(extended, ["extra"]) == (0, "extra ran\n", "")
    assert _outcome(extended, ["schema", "--help"])[0] == 0


def test_removing_an_unknown_command_is_a_key_error() -> None:
    commands = typer.main.get_command(cli_app.app).commands  # type: ignore[attr-defined]
    with pytest.raises(KeyError):
        del commands["no-such-command"]
