"""``collabassess whatif``: what a new strategy must achieve; whether a strategy pays."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, TypeVar

import typer

from collabassess.cli.completion import complete_subplan
from collabassess.cli.errors import EXIT_OK, UsageProblem, run_command
from collabassess.cli.options import (
    MAX_STATES,
    CvOption,
    ForceOption,
    MaxStatesOption,
    Method,
    MethodOption,
    ModelFlags,
    OutputFileOption,
    PrecisionOption,
    QuietOption,
    Semantics,
    SemanticsOption,
    TaskPlanOption,
    TextOrJson,
    TextOrJsonOption,
    VariantOption,
    not_stdout,
    said,
)
from collabassess.cli.output import check_output, emit_result

if TYPE_CHECKING:
    from collabassess.diagnostics import Diagnostic
    from collabassess.engine.options import EvaluationOptions
    from collabassess.taskspec.spec import Spec

R = TypeVar("R")

__all__ = ["WhatifRequest", "register", "run_whatif", "whatif"]


def whatif(
    spec: Annotated[Path, typer.Argument(metavar="SPEC", help="Spec file.")],
    subplan: Annotated[
        str | None,
        typer.Option(
            "--subplan",
            metavar="SPj",
            help="The sub-plan a new strategy would act on, e.g. SP3.",
            autocompletion=complete_subplan,
        ),
    ] = None,
    success: Annotated[
        float | None,
        typer.Option(
            "--success",
            help="With --subplan: the sub-plan's success rate with the new strategy; with "
            "--action: the action's new success rate.",
        ),
    ] = None,
    task_plan: TaskPlanOption = None,
    variant: VariantOption = None,
    where: Annotated[
        list[str] | None,
        typer.Option(
            "--where",
            metavar="FACTOR=on|off",
            help="With --strategy or --action: the other factors' levels (repeatable; the "
            "ones not named are off).",
        ),
    ] = None,
    strategy: Annotated[
        str | None,
        typer.Option(
            "--strategy",
            metavar="ID",
            help="A strategy (a factor of the plan) off against on: APR, NPV and the largest "
            "investment and running cost at which it still pays back.",
        ),
    ] = None,
    action: Annotated[
        str | None,
        typer.Option(
            "--action",
            metavar="ID",
            help="Change this action's base --time or --success and evaluate again (with "
            "--strategy: the strategy what-if on the changed spec).",
        ),
    ] = None,
    time: Annotated[
        float | None,
        typer.Option("--time", metavar="SECONDS", help="With --action: its new mean time."),
    ] = None,
    max_delta: Annotated[
        float | None,
        typer.Option(
            "--max-delta", metavar="SECONDS", help="Draw the curve up to this extra time."
        ),
    ] = None,
    plot: Annotated[
        Path | None,
        typer.Option(
            "--plot",
            metavar="FILE",
            help="Also write a PNG plot (an existing one needs --force).",
            callback=not_stdout,
        ),
    ] = None,
    output_format: TextOrJsonOption = TextOrJson.text,
    output: OutputFileOption = None,
    force: ForceOption = False,
    quiet: QuietOption = False,
    semantics: SemanticsOption = Semantics.thesis,
    cv: CvOption = None,
    max_states: MaxStatesOption = MAX_STATES,
    method: MethodOption = Method.auto,
    precision: PrecisionOption = 1e-3,
) -> None:
    """What a new strategy on a sub-plan must achieve; whether a strategy pays, up to what price."""
    request = WhatifRequest(
        spec=spec,
        subplan=subplan,
        success=success,
        task_plan=task_plan,
        variant=variant,
        where=tuple(where or ()),
        strategy=strategy,
        action=action,
        time=time,
        max_delta=max_delta,
        plot=plot,
        output_format=output_format,
        output=output,
        force=force,
        quiet=quiet,
        semantics=semantics,
        cv=cv,
        max_states=max_states,
        method=method,
        precision=precision,
    )
    raise typer.Exit(run_whatif(request))


@dataclass(frozen=True, kw_only=True)
class WhatifRequest(ModelFlags):
    """What ``whatif`` was asked: one field per option, the command line's defaults."""

    spec: Path
    subplan: str | None = None
    success: float | None = None
    task_plan: str | None = None
    variant: str | None = None
    where: tuple[str, ...] = ()
    strategy: str | None = None
    action: str | None = None
    time: float | None = None
    max_delta: float | None = None
    plot: Path | None = None
    output_format: TextOrJson = TextOrJson.text
    output: Path | None = None
    force: bool = False
    quiet: bool = False

    def emit(
        self,
        result: R,
        text: Callable[[R], str],
        data: Callable[[R], dict[str, Any]],
        kind: str,
        warnings: Sequence[Diagnostic],
    ) -> None:
        """Write a result as text or JSON to ``output`` (stdout by default)."""
        emit_result(
            result,
            self.output_format is TextOrJson.json,
            text,
            data,
            self.output,
            kind=kind,
            force=self.force,
            warnings=warnings,
            quiet=self.quiet,
        )


