"""``collabassess compare``: group means, percent differences and dominance of the best rows."""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum
from pathlib import Path
from typing import Annotated

import typer

from collabassess.cli.completion import complete_column
from collabassess.cli.errors import EXIT_OK, UsageProblem, run_command
from collabassess.cli.options import (
    ForceOption,
    OutputFileOption,
    QuietOption,
    ResponseOption,
    TextOrJson,
    TextOrJsonOption,
    WhereOption,
)
from collabassess.cli.output import check_output, emit_result

__all__ = ["CompareRequest", "GroupValue", "compare", "register", "run_compare"]


class GroupValue(StrEnum):
    """``--group-value``: a group's value in a bootstrap draw (analysis.compare.GROUP_VALUES)."""

    best = "best"
    mean = "mean"


def compare(
    csv: Annotated[
        Path, typer.Argument(metavar="CSV", help="CSV with one row per run or experiment.")
    ],
    by: Annotated[
        str,
        typer.Option(
            "--by",
            metavar="COLUMN",
            help="Column naming the groups.",
            autocompletion=complete_column,
        ),
    ],
    response: ResponseOption = "apr",
    where: WhereOption = None,
    reference: Annotated[
        str | None,
        typer.Option(
            "--reference",
            metavar="GROUP",
            help="Group the others are compared with (default: the first).",
        ),
    ] = None,
    cost_ratio: Annotated[
        float | None,
        typer.Option("--cost-ratio", help="How many times more the other groups cost."),
    ] = None,
    draws: Annotated[
        Path | None,
        typer.Option(
            "--draws-file",
            metavar="CSV",
            help="Bootstrap draws (evaluate --data --save-draws): P(best) per group and row.",
        ),
    ] = None,
    level: Annotated[
        float, typer.Option("--level", help="When is a winner clear (with --draws-file).")
    ] = 0.95,
    group_value: Annotated[
        GroupValue,
        typer.Option(
            "--group-value",
            help="With --draws-file, a group's value in a draw: its best row's (which group "
            "holds the best experiment) or its rows' mean (which group is better on average: "
            "for a factor's levels with replicated experiments).",
        ),
    ] = GroupValue.best,
    output_format: TextOrJsonOption = TextOrJson.text,
    output: OutputFileOption = None,
    force: ForceOption = False,
    quiet: QuietOption = False,
) -> None:
    """Compare groups: means, % difference to the reference, best rows and their ratio."""
    request = CompareRequest(
        csv=csv,
        by=by,
        response=response,
        where=tuple(where or ()),
        reference=reference,
        cost_ratio=cost_ratio,
        draws=draws,
        level=level,
        group_value=group_value,
        output_format=output_format,
        output=output,
        force=force,
        quiet=quiet,
    )
    raise typer.Exit(run_compare(request))


@dataclass(frozen=True, kw_only=True)
class CompareRequest:
    """What ``compare`` was asked: one field per option, the command line's defaults."""

    csv: Path
    by: str
    response: str = "apr"
    where: tuple[str, ...] = ()
    reference: str | None = None
    cost_ratio: float | None = None
    draws: Path | None = None
    level: float = 0.95
    group_value: GroupValue = GroupValue.best
    output_format: TextOrJson = TextOrJson.text
    output: Path | None = None
    force: bool = False
    quiet: bool = False


def _check_group_value(request: CompareRequest) -> None:
    if request.group_value is not GroupValue.best and request.draws is None:
        raise UsageProblem("--group-value is for the draws: add --draws-file CSV")


def run_compare(request: CompareRequest) -> int:
    """Run ``compare`` as asked; the exit code (errors are reported on stderr).

    Parameters
    ----------
    request : CompareRequest
        The options, by keyword.

    Returns
    -------
    int
        0 on success, 2 for unusable input.
    """
    return run_command(lambda: _compare(request))


def _compare(request: CompareRequest) -> int:
    check_output(request.output, force=request.force)  # a bad -o is refused before the work
    _check_group_value(request)
    from collabassess.analysis.from_csv import compare_table
    from collabassess.report.analysis import compare_text
    from collabassess.report.serialize import comparison_dict

    result = compare_table(
        request.csv,
        request.response,
        request.by,
        where=request.where,
        reference=request.reference,
        cost_ratio=request.cost_ratio,
        draws=request.draws,
        level=request.level,
        group_value=request.group_value.value,
    )
    emit_result(
        result,
        request.output_format is TextOrJson.json,
        compare_text,
        comparison_dict,
        request.output,
        kind="compare",
        force=request.force,
        quiet=request.quiet,
    )
    return EXIT_OK


def register(app: typer.Typer) -> None:
    """Add the command to the app."""
    app.command("compare", short_help="Compare groups: means, % differences, dominance.")(compare)
