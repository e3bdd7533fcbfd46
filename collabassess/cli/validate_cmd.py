"""``collabassess validate SPEC...``: schema and semantic checks for editors and CI."""

from __future__ import annotations

import sys
from enum import StrEnum
from pathlib import Path
from typing import Annotated

import typer

from collabassess.cli.errors import EXIT_FINDINGS, EXIT_OK, EXIT_UNUSABLE, run_command
from collabassess.cli.options import IgnoreOption, StrictOption, without_ignored
from collabassess.diagnostics import Severity

__all__ = ["DiagnosticFormat", "register", "validate"]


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
    raise typer.Exit(
        run_command(lambda: _validate(specs, output_format.value, quiet, strict, ignore or []))
    )


def _validate(
    specs: list[Path], output_format: str, quiet: bool, strict: bool, ignore: list[str]
) -> int:
    from collabassess.engine.check import spec_files, validate_files
    from collabassess.report.diagnostics import DIAGNOSTIC_RENDERERS, render_text

    files = spec_files(specs)
    outcome = validate_files(files)
    findings = without_ignored(outcome.diagnostics, ignore)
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
