"""``collabassess trials``: how many more episodes until the study's winner is clear."""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum
from pathlib import Path
from typing import Annotated

import typer

from collabassess.cli.errors import EXIT_OK, run_command
from collabassess.cli.options import (
    ForceOption,
    OutputFileOption,
    QuietOption,
    TextOrJson,
    TextOrJsonOption,
    said,
)
from collabassess.cli.output import check_output, emit, emit_result

__all__ = ["Goal", "TrialsRequest", "register", "run_trials", "trials"]


class Goal(StrEnum):
    """What makes the study done."""

    p_best = "p-best"
    half_width = "half-width"


def trials(
    spec: Annotated[Path, typer.Argument(help="Spec file the experiments ran.")],
    data: Annotated[
        Path,
        typer.Option("--data", metavar="CSV", help="Experiment CSV (as for evaluate --data)."),
    ],
    goal: Annotated[
        Goal,
        typer.Option(
            "--goal",
            help="p-best: the leader's P(best) reaches --level; half-width: every APR "
            "interval's relative half-width is at most --level.",
        ),
    ] = Goal.p_best,
    level: Annotated[
        float | None,
        typer.Option("--level", help="P(best) to reach (default 0.95) or half-width (0.05)."),
    ] = None,
    margin: Annotated[
        float,
        typer.Option("--margin", help="With p-best: within this share of the best counts as best."),
    ] = 0.0,
    assurance: Annotated[
        float, typer.Option("--assurance", help="Share of imagined futures that must meet it.")
    ] = 0.8,
    simulations: Annotated[
        int, typer.Option("--simulations", help="Imagined futures (>= 20).")
    ] = 200,
    draws: Annotated[
        int, typer.Option("--draws", help="Posterior draws per future (>= 100).")
    ] = 200,
    max_extra: Annotated[
        int, typer.Option("--max-extra", help="Most further episodes per experiment tried.")
    ] = 512,
    seed: Annotated[int, typer.Option("--seed", min=0, help="Seed of every random stream.")] = 2026,
    run_sheet: Annotated[
        Path | None,
        typer.Option(
            "--run-sheet", metavar="FILE", help="Write the randomised run sheet (CSV) here."
        ),
    ] = None,
    output_format: TextOrJsonOption = TextOrJson.text,
    output: OutputFileOption = None,
    force: ForceOption = False,
    quiet: QuietOption = False,
) -> None:
    """Plan the next trials: further episodes per experiment until the winner is clear."""
    request = TrialsRequest(
        spec=spec,
        data=data,
        goal=goal,
        level=level,
        margin=margin,
        assurance=assurance,
        simulations=simulations,
        draws=draws,
        max_extra=max_extra,
        seed=seed,
        run_sheet=run_sheet,
        output_format=output_format,
        output=output,
        force=force,
        quiet=quiet,
    )
    raise typer.Exit(run_trials(request))


@dataclass(frozen=True, kw_only=True)
class TrialsRequest:
    """What ``trials`` was asked: one field per option, the command line's defaults."""

    spec: Path
    data: Path
    goal: Goal = Goal.p_best
    level: float | None = None
    margin: float = 0.0
    assurance: float = 0.8
    simulations: int = 200
    draws: int = 200
    max_extra: int = 512
    seed: int = 2026
    run_sheet: Path | None = None
    output_format: TextOrJson = TextOrJson.text
    output: Path | None = None
    force: bool = False
    quiet: bool = False


def run_trials(request: TrialsRequest) -> int:
    """Run ``trials`` as asked; the exit code (errors are reported on stderr).

    Parameters
    ----------
    request : TrialsRequest
        The options, by keyword.

    Returns
    -------
    int
        0 on success, 2 for unusable input.
    """
    return run_command(lambda: _trials(request))


def _trials(request: TrialsRequest) -> int:
    check_output(request.output, force=request.force)  # bad targets are refused before the work
    check_output(request.run_sheet, force=request.force)
    from collabassess.analysis.trials import study_evidence
    from collabassess.cli.evaluate_cmd import load_spec_or_bundled
    from collabassess.data.experiments import measure_experiments
    from collabassess.engine.trials import TrialGoal, plan_trials
    from collabassess.report.trials import run_sheet_csv, trials_dict, trials_text

    default_level = 0.95 if request.goal is Goal.p_best else 0.05
    level = default_level if request.level is None else request.level
    target = TrialGoal(request.goal.value, level, margin=request.margin)
    loaded = load_spec_or_bundled(request.spec)
    study = measure_experiments(loaded, request.data)
    plan = plan_trials(
        study_evidence(loaded, study),
        target,
        assurance=request.assurance,
        simulations=request.simulations,
        draws=request.draws,
        max_extra=request.max_extra,
        seed=request.seed,
    )
    emit_result(
        plan,
        request.output_format is TextOrJson.json,
        trials_text,
        trials_dict,
        request.output,
        kind="trials",
        force=request.force,
        quiet=request.quiet,
    )
    if request.run_sheet is not None and plan.extra:
        metadata = {e.experiment: e.metadata for e in study.experiments}
        episodes = {e.experiment: e.episodes for e in study.experiments}
        sheet = run_sheet_csv(plan, metadata, episodes, request.seed)
        emit(sheet, request.run_sheet, force=request.force, quiet=request.quiet)
    elif request.run_sheet is not None:
        why = "no more episodes are needed" if plan.extra == 0 else "no plan reaches the goal"
        said(f"no run sheet written to {request.run_sheet}: {why}", quiet=request.quiet)
    return EXIT_OK


def register(app: typer.Typer) -> None:
    """Add the command to the app."""
    app.command("trials", short_help="How many more episodes until the winner is clear.")(trials)
