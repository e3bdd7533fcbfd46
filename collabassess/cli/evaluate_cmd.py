"""``collabassess evaluate [SPEC]``: APR, stationary distribution, economics and ranking."""

from __future__ import annotations

import sys
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from enum import StrEnum
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from collabassess.cli.completion import complete_factor_levels, complete_task_plan
from collabassess.cli.decision_options import (
    DecisionFlags,
    HorizonOption,
    SharesOption,
    StartOption,
    TargetOption,
    decision_sweep,
)
from collabassess.cli.errors import (
    EXIT_FINDINGS,
    EXIT_OK,
    UsageProblem,
    quiet_data_warnings,
    run_command,
)
from collabassess.cli.options import (
    MAX_STATES,
    BudgetOption,
    CvOption,
    Distribution,
    DistributionOption,
    ForceOption,
    IgnoreOption,
    MapOption,
    MaxStatesOption,
    Method,
    MethodOption,
    ModelFlags,
    OutputFileOption,
    PrecisionOption,
    QuietOption,
    RankBy,
    RankByOption,
    SchedulerOption,
    Semantics,
    SemanticsOption,
    StrictOption,
    VariantOption,
    evaluation_options,
    not_stdout,
    report_warnings,
    said,
    without_ignored,
)
from collabassess.cli.output import emit
from collabassess.cli.sensitivity_options import (
    PlotFolderOption,
    SensitivityOption,
    check_sensitivity,
)

if TYPE_CHECKING:
    from collabassess.diagnostics import Diagnostic
    from collabassess.engine.decision import DecisionRequest
    from collabassess.engine.options import EvaluationOptions
    from collabassess.parallel import Runner
    from collabassess.report.streamed import SweepRequest
    from collabassess.results import MeasuredStudy
    from collabassess.taskspec.spec import Spec

__all__ = [
    "EvaluateRequest",
    "EvaluationFormat",
    "evaluate",
    "load_spec_or_bundled",
    "register",
    "run_evaluate",
]


class EvaluationFormat(StrEnum):
    """Output formats of ``evaluate`` (``table`` is the old name of ``text``)."""

    text = "text"
    table = "table"
    json = "json"
    csv = "csv"
    markdown = "markdown"
    parquet = "parquet"


