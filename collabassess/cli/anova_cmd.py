"""``collabassess anova``: 2^k factorial ANOVA on a response column."""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum
from pathlib import Path
from typing import Annotated

import typer

from collabassess.cli.completion import complete_column, complete_columns
from collabassess.cli.errors import EXIT_OK, run_command
from collabassess.cli.options import (
    AlphaOption,
    ForceOption,
    OutputFileOption,
    QuietOption,
    ResponseOption,
    WhereOption,
    not_stdout,
    said,
)
from collabassess.cli.output import check_output, emit
from collabassess.fileio import check_fill_folder

__all__ = ["AnovaFormat", "AnovaRequest", "anova", "register", "run_anova"]


class AnovaFormat(StrEnum):
    """Output formats of ``anova``."""

    text = "text"
    json = "json"
    markdown = "markdown"


def anova(
    csv: Annotated[
        Path,
        typer.Argument(
            metavar="CSV", help="CSV with one row per run (e.g. evaluate --data -f csv)."
        ),
    ],
    factors: Annotated[
        str,
        typer.Option(
            "--factors",
            metavar="A,B,...",
            help="Factor columns, e.g. SA,SB,SC.",
            autocompletion=complete_columns,
        ),
    ],
    response: ResponseOption = "apr",
    by: Annotated[
        str | None,
        typer.Option(
            "--by",
            metavar="COLUMN",
            help="One ANOVA per value of this column.",
            autocompletion=complete_column,
        ),
    ] = None,
    where: WhereOption = None,
    terms: Annotated[
        str | None,
        typer.Option(
            "--terms", metavar="A,B,A:B", help="Model terms; the others are pooled as error."
        ),
    ] = None,
    alpha: AlphaOption = 0.05,
    round_digits: Annotated[
        int | None,
        typer.Option(
            "--round",
            metavar="N",
            help="Round the response to N decimals first (published tables).",
        ),
    ] = None,
    plot: Annotated[
        Path | None,
        typer.Option(
            "--plot",
            metavar="FOLDER",
            help="Also write PNG plots into this folder (existing ones need --force).",
            callback=not_stdout,
        ),
    ] = None,
    block: Annotated[
        str | None,
        typer.Option(
            "--block",
            metavar="COLUMN",
            help="Block column: the block term enters first; terms confounded with it are "
            "reported, not estimated.",
        ),
    ] = None,
    levels: Annotated[
        list[str] | None,
        typer.Option(
            "--levels",
            metavar="FACTOR=LOW:HIGH",
            help="Which value is low and which high (repeatable); natural units welcome.",
        ),
    ] = None,
    ss_type: Annotated[
        int,
        typer.Option(
            "--ss-type",
            metavar="1|2|3",
            help="Sums of squares of unbalanced designs: 1 sequential, 2, 3 adjusted.",
        ),
    ] = 3,
    posthoc: Annotated[
        str | None,
        typer.Option(
            "--posthoc",
            metavar="tukey|dunnett",
            help="Tukey's HSD between the levels of each factor (or Dunnett's test against "
            "a control level), overall and within each level of the others, on the "
            "model's residual mean square and df.",
        ),
    ] = None,
    control: Annotated[
        list[str] | None,
        typer.Option(
            "--control",
            metavar="FACTOR=LEVEL",
            help="Dunnett's control level (repeatable); default the first level.",
        ),
    ] = None,
    categorical: Annotated[
        str | None,
        typer.Option(
            "--categorical",
            metavar="A,B",
            help="Read these factors as categorical (one level per value), even with two "
            "levels or three equally spaced numbers.",
        ),
    ] = None,
    continuous: Annotated[
        str | None,
        typer.Option(
            "--continuous",
            metavar="C",
            help="Read these numeric factors as one linear column, (value - midpoint) / "
            "half-range, whatever their number of levels.",
        ),
    ] = None,
    average_by: Annotated[
        str | None,
        typer.Option(
            "--average-by",
            metavar="COLUMN",
            help="Average subsamples (rows of one unit, named by this column) first.",
        ),
    ] = None,
    output_format: Annotated[
        AnovaFormat, typer.Option("--format", "-f", help="text, json or markdown.")
    ] = AnovaFormat.text,
    output: OutputFileOption = None,
    force: ForceOption = False,
    quiet: QuietOption = False,
) -> None:
    """Factorial ANOVA of a response (2^k, blocked, centre points, fractions, any levels).

    Balanced complete 2^k designs by contrasts; the others by least squares.
    A factor is two-level (with centre points where every factor of a run is
    at its midpoint), else categorical, unless --categorical/--continuous say.
    """
    request = AnovaRequest(
        csv=csv,
        factors=factors,
        response=response,
        by=by,
        where=tuple(where or ()),
        terms=terms,
        alpha=alpha,
        round_digits=round_digits,
        plot=plot,
        block=block,
        levels=tuple(levels or ()),
        ss_type=ss_type,
        posthoc=posthoc,
        control=tuple(control or ()),
        categorical=categorical,
        continuous=continuous,
        average_by=average_by,
        output_format=output_format,
        output=output,
        force=force,
        quiet=quiet,
    )
    raise typer.Exit(run_anova(request))


