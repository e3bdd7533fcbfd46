"""``collabassess report``: the whole assessment of a study in one folder."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from collabassess.cli.decision_options import DecisionFlags, StartOption, TargetOption
from collabassess.cli.errors import EXIT_OK, UsageProblem, quiet_data_warnings, run_command
from collabassess.cli.options import (
    MAX_STATES,
    AlphaOption,
    CvOption,
    ForceOption,
    IgnoreOption,
    MaxStatesOption,
    Method,
    MethodOption,
    ModelFlags,
    OutputFolderOption,
    PrecisionOption,
    QuietOption,
    RankBy,
    RankByOption,
    Semantics,
    SemanticsOption,
    report_warnings,
    said,
    without_ignored,
)

if TYPE_CHECKING:
    from collabassess.engine.decision import DecisionRequest
    from collabassess.engine.options import EvaluationOptions

__all__ = ["ReportHorizonOption", "ReportRequest", "register", "report", "run_report"]

ReportHorizonOption = Annotated[
    str | None,
    typer.Option(
        "--horizon",
        metavar="DURATION",
        help="Also give the best variants' good products N(T) in this horizon (8h, 90min, "
        "3600s) beside where their time goes: E[N], sd, P(N >= --target) and E[time to the "
        "first product]. Thesis semantics.",
    ),
]


def report(
    spec: Annotated[Path, typer.Argument(metavar="SPEC", help="Spec file of the study.")],
    output: OutputFolderOption,
    data: Annotated[
        Path | None,
        typer.Option("--data", metavar="CSV", help="Experiment CSV (one row per executed action)."),
    ] = None,
    factors: Annotated[
        str | None,
        typer.Option(
            "--factors",
            metavar="A,B,...",
            help="With --data: ANOVA factors (default: the task plans' factors).",
        ),
    ] = None,
    by: Annotated[
        str | None,
        typer.Option(
            "--by",
            metavar="COLUMN",
            help="With --data: one ANOVA per value of this column (default task_plan).",
        ),
    ] = None,
    ttest: Annotated[
        list[str] | None,
        typer.Option(
            "--ttest",
            metavar="SPj:EXP_A:EXP_B",
            help="With --data: t-test of a sub-plan's times in two experiments "
            "(repeatable; 12 also names #12).",
        ),
    ] = None,
    whatif: Annotated[
        list[str] | None,
        typer.Option(
            "--whatif",
            metavar="SOURCE:SPj:SUCCESS",
            help="What-if on an experiment (with --data) or a task plan (repeatable).",
        ),
    ] = None,
    alpha: AlphaOption = 0.05,
    no_plots: Annotated[bool, typer.Option("--no-plots", help="Skip the PNG plots.")] = False,
    html: Annotated[
        bool,
        typer.Option(
            "--html",
            help="Also write report.html: one self-contained page (inline SVG plots, diagrams "
            "drawn by Graphviz), printable.",
        ),
    ] = False,
    pdf: Annotated[
        bool,
        typer.Option(
            "--pdf",
            help="Also write report.html and its print report.pdf (needs Chromium or Chrome).",
        ),
    ] = False,
    force: ForceOption = False,
    quiet: QuietOption = False,
    semantics: SemanticsOption = Semantics.thesis,
    cv: CvOption = None,
    max_states: MaxStatesOption = MAX_STATES,
    method: MethodOption = Method.auto,
    precision: PrecisionOption = 1e-3,
    ignore: IgnoreOption = None,
    rank_by: RankByOption = RankBy.apr,
    horizon: ReportHorizonOption = None,
    start: StartOption = None,
    target: TargetOption = None,
) -> None:
    """Evaluate, cross-analyse and write report.md, JSON/CSV results and plots to a folder.

    With --html also report.html, one self-contained page to hand on; with --pdf its print.
    """
    request = ReportRequest(
        spec=spec,
        output=output,
        data=data,
        factors=factors,
        by=by,
        ttest=tuple(ttest or ()),
        whatif=tuple(whatif or ()),
        alpha=alpha,
        no_plots=no_plots,
        html=html,
        pdf=pdf,
        force=force,
        quiet=quiet,
        semantics=semantics,
        cv=cv,
        max_states=max_states,
        method=method,
        precision=precision,
        ignore=tuple(ignore or ()),
        rank_by=rank_by.value,
        decision=DecisionFlags(horizon=horizon, start=start, target=target),
    )
    raise typer.Exit(run_report(request))


@dataclass(frozen=True, kw_only=True)
class ReportRequest(ModelFlags):
    """What ``report`` was asked: one field per option, the command line's defaults."""

    spec: Path
    output: Path
    data: Path | None = None
    factors: str | None = None
    by: str | None = None
    ttest: tuple[str, ...] = ()
    whatif: tuple[str, ...] = ()
    alpha: float = 0.05
    no_plots: bool = False
    html: bool = False
    pdf: bool = False
    force: bool = False
    quiet: bool = False
    ignore: tuple[str, ...] = ()
    rank_by: str = "apr"
    decision: DecisionFlags = field(default_factory=DecisionFlags)