def evaluate(
    spec: Annotated[
        Path | None, typer.Argument(help="Spec file; the bundled peg-in-hole study when omitted.")
    ] = None,
    output_format: Annotated[
        EvaluationFormat,
        typer.Option(
            "--format",
            "-f",
            help="text (tables), json, markdown, csv or parquet (every variant, streamed; "
            "parquet needs collabassess[parquet] and -o FILE).",
        ),
    ] = EvaluationFormat.text,
    output: OutputFileOption = None,
    force: ForceOption = False,
    quiet: QuietOption = False,
    task_plan: Annotated[
        list[str] | None,
        typer.Option(
            "--task-plan",
            "-t",
            metavar="ID",
            help="Only this task plan (repeatable).",
            autocompletion=complete_task_plan,
        ),
    ] = None,
    where: Annotated[
        list[str] | None,
        typer.Option(
            "--where",
            metavar="FACTOR=on|off",
            help="Keep the variants with these factor levels (repeatable; comma lists too).",
            autocompletion=complete_factor_levels,
        ),
    ] = None,
    variant: VariantOption = None,
    data: Annotated[
        Path | None,
        typer.Option(
            "--data",
            metavar="CSV|BAG",
            help="Experiment CSV (one row per executed action), or a ROS bag with --map: "
            "evaluate each experiment from its measurements instead.",
        ),
    ] = None,
    bag_map: MapOption = None,
    subplan_times: Annotated[
        Path | None,
        typer.Option(
            "--subplan-times",
            metavar="FILE",
            help="With --data: also write one row per episode and sub-plan to this file.",
            callback=not_stdout,
        ),
    ] = None,
    semantics: SemanticsOption = Semantics.thesis,
    cv: CvOption = None,
    max_states: MaxStatesOption = MAX_STATES,
    monte_carlo: Annotated[
        int | None,
        typer.Option(
            "--monte-carlo",
            metavar="EPISODES",
            help="Also simulate this many attempts of every variant (concurrent semantics).",
        ),
    ] = None,
    seed: Annotated[
        int,
        typer.Option(
            "--seed", min=0, help="Seed of the Monte Carlo and of the APR bootstrap (>= 0)."
        ),
    ] = 2026,
    distribution: DistributionOption = Distribution.phase_type,
    method: MethodOption = Method.auto,
    precision: PrecisionOption = 1e-3,
    budget: BudgetOption = None,
    strict: StrictOption = False,
    ignore: IgnoreOption = None,
    top: Annotated[
        int | None,
        typer.Option(
            "--top",
            metavar="N",
            help="Show the N best variants of each task plan (default 20) in text, JSON "
            "and Markdown; CSV and Parquet hold every variant.",
        ),
    ] = None,
    every_variant: Annotated[
        bool,
        typer.Option("--all", help="Show every variant (JSON: streamed, at most 2^20)."),
    ] = False,
    scheduler: SchedulerOption = None,
    ci_level: Annotated[
        float | None,
        typer.Option(
            "--ci-level",
            metavar="LEVEL",
            help="With --data or --input-draws: level of the APR intervals (default 0.95).",
        ),
    ] = None,
    save_draws: Annotated[
        Path | None,
        typer.Option(
            "--save-draws",
            metavar="FILE",
            help="With --data: also write the bootstrap APR draws (for compare --draws-file).",
            callback=not_stdout,
        ),
    ] = None,
    draws: Annotated[
        int | None,
        typer.Option(
            "--draws", metavar="N", help="With --data: bootstrap draws (default 2000, >= 100)."
        ),
    ] = None,
    horizon: HorizonOption = None,
    start: StartOption = None,
    target: TargetOption = None,
    shares: SharesOption = False,
    rank_by: RankByOption = RankBy.apr,
    sensitivity: SensitivityOption = False,
    plot: PlotFolderOption = None,
    input_draws: Annotated[
        int | None,
        typer.Option(
            "--input-draws",
            metavar="N",
            help="Draw the inputs given as ranges N times (seeded by --seed): intervals "
            "(--ci-level) of APR and NPV and P(best) per variant (thesis semantics).",
        ),
    ] = None,
) -> None:
    """Evaluate every task plan and strategy variant of a spec, or measured experiments."""
    request = EvaluateRequest(
        spec=spec,
        output_format=output_format.value,
        output=output,
        force=force,
        quiet=quiet,
        task_plans=tuple(task_plan or ()),
        where=tuple(where or ()),
        variant=variant,
        data=data,
        bag_map=bag_map,
        subplan_times=subplan_times,
        semantics=semantics,
        cv=cv,
        max_states=max_states,
        monte_carlo=monte_carlo,
        seed=seed,
        distribution=distribution,
        method=method,
        precision=precision,
        budget=budget,
        strict=strict,
        ignore=tuple(ignore or ()),
        top=top,
        every_variant=every_variant,
        scheduler=scheduler,
        ci_level=ci_level,
        draws=draws,
        save_draws=save_draws,
        decision=DecisionFlags(horizon=horizon, start=start, target=target, shares=shares),
        rank_by=rank_by.value,
        sensitivity=sensitivity,
        plot=plot,
        input_draws=input_draws,
    )
    raise typer.Exit(run_evaluate(request))


@dataclass(frozen=True, kw_only=True)
class EvaluateRequest(ModelFlags):
    """What ``evaluate`` was asked: one field per option, the command line's defaults.

    Built by keyword (by the command line, or by a test or script that calls
    :func:`run_evaluate` directly); the values are checked when it runs.
    """

    spec: Path | None = None
    output_format: str = "text"
    output: Path | None = None
    force: bool = False
    quiet: bool = False
    task_plans: tuple[str, ...] = ()
    where: tuple[str, ...] = ()
    variant: str | None = None
    data: Path | None = None
    bag_map: Path | None = None
    subplan_times: Path | None = None
    monte_carlo: int | None = None
    seed: int = 2026
    distribution: Distribution = Distribution.phase_type
    budget: float | None = None
    strict: bool = False
    ignore: tuple[str, ...] = ()
    top: int | None = None
    every_variant: bool = False
    scheduler: str | None = None
    ci_level: float | None = None
    draws: int | None = None
    save_draws: Path | None = None
    decision: DecisionFlags = field(default_factory=DecisionFlags)
    rank_by: str = "apr"
    sensitivity: bool = False
    plot: Path | None = None
    input_draws: int | None = None

    def options(self) -> EvaluationOptions:
        """The library's evaluation options (a bad value is refused naming its flag)."""
        return evaluation_options(
            self.semantics,
            self.cv,
            self.max_states,
            self.monte_carlo,
            self.seed,
            self.distribution,
            self.method,
            self.precision,
            self.budget,
        )


