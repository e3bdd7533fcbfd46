"""Options that several commands share, defined once: one name per concept.

- ``-o/--output`` names what a command writes: a file (``-`` is standard
  output) or, for ``report`` and ``simulate``, a folder (``--out`` is kept as
  another name there).
- ``--force`` lets an existing regular file (or a non-empty folder) be
  replaced; nothing else is ever replaced.
- ``--response COLUMN`` is the column an analysis is about.
- ``--where COLUMN=VALUE`` keeps the rows (or, for ``evaluate``, the
  variants) that match; ``--variant FACTOR=on,...`` picks one variant, the
  factors not named being off.
- ``-q/--quiet`` silences everything on stderr but errors; otherwise every
  file written is listed there.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from dataclasses import dataclass
from enum import StrEnum
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from collabassess.cli.completion import (
    complete_column,
    complete_factor_levels,
    complete_task_plan,
)
from collabassess.diagnostics import Diagnostic, Severity
from collabassess.markov.limits import DEFAULT_MAX_STATES

if TYPE_CHECKING:
    from collabassess.engine.options import EvaluationOptions

__all__ = [
    "MAX_STATES",
    "AlphaOption",
    "BudgetOption",
    "ChainFlags",
    "CvOption",
    "Distribution",
    "DistributionOption",
    "ForceOption",
    "IgnoreOption",
    "MapOption",
    "MaxStatesOption",
    "Method",
    "MethodOption",
    "ModelFlags",
    "OutputFileOption",
    "OutputFolderOption",
    "PrecisionOption",
    "QuietOption",
    "RankBy",
    "RankByOption",
    "ResponseOption",
    "SchedulerOption",
    "Semantics",
    "SemanticsOption",
    "StrictOption",
    "TaskPlanOption",
    "TextOrJson",
    "TextOrJsonOption",
    "VariantOption",
    "WhereOption",
    "evaluation_options",
    "not_stdout",
    "report_warnings",
    "said",
    "without_ignored",
]


class Semantics(StrEnum):
    """How a task plan becomes a chain."""

    thesis = "thesis"
    concurrent = "concurrent"


class Distribution(StrEnum):
    """Time distributions of the concurrent semantics (exact methods need phase-type)."""

    phase_type = "phase-type"
    gamma = "gamma"
    lognormal = "lognormal"
    deterministic = "deterministic"


class RankBy(StrEnum):
    """What ``evaluate`` and ``report`` rank the variants by."""

    apr = "apr"
    npv = "npv"
    cost_per_part = "cost-per-part"
    payback = "payback"


RankByOption = Annotated[
    RankBy,
    typer.Option(
        "--rank-by",
        help="Rank (and pick each plan's best, and --top) by APR (high to low, the thesis), "
        "NPV (high to low), cost per part (low to high) or discounted payback (short to "
        "long, never last); the money keys need the spec's economics.",
    ),
]


class TextOrJson(StrEnum):
    """Output formats of the analysis commands."""

    text = "text"
    json = "json"


TextOrJsonOption = Annotated[TextOrJson, typer.Option("--format", "-f", help="text or json.")]

SchedulerOption = Annotated[
    str | None,
    typer.Option(
        "--scheduler",
        metavar="ADDRESS",
        help="Dask distributed scheduler (tcp://host:8786): spread the work over its "
        "workers; results are identical to a local run. Needs collabassess[dask].",
    ),
]

OutputFileOption = Annotated[
    Path | None,
    typer.Option(
        "--output",
        "-o",
        metavar="FILE",
        help="Write to this file instead of standard output ('-' is standard output); an "
        "existing file needs --force.",
    ),
]


def not_stdout(value: Path | None) -> Path | None:
    """Refuse ``-`` for an option that writes a file or folder that cannot be standard output.

    Without this, ``-`` would quietly become a file (or folder) named ``-``.
    """
    if value is not None and str(value) == "-":
        raise typer.BadParameter(
            "'-' (standard output) is not possible here: this writes files of its own or a "
            "second output beside the main one; give a path"
        )
    return value


OutputFolderOption = Annotated[
    Path,
    typer.Option(
        "--output",
        "-o",
        "--out",
        metavar="FOLDER",
        help="Folder to write into; one that holds files needs --force.",
        callback=not_stdout,
    ),
]
MapOption = Annotated[
    Path | None,
    typer.Option(
        "--map",
        metavar="MAP",
        help="Topic map (YAML) of a ROS bag: which action server or event is which spec "
        "action, what starts an episode, the experiment (docs/ros.md).",
    ),
]
ForceOption = Annotated[
    bool,
    typer.Option(
        "--force",
        help="Replace existing output files (regular files only; their permissions are kept).",
    ),
]
QuietOption = Annotated[
    bool, typer.Option("--quiet", "-q", help="Print nothing on stderr but errors.")
]
ResponseOption = Annotated[
    str,
    typer.Option(
        "--response",
        metavar="COLUMN",
        help="The column analysed.",
        autocompletion=complete_column,
    ),
]
WhereOption = Annotated[
    list[str] | None,
    typer.Option(
        "--where",
        metavar="COLUMN=VALUE",
        help="Keep only the rows where COLUMN equals VALUE (repeatable).",
    ),
]
AlphaOption = Annotated[
    float, typer.Option("--alpha", help="Significance level of the tests, in (0, 1).")
]
TaskPlanOption = Annotated[
    str | None,
    typer.Option(
        "--task-plan",
        "-t",
        metavar="ID",
        help="The task plan (may be left out when the spec has one).",
        autocompletion=complete_task_plan,
    ),
]
VariantOption = Annotated[
    str | None,
    typer.Option(
        "--variant",
        metavar="FACTOR=on|off,...",
        help="The variant: the factors named as given, the others off.",
        autocompletion=complete_factor_levels,
    ),
]
StrictOption = Annotated[
    bool, typer.Option("--strict", help="Warnings count as findings: exit 1 on any warning.")
]
IgnoreOption = Annotated[
    list[str] | None,
    typer.Option(
        "--ignore", metavar="CODE", help="Leave out findings with this code (repeatable)."
    ),
]
SemanticsOption = Annotated[
    Semantics,
    typer.Option(
        "--semantics",
        help="thesis: the chain of equivalent sub-plans (reproduces the thesis); concurrent: "
        "every action a node, phase-type times, abort at a failing check.",
    ),
]
CvOption = Annotated[
    float | None,
    typer.Option(
        "--cv", help="Coefficient of variation of every action's time (overrides the spec)."
    ),
]
MaxStatesOption = Annotated[
    int,
    typer.Option(
        "--max-states",
        help="Largest exact chain (of one part of a plan) under the concurrent semantics.",
    ),
]


class Method(StrEnum):
    """How the concurrent semantics answers a variant."""

    auto = "auto"
    exact = "exact"
    monte_carlo = "monte-carlo"


MethodOption = Annotated[
    Method,
    typer.Option(
        "--method",
        help="Concurrent semantics: auto (exact where it applies and fits --max-states, "
        "else Monte Carlo to --precision), exact (or refuse), monte-carlo.",
    ),
]
PrecisionOption = Annotated[
    float,
    typer.Option(
        "--precision",
        metavar="REL",
        help="Monte Carlo answers: stop when the 95 % interval's half-width is at most "
        "this fraction of the APR.",
    ),
]
BudgetOption = Annotated[
    float | None,
    typer.Option(
        "--budget",
        metavar="SECONDS",
        help="Monte Carlo answers: stop after this many seconds per variant even if "
        "--precision is not reached (the result says the precision reached).",
    ),
]
DistributionOption = Annotated[
    Distribution,
    typer.Option(
        "--distribution",
        help="Times under the concurrent semantics: phase-type (the two-moment fit the "
        "exact methods solve), gamma or lognormal (Monte Carlo only), deterministic.",
    ),
]
#: The default of --max-states.
MAX_STATES = DEFAULT_MAX_STATES


def evaluation_options(
    semantics: Semantics,
    cv: float | None,
    max_states: int,
    monte_carlo: int | None = None,
    seed: int = 2026,
    distribution: Distribution = Distribution.phase_type,
    method: Method = Method.auto,
    precision: float = 1e-3,
    budget: float | None = None,
) -> EvaluationOptions:
    """The library's options from the flags; a bad value is refused naming its flag."""
    from collabassess.cli.errors import UsageProblem
    from collabassess.engine.options import EvaluationOptions

    # The ranges (--cv, --max-states, --monte-carlo, --precision, --budget) are checked
    # once, by EvaluationOptions: its error names the option, which the CLI shows as the flag.
    if semantics is Semantics.thesis and method is not Method.auto:
        raise UsageProblem(
            "--method is for --semantics concurrent: the thesis semantics is always "
            "answered exactly, by its closed form"
        )
    return EvaluationOptions(
        semantics.value,
        cv,
        max_states,
        monte_carlo,
        seed,
        distribution.value,
        method.value,
        precision,
        time_budget=budget,
    )