@dataclass(frozen=True, kw_only=True)
class AnovaRequest:
    """What ``anova`` was asked: one field per option, the command line's defaults."""

    csv: Path
    factors: str
    response: str = "apr"
    by: str | None = None
    where: tuple[str, ...] = ()
    terms: str | None = None
    alpha: float = 0.05
    round_digits: int | None = None
    plot: Path | None = None
    block: str | None = None
    levels: tuple[str, ...] = ()
    ss_type: int = 3
    posthoc: str | None = None
    control: tuple[str, ...] = ()
    categorical: str | None = None
    continuous: str | None = None
    average_by: str | None = None
    output_format: AnovaFormat = AnovaFormat.text
    output: Path | None = None
    force: bool = False
    quiet: bool = False


def run_anova(request: AnovaRequest) -> int:
    """Run ``anova`` as asked; the exit code (errors are reported on stderr).

    Parameters
    ----------
    request : AnovaRequest
        The options, by keyword.

    Returns
    -------
    int
        0 on success, 2 for unusable input.
    """
    return run_command(lambda: _anova(request))


def _listed(text: str | None) -> list[str]:
    return [f.strip() for f in (text or "").split(",") if f.strip()]


def _anova(request: AnovaRequest) -> int:
    check_output(request.output, force=request.force)  # a bad -o is refused before the work
    if request.plot is not None:
        check_fill_folder(request.plot)  # and a bad --plot (a file, say)
    from collabassess.analysis.from_csv import anova_table
    from collabassess.report import analysis as render

    result = anova_table(
        request.csv,
        request.response,
        _listed(request.factors),
        by=request.by,
        where=request.where,
        terms=request.terms,
        alpha=request.alpha,
        round_digits=request.round_digits,
        block=request.block,
        levels=request.levels,
        ss_type=request.ss_type,
        posthoc=request.posthoc,
        average_by=request.average_by,
        categorical=_listed(request.categorical),
        continuous=_listed(request.continuous),
        controls=request.control,
    )
    if request.output_format is AnovaFormat.json:
        text = render.anova_json(result)
    elif request.output_format is AnovaFormat.markdown:
        text = render.anova_markdown(result, request.by)
    else:
        text = render.anova_text(result, request.by)
    emit(text, request.output, force=request.force, quiet=request.quiet)
    if request.plot is not None:
        from collabassess.report.plots import anova_group_plots

        groups = result if isinstance(result, dict) else {"": result}
        for path in anova_group_plots(
            groups, request.plot, force=request.force, by=request.by or ""
        ):
            said(f"wrote {path}", quiet=request.quiet)
    return EXIT_OK


def register(app: typer.Typer) -> None:
    """Add the command to the app."""
    app.command("anova", short_help="Factorial ANOVA of a two-level design.")(anova)