def run_evaluate(request: EvaluateRequest) -> int:
    """Run ``evaluate`` as asked; the exit code (errors are reported on stderr).

    Parameters
    ----------
    request : EvaluateRequest
        The options, by keyword.

    Returns
    -------
    int
        0 on success, 1 for warnings under ``strict``, 2 for unusable input.
    """
    return run_command(lambda: _run_with_flags_named(request))


def _run_with_flags_named(request: EvaluateRequest) -> int:
    """:func:`_run`, with a factor the plans lack blamed on the flag that named it."""
    from collabassess.exception import SelectionError

    try:
        return _run(request)
    except SelectionError as exc:
        # The engine's variant filter comes from --variant or, when that is absent, --where.
        if exc.parameter == "variant" and request.variant is None and request.where:
            raise SelectionError("where", exc.value, exc.reason) from None
        raise


def load_spec_or_bundled(spec_path: Path | None) -> Spec:
    """The spec at ``spec_path``, or the bundled peg-in-hole study when None."""
    from collabassess.engine.check import load_spec
    from collabassess.resources import bundled_display_name, bundled_spec_path

    if spec_path is None:
        return load_spec(bundled_spec_path(), bundled_display_name())
    return load_spec(spec_path)


def _levels(flag: str, texts: Sequence[str]) -> dict[str, bool]:
    from collabassess.levels import parse_variant_text

    levels: dict[str, bool] = {}
    for text in texts:
        try:
            levels |= parse_variant_text(text)
        except ValueError as exc:
            raise UsageProblem(f"{flag}: {exc}") from None
    return levels


def _bag_refusals(request: EvaluateRequest) -> None:
    if request.bag_map is not None and request.data is None:
        raise UsageProblem("--map reads a ROS bag given to --data: add --data BAG")
    if request.data is None:
        return
    from collabassess.data.rosbag import is_bag

    if is_bag(request.data) and request.bag_map is None:
        raise UsageProblem(
            f"--data {request.data} is a ROS bag: give --map MAP (which topic is which "
            "spec action; docs/ros.md), or ingest it to a CSV first"
        )
    if not is_bag(request.data) and request.bag_map is not None:
        raise UsageProblem(
            f"--map is for a ROS bag (.bag, .mcap, .db3 or a bag folder); {request.data} is a CSV"
        )


def _refusals(request: EvaluateRequest) -> None:
    _bag_refusals(request)
    from collabassess.cli.output import check_output

    # Bad output targets are refused before the work, not after it.
    check_output(request.output, force=request.force)
    check_output(request.subplan_times, force=request.force)
    if request.data is None and request.subplan_times is not None:
        raise UsageProblem("--subplan-times needs --data")
    if request.where and request.variant:
        raise UsageProblem(
            "give --where (keep matching variants) or --variant (one variant), not both"
        )
    streamed = request.output_format in ("csv", "parquet")
    if request.top is not None and (request.top < 1 or streamed or request.every_variant):
        raise UsageProblem(
            "--top must be at least 1"
            if request.top < 1
            else "--top has no effect here: "
            + ("--all shows every variant" if request.every_variant else "")
            + (f"-f {request.output_format} holds every variant" if streamed else "")
        )
    if request.output_format == "parquet" and (
        request.output is None or str(request.output) == "-"
    ):
        raise UsageProblem("-f parquet writes a binary file: give -o FILE")
    _interval_refusals(request)
    if request.data is not None:
        _data_refusals(request)