def run_report(request: ReportRequest) -> int:
    """Run ``report`` as asked; the exit code (errors are reported on stderr).

    Parameters
    ----------
    request : ReportRequest
        The options, by keyword.

    Returns
    -------
    int
        0 on success, 2 for unusable input.
    """
    return run_command(lambda: _report(request))


def _horizon(request: ReportRequest) -> DecisionRequest | None:
    """The horizon of the best variants' parts (None without --horizon), checked."""
    asked = request.decision.request(request.semantics.value, None, "markdown")
    if asked is not None and request.semantics.value != "thesis":
        raise UsageProblem(
            "--horizon in a report is computed under the thesis semantics (where the time goes "
            "is too); use evaluate --semantics concurrent --horizon for the concurrent one"
        )
    return asked


def _refusals(request: ReportRequest) -> EvaluationOptions:
    """The evaluation options, once the flags that cannot apply are refused."""
    if request.data is None:
        for flag, given in (
            ("--ttest", request.ttest),
            ("--factors", request.factors),
            ("--by", request.by),
        ):
            if given:
                raise UsageProblem(f"{flag} needs --data: it analyses measured experiments")
    return request.options()


def _report(request: ReportRequest) -> int:
    from collabassess.analysis.study import TTestRequest, WhatIfRequest, assess_study
    from collabassess.cli.progress import progress_bar
    from collabassess.engine.check import load_spec, with_run_gaps
    from collabassess.fileio import check_folder
    from collabassess.report.study import write_study

    options = _refusals(request)
    horizon = _horizon(request)
    output, plots = request.output, not request.no_plots
    check_folder(output, force=request.force)
    if request.pdf:
        from collabassess.report.pdf import find_browser

        find_browser()  # before the work: a missing browser fails at once
    loaded = with_run_gaps(load_spec(request.spec), options)
    report_warnings(loaded.warnings, request.ignore, quiet=request.quiet)
    # What --ignore drops is left out of the report too.
    loaded = replace(loaded, warnings=tuple(without_ignored(loaded.warnings, request.ignore)))
    with (
        progress_bar("measuring", quiet=request.quiet) as update,
        quiet_data_warnings(request.quiet),
    ):
        study = assess_study(
            loaded,
            request.data,
            factors=[f.strip() for f in request.factors.split(",")] if request.factors else None,
            by=request.by or "task_plan",
            ttests=[TTestRequest.parse(t) for t in request.ttest],
            whatifs=[WhatIfRequest.parse(w) for w in request.whatif],
            alpha=request.alpha,
            progress=update,
            options=options,
            rank_by=request.rank_by,
            horizon=horizon,
        )
    written = write_study(study, output, force=request.force, plots=plots)
    if request.html or request.pdf:
        from collabassess.report.page import write_html_report

        written += write_html_report(study, output, force=True, plots=plots, pdf=request.pdf)
    said(
        f"wrote {len(written)} files to {output}/: "
        + ", ".join(str(p.relative_to(output)) for p in written),
        quiet=request.quiet,
    )
    return EXIT_OK


def register(app: typer.Typer) -> None:
    """Add the command to the app."""
    app.command("report", short_help="The whole assessment of a study in one folder.")(report)
