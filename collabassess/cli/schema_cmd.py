"""``collabassess schema [KIND]``: the JSON Schema of the spec format or of an output."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Annotated

import typer

from collabassess.cli.errors import EXIT_OK, UsageProblem, run_command
from collabassess.cli.options import ForceOption, OutputFileOption, QuietOption
from collabassess.cli.output import emit

__all__ = [
    "SPEC_KIND",
    "SchemaRequest",
    "register",
    "run_schema",
    "schema",
    "schema_kinds",
]

#: The kind naming the spec format itself (the default).
SPEC_KIND = "spec"


def schema_kinds() -> list[str]:
    """``spec`` and every kind of JSON output, in the order of docs/json.md."""
    from collabassess.report.schemas import OUTPUT_KINDS

    return [SPEC_KIND, *OUTPUT_KINDS]


def _complete_kind(incomplete: str) -> list[str]:
    return [k for k in schema_kinds() if k.startswith(incomplete)]


def schema(
    kind: Annotated[
        str,
        typer.Argument(
            metavar="[KIND]",
            help="spec (the spec format), or the kind of a JSON output: validate, evaluate, "
            "evaluate-data, whatif, whatif-strategy, whatif-action, ttest, anova, anova-by, "
            'compare, report, simulate-pih, simulate-masking, trials (its document\'s "format" '
            "is collabassess/KIND).",
            autocompletion=_complete_kind,
        ),
    ] = SPEC_KIND,
    output: OutputFileOption = None,
    force: ForceOption = False,
    quiet: QuietOption = False,
) -> None:
    """Print the JSON Schema (draft 2020-12) of spec format v1, or of an output's JSON."""
    request = SchemaRequest(kind=kind, output=output, force=force, quiet=quiet)
    raise typer.Exit(run_schema(request))


@dataclass(frozen=True, kw_only=True)
class SchemaRequest:
    """What ``schema`` was asked: one field per option, the command line's defaults."""

    kind: str = SPEC_KIND
    output: Path | None = None
    force: bool = False
    quiet: bool = False


def run_schema(request: SchemaRequest) -> int:
    """Run ``schema`` as asked; the exit code (errors are reported on stderr).

    Parameters
    ----------
    request : SchemaRequest
        The options, by keyword.

    Returns
    -------
    int
        0 on success, 2 for an unknown kind or an unusable output.
    """
    return run_command(lambda: _schema(request))


def _schema(request: SchemaRequest) -> int:
    from collabassess.report.schemas import output_schema_text
    from collabassess.taskspec.schema import spec_json_schema_text

    kind = request.kind
    if kind not in schema_kinds():
        raise UsageProblem(f"schema: unknown kind {kind!r}; one of {', '.join(schema_kinds())}")
    text = spec_json_schema_text() if kind == SPEC_KIND else output_schema_text(kind)
    emit(text, request.output, force=request.force, quiet=request.quiet)
    return EXIT_OK


def register(app: typer.Typer) -> None:
    """Add the command to the app."""
    app.command("schema", short_help="The JSON Schema of the spec format or of an output.")(schema)