def _interval_refusals(request: EvaluateRequest) -> None:
    interval_flags: tuple[object, ...] = (request.ci_level, request.draws, request.save_draws)
    if request.input_draws is not None:
        _input_draws_refusals(request)
        interval_flags = (request.draws, request.save_draws)
    if request.data is None and any(v is not None for v in interval_flags):
        raise UsageProblem(
            "--ci-level, --draws and --save-draws are for the bootstrap intervals of --data "
            "(--ci-level also sets the intervals of --input-draws)"
        )
    if request.ci_level is None and request.draws is None:
        return  # nothing to check: the uncertainty engine (and what it loads) stays unloaded
    from collabassess.engine.uncertainty import interval_problem

    for flag, problem in (
        ("--ci-level", interval_problem(level=request.ci_level)),
        ("--draws", interval_problem(draws=request.draws)),
    ):
        if problem is not None:
            raise UsageProblem(f"{flag} {problem}")


def _data_refusals(request: EvaluateRequest) -> None:
    for flag, given in (
        ("--where", request.where),
        ("--variant", request.variant),
        ("--monte-carlo", request.monte_carlo),
        ("--top", request.top),
        ("--all", request.every_variant),
        ("--rank-by", request.rank_by != "apr"),
    ):
        if given:
            raise UsageProblem(
                f"{flag} has no effect with --data: the experiments "
                "decide the variants (use --task-plan to keep some)"
            )
    if request.output_format == "parquet":
        raise UsageProblem("-f parquet is for sweeps; with --data use -f csv")


def _input_draws_refusals(request: EvaluateRequest) -> None:
    assert request.input_draws is not None
    # The count itself (>= 1) is the engine's to check: its error names input_draws.
    for flag, given in (
        ("--data", request.data),
        ("--all", request.every_variant),
        ("--scheduler", request.scheduler),
        ("-f parquet", request.output_format == "parquet"),
        ("--target", request.decision.target is not None),
        ("--shares", request.decision.shares),
    ):
        if given:
            raise UsageProblem(f"--input-draws does not combine with {flag} yet")


def _run(request: EvaluateRequest) -> int:
    _refusals(request)
    check_sensitivity(request.sensitivity, request.plot, request.data, request.output_format)
    decision = request.decision.request(
        request.semantics.value, request.data, request.output_format
    )
    options = request.options()
    spec = _spec_with_warnings(request, options)
    if spec is None:
        return EXIT_FINDINGS
    if request.data is not None:
        return _evaluate_data(request, spec, options, decision)
    from collabassess.engine.ranking import check_rank_by

    check_rank_by(spec, request.rank_by)  # before a streamed output writes anything
    if request.input_draws is not None:
        return _with_input_draws(request, spec, options, decision)
    _suggest_input_draws(spec, quiet=request.quiet)
    sweep = _sweep_request(request, spec, options)
    if request.sensitivity:
        from collabassess.cli.sensitivity_options import levers_sweep

        return levers_sweep(
            sweep,
            decision,
            request.output_format,
            request.output,
            request.plot,
            force=request.force,
            quiet=request.quiet,
        )
    if decision is not None:
        return decision_sweep(
            sweep,
            decision,
            request.output_format,
            request.output,
            force=request.force,
            quiet=request.quiet,
        )
    return _sweep(request, sweep)


def _spec_with_warnings(request: EvaluateRequest, options: EvaluationOptions) -> Spec | None:
    """The spec, its warnings shown; None when ``--strict`` stops at a shown warning."""
    spec = load_spec_or_bundled(request.spec)
    if options.semantics == "concurrent":
        from collabassess.engine.check import with_run_gaps

        spec = with_run_gaps(spec, options)
    shown = report_warnings(spec.warnings, request.ignore, quiet=request.quiet)
    if shown and request.strict:
        return None
    # What --ignore drops is not shown again in the verdict, nor listed in the JSON.
    return replace(spec, warnings=tuple(without_ignored(spec.warnings, request.ignore)))


