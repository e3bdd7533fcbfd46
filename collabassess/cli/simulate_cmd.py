"""``collabassess simulate pih``: the two case studies, headless, end to end."""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated

import typer

from collabassess.cli.errors import EXIT_OK, UsageProblem, run_command
from collabassess.cli.options import (
    ForceOption,
    OutputFolderOption,
    QuietOption,
    SchedulerOption,
)

__all__ = [
    "MaskingRequest",
    "PihRequest",
    "masking",
    "pih",
    "register",
    "run_masking",
    "run_pih",
]

simulate_app = typer.Typer(
    context_settings={"help_option_names": ["-h", "--help"]},
    help="Simulate the thesis's case studies headless, end to end.",
    no_args_is_help=True,
)


@simulate_app.command("pih", short_help="Peg-in-hole (chapter 4), simulated end to end.")
def pih(
    seed: Annotated[
        int, typer.Option("--seed", min=0, help="Seed of the random generator (>= 0).")
    ] = 2026,
    replicates: Annotated[int, typer.Option("--replicates", help="Episodes per experiment.")] = 50,
    out: OutputFolderOption = Path("pih-results"),
    jobs: Annotated[int, typer.Option("--jobs", help="Worker processes (same results as 1).")] = 1,
    no_plots: Annotated[bool, typer.Option("--no-plots", help="Skip the PNG plots.")] = False,
    force: ForceOption = False,
    quiet: QuietOption = False,
    scheduler: SchedulerOption = None,
) -> None:
    """Vision-based dual-arm peg-in-hole (thesis chapter 4): the 24 experiments of Table 4.1."""
    request = PihRequest(
        seed=seed,
        replicates=replicates,
        out=out,
        jobs=jobs,
        no_plots=no_plots,
        force=force,
        quiet=quiet,
        scheduler=scheduler,
    )
    raise typer.Exit(run_pih(request))


@dataclass(frozen=True, kw_only=True)
class PihRequest:
    """What ``simulate pih`` was asked: one field per option, the command line's defaults."""

    seed: int = 2026
    replicates: int = 50
    out: Path = Path("pih-results")
    jobs: int = 1
    no_plots: bool = False
    force: bool = False
    quiet: bool = False
    scheduler: str | None = None


def run_pih(request: PihRequest) -> int:
    """Run ``simulate pih`` as asked; the exit code (errors are reported on stderr).

    Parameters
    ----------
    request : PihRequest
        The options, by keyword.

    Returns
    -------
    int
        0 on success, 2 for unusable input.
    """
    return run_command(lambda: _pih(request))


def _pih_runs(request: PihRequest) -> str:
    """The simulated runs CSV, once the options are checked and the folder is usable."""
    from collabassess.cases.pih.run import simulate_runs
    from collabassess.cli.progress import progress_bar
    from collabassess.fileio import check_folder

    # The counts (--replicates >= 2, --jobs >= 1) are the library's to check, before it connects.
    if request.scheduler is not None and request.jobs > 1:
        raise UsageProblem("give --jobs (this machine) or --scheduler (a cluster), not both")
    check_folder(request.out, force=request.force)
    with progress_bar("simulating", quiet=request.quiet) as update:
        return simulate_runs(
            request.seed,
            request.replicates,
            request.jobs,
            progress=update,
            scheduler=request.scheduler,
        )


def _pih(request: PihRequest) -> int:
    from collabassess.cases.pih.run import assess_pih
    from collabassess.cli.progress import progress_bar
    from collabassess.fileio import prepare_folder, write_atomic
    from collabassess.report.documents import study_document
    from collabassess.report.jsonout import json_document
    from collabassess.report.study import write_study

    out, seed, replicates, quiet = request.out, request.seed, request.replicates, request.quiet
    runs = _pih_runs(request)
    runs_path = out / "runs.csv"
    with progress_bar("assessing", quiet=quiet) as update:
        study, outcome = assess_pih(runs_path, runs, seed, replicates, progress=update)
    warnings = study.evaluation.spec.warnings
    prepare_folder(out, force=request.force)
    write_atomic(runs_path, runs, force=True)
    if not request.no_plots:
        from collabassess.cases.pih.study import PUBLISHED
        from collabassess.report.plots import pih_comparison_plot

        pih_comparison_plot(
            outcome.results["experiments"], PUBLISHED, out / "plots" / "pih_comparison.png"
        )
    write_study(
        study,
        out,
        force=True,
        plots=not request.no_plots,
        preamble=outcome.report_preamble,
        extra_files={
            "results.json": json_document("simulate-pih", outcome.results, warnings),
            "study.json": json_document("report", study_document(study), warnings),
        },
    )
    if not quiet:
        agree = sum(m["agrees"] for m in outcome.results["monte_carlo"])
        print(
            f"simulated 24 experiments x {replicates} episodes (seed {seed}); "
            f"Monte Carlo agrees with the CTMC on {agree}/24; wrote {out}/report.md",
            file=sys.stderr,
        )
    return EXIT_OK


