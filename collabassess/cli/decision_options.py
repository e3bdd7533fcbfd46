"""``evaluate --horizon T [--from cold|steady] [--target N] [--shares]``: the decision figures.

The flags are checked here (a bad value exits 2 with what to give instead),
and an evaluation asked for them is swept in memory and rendered by
:mod:`collabassess.report.decision`.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from enum import StrEnum
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from collabassess.cli.errors import EXIT_OK, UsageProblem

if TYPE_CHECKING:
    from collabassess.engine.decision import DecisionRequest
    from collabassess.engine.evaluate import Evaluation
    from collabassess.markov.transient import Start
    from collabassess.report.streamed import SweepRequest

__all__ = [
    "DECISION_VARIANT_LIMIT",
    "DecisionFlags",
    "HorizonOption",
    "HorizonStart",
    "SharesOption",
    "StartOption",
    "TargetOption",
    "decision_sweep",
    "evaluate_in_memory",
]

#: Variants whose decision figures one run computes (each horizon takes up to a second).
DECISION_VARIANT_LIMIT = 10_000


class HorizonStart(StrEnum):
    """Where a horizon starts."""

    cold = "cold"
    steady = "steady"


HorizonOption = Annotated[
    str | None,
    typer.Option(
        "--horizon",
        metavar="DURATION",
        help="Also give the good products N(T) in this horizon (8h, 90min, 3600s): E[N], sd, "
        "P(N >= --target) and E[time to the first product]. Either semantics; with --data, "
        "each experiment's from its measured information (thesis semantics).",
    ),
]
StartOption = Annotated[
    HorizonStart | None,
    typer.Option(
        "--from",
        help="With --horizon: start in setup (cold, the default) or in steady state.",
    ),
]
TargetOption = Annotated[
    int | None,
    typer.Option("--target", metavar="N", help="With --horizon: also give P(N(T) >= N)."),
]
SharesOption = Annotated[
    bool,
    typer.Option(
        "--shares",
        help="Also give where the time goes: setup, troubleshooting, productive and wasted "
        "shares, the OEE split and each agent's busy and idle share. Either semantics; with "
        "--data, each experiment's from its measured information (thesis semantics, no agents).",
    ),
]


@dataclass(frozen=True)
class DecisionFlags:
    """The flags as typed, checked by :meth:`request`."""

    horizon: str | None = None
    start: HorizonStart | None = None
    target: int | None = None
    shares: bool = False

    def request(
        self, semantics: str, data: Path | None, output_format: str
    ) -> DecisionRequest | None:
        """The library's request (None when no flag asks for one).

        Raises
        ------
        UsageProblem
            A bad or lonely flag, --data under the concurrent semantics, or Parquet.
        """
        if self.horizon is None:
            for flag, given in (("--from", self.start), ("--target", self.target)):
                if given is not None:
                    raise UsageProblem(f"{flag} needs --horizon (e.g. --horizon 8h)")
            if not self.shares:
                return None
        from collabassess.engine.decision import DecisionRequest
        from collabassess.units import parse_duration

        which = "--horizon" if self.horizon is not None else "--shares"
        if data is not None and semantics != "thesis":
            raise UsageProblem(
                f"{which} with --data comes from the thesis chain of each experiment's measured "
                "information; drop --semantics concurrent"
            )
        if output_format == "parquet":
            raise UsageProblem(f"{which} is not written to Parquet; use -f csv")
        if self.target is not None and self.target < 0:
            raise UsageProblem(f"--target must be a count >= 0, got {self.target}")
        seconds = None
        if self.horizon is not None:
            try:
                seconds = parse_duration(self.horizon)
            except ValueError as exc:
                raise UsageProblem(f"--horizon: {exc}") from None
            if not self.horizon.strip().rstrip("0123456789.eE+-").strip():
                # "8" is more often 8 hours meant than 8 seconds: the unit is asked for.
                raise UsageProblem(
                    f"--horizon {self.horizon}: give the unit, e.g. {self.horizon}h for hours, "
                    f"{self.horizon}min or {self.horizon}s"
                )
        start: Start = "steady" if self.start is HorizonStart.steady else "cold"
        return DecisionRequest(seconds, start, self.target, self.shares)


def decision_sweep(
    sweep: SweepRequest,
    decision: DecisionRequest,
    output_format: str,
    output: Path | None,
    *,
    force: bool,
    quiet: bool,
) -> int:
    """Sweep in memory (every variant for CSV and --all) and write the output with the figures.

    Raises
    ------
    LimitError
        More than :data:`DECISION_VARIANT_LIMIT` variants would get the figures.
    """
    from collabassess.cli.output import emit
    from collabassess.cli.terminal import table_style
    from collabassess.report.decision import render_decision

    evaluation = evaluate_in_memory(sweep, output_format, "the horizon and time shares")
    style = table_style(output, sys.stdout)
    text = render_decision(evaluation, output_format, decision, style=style)
    emit(text, output, force=force, quiet=quiet)
    return EXIT_OK


def evaluate_in_memory(sweep: SweepRequest, output_format: str, figures: str) -> Evaluation:
    """The sweep's variants in memory: every one for CSV and --all, else the --top shown.

    Raises
    ------
    LimitError
        More than :data:`DECISION_VARIANT_LIMIT` variants would get ``figures``.
    """
    from dataclasses import replace

    from collabassess.exception import LimitError

    plans = sweep.plans()
    total = sum(p.selection.count for p in plans)
    every = sweep.every_variant or output_format == "csv"
    shown = total if every else sum(min(sweep.top, p.selection.count) for p in plans)
    if shown > DECISION_VARIANT_LIMIT:
        raise LimitError(
            f"{figures} of {shown:,} variants are too many for one run "
            f"(at most {DECISION_VARIANT_LIMIT:,}); fix some factors with --where or --variant"
        )
    if every:
        sweep = replace(sweep, top=max(total, 1))
    return sweep.evaluate()