def _sweep_request(
    request: EvaluateRequest, spec: Spec, options: EvaluationOptions
) -> SweepRequest:
    from collabassess.engine.sweep import DEFAULT_TOP
    from collabassess.report.streamed import SweepRequest

    chosen = _levels("--variant", [request.variant] if request.variant else [])
    return SweepRequest(
        spec,
        list(request.task_plans) or None,
        chosen or _levels("--where", request.where) or None,
        options,
        unnamed_off=request.variant is not None,
        top=request.top or DEFAULT_TOP,
        every_variant=request.every_variant,
        rank_by=request.rank_by,
    )


def _sweep(request: EvaluateRequest, sweep: SweepRequest) -> int:
    from collabassess.parallel import connect_runner
    from collabassess.report.streamed import check_output_limits

    to_stdout = request.output is None or str(request.output) == "-"
    folder = None if to_stdout else (request.output.parent if request.output else None)
    fmt = request.output_format
    total = check_output_limits(sweep, fmt, folder, distributed=request.scheduler is not None)
    runner = connect_runner(request.scheduler)
    try:
        if fmt in ("csv", "parquet") or (fmt == "json" and sweep.every_variant):
            _stream(request, sweep, runner, to_stdout)
            return EXIT_OK
        from collabassess.cli.progress import progress_bar
        from collabassess.cli.terminal import table_style
        from collabassess.report.evaluation import EVALUATION_RENDERERS, render_table

        if sweep.every_variant:
            sweep = replace(sweep, top=max(total, 1))
        with progress_bar("evaluating", quiet=request.quiet) as update:
            evaluation = sweep.evaluate(runner, lambda done, total: update(done, total, "variants"))
    finally:
        runner.close()
    if fmt in ("text", "table"):
        text = render_table(evaluation, style=table_style(request.output, sys.stdout))
    else:
        text = EVALUATION_RENDERERS[fmt](evaluation)
    emit(
        text,
        request.output,
        force=request.force,
        quiet=request.quiet,
    )
    return EXIT_OK


def _stream(request: EvaluateRequest, sweep: SweepRequest, runner: Runner, to_stdout: bool) -> None:
    from collabassess.cli.progress import progress_bar
    from collabassess.fileio import atomic_writer
    from collabassess.report.streamed import stream_sweep

    with progress_bar("evaluating", quiet=request.quiet) as update:

        def told(done: int, total: int) -> None:
            update(done, total, "variants")

        if to_stdout:
            sys.stdout.flush()
            stream_sweep(sys.stdout.buffer, request.output_format, sweep, runner, told)
            sys.stdout.buffer.flush()
            return
        assert request.output is not None
        with atomic_writer(request.output, force=request.force) as handle:
            stream_sweep(handle, request.output_format, sweep, runner, told)
    said(f"wrote {request.output}", quiet=request.quiet)


def _suggest_input_draws(spec: Spec, *, quiet: bool) -> None:
    from collabassess.taskspec.ranges import ranged_inputs

    count = len(ranged_inputs(spec.model))
    if count:
        said(
            f"note: {count} input(s) are given as ranges; the figures use their values "
            "(--input-draws 1000 shows how sure the ranking is)",
            quiet=quiet,
        )


def _with_input_draws(
    request: EvaluateRequest,
    spec: Spec,
    options: EvaluationOptions,
    decision: DecisionRequest | None,
) -> int:
    import numpy as np

    from collabassess.engine.inputs import input_uncertainty
    from collabassess.engine.uncertainty import DEFAULT_CI_LEVEL
    from collabassess.report.evaluation import EVALUATION_RENDERERS
    from collabassess.report.inputs import with_input_uncertainty

    assert request.input_draws is not None
    chosen = _levels("--variant", [request.variant] if request.variant else [])
    levels = chosen or _levels("--where", request.where) or None
    u = input_uncertainty(
        spec,
        request.input_draws,
        rng=np.random.default_rng(request.seed),
        level=request.ci_level if request.ci_level is not None else DEFAULT_CI_LEVEL,
        task_plans=list(request.task_plans) or None,
        variant_filter=levels,
        options=options,
        rank_by=request.rank_by,
        seed=request.seed,
        unnamed_off=request.variant is not None,
        horizon=None if decision is None else decision.horizon,
        start="cold" if decision is None else decision.start,
    )
    from dataclasses import replace

    shown = replace(u.evaluation, top=request.top) if request.top else u.evaluation
    text = EVALUATION_RENDERERS[request.output_format](shown)
    emit(
        with_input_uncertainty(text, request.output_format, u),
        request.output,
        force=request.force,
        quiet=request.quiet,
    )
    return EXIT_OK