def register(app: typer.Typer) -> None:
    """Add the ``simulate`` group to the app."""
    app.add_typer(
        simulate_app,
        name="simulate",
        short_help="Simulate the two case studies of the thesis, headless.",
    )


@simulate_app.command("masking", short_help="Masking by telemanipulation (chapter 5), simulated.")
def masking(
    seed: Annotated[
        int, typer.Option("--seed", min=0, help="Seed of the random generator (>= 0).")
    ] = 2026,
    episodes: Annotated[int, typer.Option("--episodes", help="Optimisation episodes.")] = 5,
    participants: Annotated[
        int, typer.Option("--participants", help="Virtual user study size.")
    ] = 10,
    out: OutputFolderOption = Path("masking-results"),
    no_plots: Annotated[bool, typer.Option("--no-plots", help="Skip the PNG plots.")] = False,
    force: ForceOption = False,
    quiet: QuietOption = False,
) -> None:
    """Aerospace masking taught by telemanipulation (thesis chapter 5), simulated.

    FCAM, skill recognition, force optimisation and a virtual user study.
    """
    request = MaskingRequest(
        seed=seed,
        episodes=episodes,
        participants=participants,
        out=out,
        no_plots=no_plots,
        force=force,
        quiet=quiet,
    )
    raise typer.Exit(run_masking(request))


@dataclass(frozen=True, kw_only=True)
class MaskingRequest:
    """What ``simulate masking`` was asked: one field per option, the command line's defaults."""

    seed: int = 2026
    episodes: int = 5
    participants: int = 10
    out: Path = Path("masking-results")
    no_plots: bool = False
    force: bool = False
    quiet: bool = False


def run_masking(request: MaskingRequest) -> int:
    """Run ``simulate masking`` as asked; the exit code (errors are reported on stderr).

    Parameters
    ----------
    request : MaskingRequest
        The options, by keyword.

    Returns
    -------
    int
        0 on success, 2 for unusable input.
    """
    return run_command(lambda: _masking(request))


def _masking(request: MaskingRequest) -> int:
    from collabassess.cases.masking.study import (
        demonstration_csv,
        episodes_csv,
        masking_markdown,
        masking_plots,
        user_study_csv,
    )
    from collabassess.cases.masking.study import run_masking as simulate_masking
    from collabassess.cli.progress import progress_bar
    from collabassess.fileio import check_folder, prepare_folder, write_atomic
    from collabassess.report.jsonout import json_document

    out, quiet = request.out, request.quiet
    if request.episodes < 1 or request.participants < 2:
        raise UsageProblem("--episodes must be >= 1 and --participants >= 2")
    check_folder(out, force=request.force)
    with progress_bar("masking", quiet=quiet) as update:
        outcome = simulate_masking(
            request.seed, request.episodes, request.participants, progress=update
        )
    prepare_folder(out, force=request.force)
    write_atomic(out / "user_study.csv", user_study_csv(outcome.user_study), force=True)
    files = {
        "demonstration.csv": demonstration_csv(outcome),
        "episodes.csv": episodes_csv(outcome),
        "results.json": json_document("simulate-masking", outcome.results),
        "report.md": masking_markdown(outcome),
    }
    for name, text in files.items():
        write_atomic(out / name, text, force=True)
    if not request.no_plots:
        masking_plots(outcome, out / "plots")
    if not quiet:
        r = outcome.results
        print(
            f"masking: RMS {r['rms'][0]:.2f} -> {r['rms'][-1]:.2f} N "
            f"({100 * r['rms_reduction']:.1f} % less); recognition "
            f"{100 * r['recognition']['corrected_accuracy']:.2f} %; wrote {out}/report.md",
            file=sys.stderr,
        )
    return EXIT_OK
