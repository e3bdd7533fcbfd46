"""The ``collabassess`` command line: one thin module per command."""

from __future__ import annotations

from typing import Annotated

import typer

from collabassess import __version__

app = typer.Typer(
    name="collabassess",
    help="Task-level performance assessment of collaborative robot systems: "
         "task plans -> CTMC -> Average Product Rate, economics and cross-analysis.",
    no_args_is_help=True,
    add_completion=True,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
)


def _version(value: bool) -> None:
    if value:
        typer.echo(f"collabassess {__version__}")
        raise typer.Exit(0)


@app.callback()
def _root(
    version: Annotated[bool, typer.Option("--version", callback=_version, is_eager=True,
                                          help="Print the version and exit.")] = False,
) -> None:
    """collabassess: decide between robot configurations with numbers."""


def _register() -> None:
    from collabassess.cli import (
        anova_cmd,
        compare_cmd,
        evaluate_cmd,
        export_cmd,
        schema_cmd,
        ttest_cmd,
        validate_cmd,
        whatif_cmd,
    )

    for module in (validate_cmd, evaluate_cmd, whatif_cmd, anova_cmd, ttest_cmd, compare_cmd,
                   export_cmd, schema_cmd):
        module.register(app)


_register()


def main() -> None:
    app()
