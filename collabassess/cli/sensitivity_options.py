"""``evaluate --sensitivity [--plot FOLDER]``: what to improve, as ranked levers per variant.

The evaluation is swept in memory (like the decision figures, with which it
combines), each shown variant's levers computed by
:mod:`collabassess.engine.sensitivity` and added to the output by
:mod:`collabassess.report.levers`; ``--plot`` writes a tornado plot per
variant that has levers.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from collabassess.cli.decision_options import evaluate_in_memory
from collabassess.cli.errors import EXIT_OK, UsageProblem
from collabassess.cli.options import said

if TYPE_CHECKING:
    from collabassess.engine.decision import DecisionRequest
    from collabassess.report.streamed import SweepRequest

__all__ = ["PlotFolderOption", "SensitivityOption", "check_sensitivity", "levers_sweep"]

SensitivityOption = Annotated[
    bool,
    typer.Option(
        "--sensitivity",
        help="Also give what to improve: each variant's exact sensitivities of APR and NPV to "
        "every action's time and success rate, ranked as improvement levers.",
    ),
]
PlotFolderOption = Annotated[
    Path | None,
    typer.Option(
        "--plot",
        metavar="FOLDER",
        help="With --sensitivity: also write a tornado plot of each shown variant's levers "
        "into this folder (existing ones need --force).",
    ),
]


def check_sensitivity(
    sensitivity: bool, plot: Path | None, data: Path | None, output_format: str
) -> None:
    """Refuse the flags where they cannot apply.

    Raises
    ------
    UsageProblem
        ``--plot`` without ``--sensitivity``, or ``--sensitivity`` with --data or Parquet.
    """
    if plot is not None and not sensitivity:
        raise UsageProblem("--plot draws the levers: add --sensitivity")
    if not sensitivity:
        return
    if data is not None:
        raise UsageProblem("--sensitivity is for the spec's variants; it has no effect with --data")
    if output_format == "parquet":
        raise UsageProblem("--sensitivity is not written to Parquet; use -f csv")


def _file_name(label: str) -> str:
    return "levers_" + re.sub(r"[^A-Za-z0-9_.+-]+", "_", label).strip("_") + ".png"


def levers_sweep(
    sweep: SweepRequest,
    decision: DecisionRequest | None,
    output_format: str,
    output: Path | None,
    plot: Path | None,
    *,
    force: bool,
    quiet: bool,
) -> int:
    """Sweep in memory and write the output with the levers (and the decision figures, if asked).

    Raises
    ------
    LimitError
        More variants than one in-memory run takes.
    """
    from collabassess.cli.output import check_output, emit
    from collabassess.engine.sensitivity import evaluation_sensitivities
    from collabassess.fileio import check_fill_folder
    from collabassess.report.decision import render_decision
    from collabassess.report.evaluation import EVALUATION_RENDERERS
    from collabassess.report.levers import with_levers

    evaluation = evaluate_in_memory(sweep, output_format, "the sensitivities")
    found = list(evaluation_sensitivities(evaluation))
    base = (
        render_decision(evaluation, output_format, decision)
        if decision is not None
        else EVALUATION_RENDERERS[output_format](evaluation)
    )
    plotted = [s for s in found if s.levers] if plot is not None else []
    if plot is not None and check_fill_folder(plot):  # each plot checked before any writing
        for sensitivity in plotted:
            check_output(plot / _file_name(sensitivity.label), force=force)
    emit(with_levers(base, output_format, found), output, force=force, quiet=quiet)
    if plot is not None:
        from collabassess.report.plots import tornado_plot

        for sensitivity in plotted:
            path = tornado_plot(sensitivity, plot / _file_name(sensitivity.label), force=force)
            said(f"wrote {path}", quiet=quiet)
    return EXIT_OK