def _evaluate_data(
    request: EvaluateRequest,
    spec: Spec,
    options: EvaluationOptions,
    decision: DecisionRequest | None,
) -> int:
    from collabassess.engine.verdict import decide
    from collabassess.report import measured

    study = _measure(request, spec, options)
    if request.strict and _data_findings(study, request.ignore):
        return EXIT_FINDINGS  # shown as they were found, as --strict stops at a spec's
    verdict = decide(study, spec) if study.experiments else None
    figures = None
    if decision is not None:
        from collabassess.engine.decision import experiment_decision

        figures = measured.MeasuredDecisions(
            decision, [experiment_decision(e, decision) for e in study.experiments]
        )
    renderers = {
        "json": lambda: measured.measured_json(study, spec.file, verdict, spec.warnings, figures),
        "csv": lambda: measured.measured_csv(study, figures),
        "markdown": lambda: measured.measured_markdown(study, spec.file, verdict, figures),
        "text": lambda: measured.measured_table(study, spec.file, verdict, figures),
        "table": lambda: measured.measured_table(study, spec.file, verdict, figures),
    }
    text = renderers[request.output_format]()
    if request.save_draws is not None:
        emit(
            measured.draws_csv(study), request.save_draws, force=request.force, quiet=request.quiet
        )
    if request.subplan_times is not None:
        emit(
            measured.subplan_times_csv(study),
            request.subplan_times,
            force=request.force,
            quiet=request.quiet,
        )
    emit(text, request.output, force=request.force, quiet=request.quiet)
    return EXIT_OK


def _data_findings(study: MeasuredStudy, ignore: Sequence[str]) -> list[Diagnostic]:
    """The warnings found in the data's rows (a cut-off episode, e.g.), less the ignored."""
    from collabassess.diagnostics import Severity

    found = [d for e in study.experiments for d in e.findings]
    return [d for d in without_ignored(found, ignore) if d.severity is Severity.WARNING]


def _measure(request: EvaluateRequest, spec: Spec, options: EvaluationOptions) -> MeasuredStudy:
    """The experiments of ``--data`` (a CSV, or a ROS bag read through ``--map``) measured."""
    with quiet_data_warnings(request.quiet):
        return _measured(request, spec, options)


def _measured(request: EvaluateRequest, spec: Spec, options: EvaluationOptions) -> MeasuredStudy:
    from collabassess.data.experiments import Uncertainty, measure_experiments
    from collabassess.engine.uncertainty import DEFAULT_CI_LEVEL, DEFAULT_DRAWS
    from collabassess.parallel import connect_runner

    assert request.data is not None
    uncertainty = Uncertainty(
        request.ci_level if request.ci_level is not None else DEFAULT_CI_LEVEL,
        request.draws if request.draws is not None else DEFAULT_DRAWS,
        request.seed,
    )
    task_plans = list(request.task_plans) or None
    runner = connect_runner(request.scheduler)
    try:
        if request.bag_map is None:
            return measure_experiments(
                spec,
                request.data,
                options=options,
                task_plans=task_plans,
                uncertainty=uncertainty,
                runner=runner,
            )
        from collabassess.data.rosbag import measure_bag

        study, notes = measure_bag(
            spec,
            request.data,
            request.bag_map,
            options=options,
            task_plans=task_plans,
            uncertainty=uncertainty,
            runner=runner,
        )
        report_warnings(notes, request.ignore, quiet=request.quiet)
        return study
    finally:
        runner.close()


def register(app: typer.Typer) -> None:
    """Add the command to the app."""
    app.command("evaluate", short_help="Evaluate every task plan and variant: APR, money.")(
        evaluate
    )
