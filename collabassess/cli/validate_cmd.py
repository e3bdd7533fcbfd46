"""``collabassess validate SPEC...``: schema and semantic checks for editors and CI."""

from __future__ import annotations

import sys
from dataclasses import dataclass
from enum import StrEnum
from pathlib import Path
from typing import Annotated

import typer

from collabassess.cli.errors import EXIT_FINDINGS, EXIT_OK, EXIT_UNUSABLE, run_command
from collabassess.cli.options import IgnoreOption, StrictOption, without_ignored
from collabassess.diagnostics import Severity

__all__ = [
    "DiagnosticFormat",
    "ValidateRequest",
    "register",
    "run_validate",
    "validate",
]


class DiagnosticFormat(StrEnum):
    """Output formats of ``validate``."""

    text = "text"
    json = "json"
    github = "github"


def validate(
    specs: Annotated[
        list[Path],
        typer.Argument(
            metavar="SPEC_OR_FOLDER...",
            help="Spec files, or folders to search for *.yaml / *.yml specs.",
        ),
    ],
    output_format: Annotated[
        DiagnosticFormat,
        typer.Option(
            "--format", "-f", help="text, json, or github (workflow-command annotations)."
        ),
    ] = DiagnosticFormat.text,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="Print findings only.")] = False,
    strict: StrictOption = False,
    ignore: IgnoreOption = None,
) -> None:
    """Check specs: exit 0 when valid (warnings allowed), 1 on errors, 2 when unusable."""
    request = ValidateRequest(
        specs=tuple(specs),
        output_format=output_format.value,
        quiet=quiet,
        strict=strict,
        ignore=tuple(ignore or ()),
    )
    raise typer.Exit(run_validate(request))


@dataclass(frozen=True, kw_only=True)
class ValidateRequest:
    """What ``validate`` was asked: one field per option, the command line's defaults."""

    specs: tuple[Path, ...]
    output_format: str = "text"
    quiet: bool = False
    strict: bool = False
    ignore: tuple[str, ...] = ()


def run_validate(request: ValidateRequest) -> int:
    """Run ``validate`` as asked; the exit code (findings are printed on stdout).

    Parameters
    ----------
    request : ValidateRequest
        The options, by keyword.

    Returns
    -------
    int
        0 when valid (warnings allowed unless ``strict``), 1 on findings, 2 when unusable.
    """
    return run_command(lambda: _validate(request))


def _validate(request: ValidateRequest) -> int:
    from collabassess.api import spec_files, validate_files
    from collabassess.report.diagnostics import DIAGNOSTIC_RENDERERS, render_text

    output_format, quiet, strict = request.output_format, request.quiet, request.strict
    files = spec_files(list(request.specs))
    outcome = validate_files(files)
    findings = without_ignored(outcome.diagnostics, request.ignore)
    checked = [str(p) for p in files]
    text = DIAGNOSTIC_RENDERERS[output_format](findings, checked)
    if output_format == "text":
        from collabassess.cli.terminal import diagnostic_line

        text = render_text(findings, checked, lambda d: diagnostic_line(d, sys.stdout))
        if quiet:
            text = "".join(diagnostic_line(d, sys.stdout) + "\n" for d in findings)
    sys.stdout.write(text)
    if outcome.unusable:
        return EXIT_UNUSABLE
    if any(d.severity is Severity.ERROR for d in findings) or (
        strict and any(d.severity is Severity.WARNING for d in findings)
    ):
        return EXIT_FINDINGS
    return EXIT_OK


def register(app: typer.Typer) -> None:
    """Add the command to the app."""
    app.command("validate", short_help="Check specs (files or folders) for errors and warnings.")(
        validate
    )
