"""``collabassess export``: the CTMC for PRISM/Storm, and diagrams of plans and chains."""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum
from pathlib import Path
from typing import Annotated

import typer

from collabassess.cli.errors import EXIT_OK, run_command
from collabassess.cli.options import (
    MAX_STATES,
    ChainFlags,
    CvOption,
    ForceOption,
    MaxStatesOption,
    OutputFileOption,
    QuietOption,
    Semantics,
    SemanticsOption,
    TaskPlanOption,
    VariantOption,
)
from collabassess.cli.output import check_output, emit

__all__ = [
    "ExportRequest",
    "ExportTarget",
    "GraphChoice",
    "export",
    "register",
    "run_export",
]


class ExportTarget(StrEnum):
    """What ``export`` writes."""

    prism = "prism"
    dot = "dot"
    mermaid = "mermaid"


class GraphChoice(StrEnum):
    """Which graph a diagram shows."""

    plan = "plan"
    chain = "chain"


def export(
    spec: Annotated[Path, typer.Argument(metavar="SPEC", help="Spec file.")],
    to: Annotated[ExportTarget, typer.Option("--to", help="prism, dot or mermaid.")],
    task_plan: TaskPlanOption = None,
    variant: VariantOption = None,
    graph: Annotated[
        GraphChoice,
        typer.Option("--graph", help="dot/mermaid: the task-plan graph or the CTMC."),
    ] = GraphChoice.plan,
    output: OutputFileOption = None,
    force: ForceOption = False,
    quiet: QuietOption = False,
    semantics: SemanticsOption = Semantics.thesis,
    cv: CvOption = None,
    max_states: MaxStatesOption = MAX_STATES,
) -> None:
    """Export one variant: PRISM ctmc with reward "products" (LRA = APR), DOT or Mermaid."""
    request = ExportRequest(
        spec=spec,
        to=to,
        task_plan=task_plan,
        variant=variant,
        graph=graph,
        output=output,
        force=force,
        quiet=quiet,
        semantics=semantics,
        cv=cv,
        max_states=max_states,
    )
    raise typer.Exit(run_export(request))


@dataclass(frozen=True, kw_only=True)
class ExportRequest(ChainFlags):
    """What ``export`` was asked: one field per option, the command line's defaults."""

    spec: Path
    to: ExportTarget
    task_plan: str | None = None
    variant: str | None = None
    graph: GraphChoice = GraphChoice.plan
    output: Path | None = None
    force: bool = False
    quiet: bool = False


def run_export(request: ExportRequest) -> int:
    """Run ``export`` as asked; the exit code (errors are reported on stderr).

    Parameters
    ----------
    request : ExportRequest
        The options, by keyword.

    Returns
    -------
    int
        0 on success, 2 for unusable input.
    """
    return run_command(lambda: _export(request))


def _export(request: ExportRequest) -> int:
    check_output(request.output, force=request.force)  # a bad -o is refused before the work
    from collabassess.api import export_variant

    options = request.options()
    text = export_variant(
        request.spec,
        request.to.value,
        task_plan=request.task_plan,
        variant=request.variant,
        graph=request.graph.value,
        options=options,
    )
    emit(text, request.output, force=request.force, quiet=request.quiet)
    return EXIT_OK


def register(app: typer.Typer) -> None:
    """Add the command to the app."""
    app.command("export", short_help="One variant as PRISM (for Storm), DOT or Mermaid.")(export)