@dataclass(frozen=True, kw_only=True)
class ChainFlags:
    """The flags that choose the chain: --semantics, --cv, --max-states (the command's defaults).

    A command's request inherits them, so every command that builds a chain
    takes them by the same names and turns them into the library's options in
    one place (:meth:`options`).
    """

    semantics: Semantics = Semantics.thesis
    cv: float | None = None
    max_states: int = MAX_STATES

    def options(self) -> EvaluationOptions:
        """The library's evaluation options (a bad value is refused naming its flag)."""
        return evaluation_options(self.semantics, self.cv, self.max_states)


@dataclass(frozen=True, kw_only=True)
class ModelFlags(ChainFlags):
    """:class:`ChainFlags` and how a concurrent variant is answered: --method, --precision."""

    method: Method = Method.auto
    precision: float = 1e-3

    def options(self) -> EvaluationOptions:
        """The library's evaluation options (a bad value is refused naming its flag)."""
        return evaluation_options(
            self.semantics, self.cv, self.max_states, method=self.method, precision=self.precision
        )


def without_ignored(findings: Sequence[Diagnostic], ignore: Sequence[str]) -> list[Diagnostic]:
    """The findings whose code is not in ``ignore``."""
    return [d for d in findings if d.code not in set(ignore)]


def report_warnings(
    findings: Sequence[Diagnostic], ignore: Sequence[str], *, quiet: bool = False
) -> list[Diagnostic]:
    """Print the warnings that are not ignored to stderr; return them."""
    from collabassess.cli.terminal import diagnostic_line

    shown = [d for d in without_ignored(findings, ignore) if d.severity is Severity.WARNING]
    if not quiet:
        for warning in shown:
            print(diagnostic_line(warning, sys.stderr), file=sys.stderr)
    return shown


def said(message: str, *, quiet: bool) -> None:
    """A line for the user on stderr (what was written, a note), unless quiet."""
    if not quiet:
        print(f"collabassess: {message}", file=sys.stderr)
