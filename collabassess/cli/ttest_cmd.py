"""``collabassess ttest``: Student, Welch and paired t-tests on a value column."""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum
from pathlib import Path
from typing import Annotated

import typer

from collabassess.cli.completion import complete_column
from collabassess.cli.errors import EXIT_OK, UsageProblem, run_command
from collabassess.cli.options import (
    AlphaOption,
    ForceOption,
    OutputFileOption,
    QuietOption,
    TextOrJson,
    TextOrJsonOption,
    WhereOption,
)
from collabassess.cli.output import check_output, emit_result

__all__ = ["AlternativeChoice", "TtestRequest", "register", "run_ttest", "ttest"]


class AlternativeChoice(str, Enum):  # noqa: UP042 - typer needs a str Enum
    """The alternative hypothesis about mean(a) - mean(b)."""

    two_sided = "two-sided"
    less = "less"
    greater = "greater"


def _summary(text: str) -> tuple[float, float, int]:
    parts = text.split(",")
    try:
        mean, sd, n = float(parts[0]), float(parts[1]), int(parts[2])
    except (ValueError, IndexError):
        raise UsageProblem(f"--stats takes MEAN,SD,N, got {text!r}") from None
    if len(parts) != 3:
        raise UsageProblem(f"--stats takes MEAN,SD,N, got {text!r}")
    return mean, sd, n


def ttest(
    csv: Annotated[
        Path | None, typer.Argument(metavar="CSV", help="Long CSV with the response column.")
    ] = None,
    response: Annotated[
        str | None,
        typer.Option(
            "--response",
            metavar="COLUMN",
            help="The column compared.",
            autocompletion=complete_column,
        ),
    ] = None,
    group: Annotated[
        str | None,
        typer.Option(
            "--group",
            metavar="COLUMN",
            help="Column naming the group.",
            autocompletion=complete_column,
        ),
    ] = None,
    a: Annotated[
        str | None,
        typer.Option(
            "--a", metavar="VALUE", help="Group of sample a (12 matches #12 where no row is 12)."
        ),
    ] = None,
    b: Annotated[
        str | None, typer.Option("--b", metavar="VALUE", help="Group of sample b.")
    ] = None,
    where: WhereOption = None,
    pool: Annotated[
        bool,
        typer.Option("--pool", help="Allow a group's rows to differ in other text columns."),
    ] = False,
    paired_by: Annotated[
        str | None,
        typer.Option(
            "--paired-by", metavar="COLUMN", help="Pair rows by this column (paired test)."
        ),
    ] = None,
    welch: Annotated[bool, typer.Option("--welch", help="Welch's unequal-variance test.")] = False,
    alternative: Annotated[
        AlternativeChoice,
        typer.Option("--alternative", help="The alternative about mean(a) - mean(b)."),
    ] = AlternativeChoice.two_sided,
    alpha: AlphaOption = 0.05,
    stats: Annotated[
        list[str] | None,
        typer.Option(
            "--stats",
            metavar="MEAN,SD,N",
            help="A published sample's statistics; give it twice (a, then b).",
        ),
    ] = None,
    output_format: TextOrJsonOption = TextOrJson.text,
    output: OutputFileOption = None,
    force: ForceOption = False,
    quiet: QuietOption = False,
) -> None:
    """t-test of mean(a) - mean(b): from a CSV, or from published summary statistics."""
    request = TtestRequest(
        csv=csv,
        response=response,
        group=group,
        a=a,
        b=b,
        where=tuple(where or ()),
        pool=pool,
        paired_by=paired_by,
        welch=welch,
        alternative=alternative,
        alpha=alpha,
        stats=tuple(stats or ()),
        output_format=output_format,
        output=output,
        force=force,
        quiet=quiet,
    )
    raise typer.Exit(run_ttest(request))


@dataclass(frozen=True, kw_only=True)
class TtestRequest:
    """What ``ttest`` was asked: one field per option, the command line's defaults."""

    csv: Path | None = None
    response: str | None = None
    group: str | None = None
    a: str | None = None
    b: str | None = None
    where: tuple[str, ...] = ()
    pool: bool = False
    paired_by: str | None = None
    welch: bool = False
    alternative: AlternativeChoice = AlternativeChoice.two_sided
    alpha: float = 0.05
    stats: tuple[str, ...] = ()
    output_format: TextOrJson = TextOrJson.text
    output: Path | None = None
    force: bool = False
    quiet: bool = False


def run_ttest(request: TtestRequest) -> int:
    """Run ``ttest`` as asked; the exit code (errors are reported on stderr).

    Parameters
    ----------
    request : TtestRequest
        The options, by keyword.

    Returns
    -------
    int
        0 on success, 2 for unusable input.
    """
    return run_command(lambda: _ttest(request))


def _ttest(request: TtestRequest) -> int:
    check_output(request.output, force=request.force)  # a bad -o is refused before the work
    from collabassess.analysis import ttest as core
    from collabassess.analysis.from_csv import ttest_table
    from collabassess.report.analysis import ttest_text
    from collabassess.report.serialize import ttest_dict

    if request.stats:
        if len(request.stats) != 2 or request.csv is not None:
            raise UsageProblem("--stats is given twice (sample a, then b) and without a CSV")
        (ma, sa, na), (mb, sb, nb) = (_summary(s) for s in request.stats)
        result = core.from_stats(
            ma,
            sa,
            na,
            mb,
            sb,
            nb,
            welch=request.welch,
            alternative=request.alternative.value,
            alpha=request.alpha,
        )
    else:
        csv, response, group, a, b = (
            request.csv,
            request.response,
            request.group,
            request.a,
            request.b,
        )
        if csv is None or not (response and group and a is not None and b is not None):
            raise UsageProblem(
                "give a CSV with --response, --group, --a and --b (or --stats twice)"
            )
        result = ttest_table(
            csv,
            response,
            group,
            a,
            b,
            where=request.where,
            paired_by=request.paired_by,
            welch=request.welch,
            alternative=request.alternative.value,
            alpha=request.alpha,
            pool=request.pool,
        )
    emit_result(
        result,
        request.output_format is TextOrJson.json,
        ttest_text,
        ttest_dict,
        request.output,
        kind="ttest",
        force=request.force,
        quiet=request.quiet,
    )
    return EXIT_OK


def register(app: typer.Typer) -> None:
    """Add the command to the app."""
    app.command("ttest", short_help="Student, Welch or paired t-test of two samples.")(ttest)
