"""``collabassess ingest BAG --map MAP``: a ROS bag's experiment as the experiment CSV."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Annotated

import typer

from collabassess.cli.errors import EXIT_OK, UsageProblem, run_command
from collabassess.cli.options import (
    ForceOption,
    MapOption,
    OutputFileOption,
    QuietOption,
    report_warnings,
)
from collabassess.cli.output import emit

__all__ = ["IngestRequest", "ingest", "register", "run_ingest"]


def ingest(
    bag: Annotated[
        Path,
        typer.Argument(
            metavar="BAG",
            help="ROS 1 .bag, ROS 2 bag folder (metadata.yaml), or one .mcap / .db3 file.",
        ),
    ],
    bag_map: MapOption = None,
    spec: Annotated[
        Path | None,
        typer.Option(
            "--spec", metavar="SPEC", help="Check the map's actions, task plan and factors."
        ),
    ] = None,
    output: OutputFileOption = None,
    force: ForceOption = False,
    quiet: QuietOption = False,
) -> None:
    """Turn a ROS bag into the experiment CSV that evaluate --data reads."""
    request = IngestRequest(
        bag=bag, bag_map=bag_map, spec=spec, output=output, force=force, quiet=quiet
    )
    raise typer.Exit(run_ingest(request))


@dataclass(frozen=True, kw_only=True)
class IngestRequest:
    """What ``ingest`` was asked: one field per option, the command line's defaults."""

    bag: Path
    bag_map: Path | None = None
    spec: Path | None = None
    output: Path | None = None
    force: bool = False
    quiet: bool = False


def run_ingest(request: IngestRequest) -> int:
    """Run ``ingest`` as asked; the exit code (errors are reported on stderr).

    Parameters
    ----------
    request : IngestRequest
        The options, by keyword.

    Returns
    -------
    int
        0 on success, 2 for unusable input.
    """
    return run_command(lambda: _ingest(request))


def _ingest(request: IngestRequest) -> int:
    from collabassess.data.rosbag import ingest_bag

    if request.bag_map is None:
        raise UsageProblem("ingest needs --map MAP: which topic is which spec action (docs/ros.md)")
    loaded = None
    if request.spec is not None:
        from collabassess.engine.check import load_spec

        loaded = load_spec(request.spec)
    ingested = ingest_bag(request.bag, request.bag_map, loaded)
    report_warnings(ingested.notes, [], quiet=request.quiet)
    emit(ingested.csv.text, request.output, force=request.force, quiet=request.quiet)
    return EXIT_OK


def register(app: typer.Typer) -> None:
    """Add the command to the app."""
    app.command("ingest", short_help="Turn a ROS bag into the experiment CSV (--map).")(ingest)