def run_whatif(request: WhatifRequest) -> int:
    """Run ``whatif`` as asked; the exit code (errors are reported on stderr).

    Parameters
    ----------
    request : WhatifRequest
        The options, by keyword.

    Returns
    -------
    int
        0 on success, 2 for unusable input.
    """
    return run_command(lambda: _whatif(request))


def _whatif(request: WhatifRequest) -> int:
    check_output(request.output, force=request.force)  # a bad -o is refused before the work
    options = request.options()
    if request.subplan is None:
        return _money(request, options)
    for flag, given in (
        ("--strategy", request.strategy),
        ("--action", request.action),
        ("--time", request.time),
        ("--where", request.where or None),
    ):
        if given is not None:
            raise UsageProblem(f"{flag} is not for --subplan (a what-if of a new strategy)")
    return _subplan(request, request.subplan, options)


def _subplan(request: WhatifRequest, subplan: str, options: EvaluationOptions) -> int:
    from collabassess.api import select, whatif_for_spec
    from collabassess.levels import variant_words
    from collabassess.report.analysis import whatif_text
    from collabassess.report.serialize import whatif_dict

    if not subplan.upper().startswith("SP") or not subplan[2:].isdigit():
        raise UsageProblem(f"--subplan takes SP1, SP2, ..., got {subplan!r}")
    index = int(subplan[2:]) - 1
    chosen = select(request.spec, request.task_plan, request.variant)
    if not 0 <= index < len(chosen.r):
        raise UsageProblem(f"--subplan {subplan}: the plan has SP1..SP{len(chosen.r)}")
    current = float(chosen.r[index])
    if request.success is None or request.success == current:
        raise UsageProblem(
            f"--success: give the success rate the new strategy reaches on "
            f"{subplan.upper()} (now {current:g}); with the same rate "
            "there is nothing to estimate"
        )
    said(
        f"what-if on {chosen.task_plan} [{variant_words(chosen.variant) or 'no factors'}]",
        quiet=request.quiet,
    )
    result = whatif_for_spec(
        chosen.spec,
        chosen.task_plan,
        index,
        variant=chosen.variant,
        success=request.success,
        max_delta=request.max_delta,
        options=options,
    )
    request.emit(result, whatif_text, whatif_dict, "whatif", chosen.spec.warnings)
    if request.plot is not None:
        from collabassess.report.plots import whatif_plot

        said(f"wrote {whatif_plot(result, request.plot, force=request.force)}", quiet=request.quiet)
    return EXIT_OK


def _money_levels(request: WhatifRequest) -> dict[str, bool]:
    from collabassess.levels import parse_variant_text

    if request.variant and request.where:
        raise UsageProblem("give --where or --variant, not both")
    levels: dict[str, bool] = {}
    for flag, texts in (
        ("--variant", [request.variant] if request.variant else []),
        ("--where", request.where),
    ):
        for text in texts:
            try:
                levels |= parse_variant_text(text)
            except ValueError as exc:
                raise UsageProblem(f"{flag}: {exc}") from None
    return levels


def _money_refusals(request: WhatifRequest) -> None:
    if request.strategy is None and request.action is None:
        raise UsageProblem(
            "give --subplan SPj --success R (a new strategy on a sub-plan), --strategy ID "
            "(a strategy off against on), or --action ID with --time T or --success R"
        )
    if request.action is None and (request.time is not None or request.success is not None):
        raise UsageProblem("--time and --success need --action (or --subplan for --success)")
    if request.action is not None and (request.time is None) == (request.success is None):
        raise UsageProblem(f"--action {request.action}: give either --time or --success")
    if request.plot is not None or request.max_delta is not None:
        raise UsageProblem("--plot and --max-delta draw the curve of --subplan")


def _plan_id(spec: Spec, task_plan: str | None) -> str:
    from collabassess.exception import SelectionError

    plans = list(spec.model.task_plans)
    if task_plan is None and len(plans) != 1:
        raise SelectionError(
            "task_plan",
            None,
            "is needed: the spec has several task plans (" + ", ".join(plans) + ")",
        )
    return task_plan or plans[0]


def _money(request: WhatifRequest, options: EvaluationOptions) -> int:
    from collabassess.api import load, whatif_action, whatif_strategy
    from collabassess.report import money

    _money_refusals(request)
    levels = _money_levels(request)
    spec = load(request.spec)
    plan = _plan_id(spec, request.task_plan)
    if request.strategy is not None:
        result = whatif_strategy(
            spec,
            plan,
            request.strategy,
            variant=levels,
            options=options,
            action=request.action,
            time=request.time,
            success=request.success,
        )
        request.emit(
            result,
            money.strategy_whatif_text,
            money.strategy_whatif_dict,
            "whatif-strategy",
            spec.warnings,
        )
        return EXIT_OK
    assert request.action is not None
    changed = whatif_action(
        spec,
        plan,
        request.action,
        variant=levels,
        options=options,
        time=request.time,
        success=request.success,
    )
    request.emit(
        changed,
        money.variant_whatif_text,
        money.variant_whatif_dict,
        "whatif-action",
        spec.warnings,
    )
    return EXIT_OK


def register(app: typer.Typer) -> None:
    """Add the command to the app."""
    app.command(
        "whatif",
        short_help="What a new strategy must achieve; whether a strategy pays.",
    )(whatif)
