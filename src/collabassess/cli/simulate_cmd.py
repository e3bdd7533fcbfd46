"""``collabassess simulate pih``: the two case studies, headless, end to end."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated

import typer

from collabassess.cli.errors import EXIT_OK, UsageProblem, run_command

simulate_app = typer.Typer(help="Simulate the thesis's case studies headless, end to end.",
                           no_args_is_help=True)


@simulate_app.command("pih")
def pih(
    seed: Annotated[int, typer.Option("--seed", help="Seed of the random generator.")] = 2026,
    replicates: Annotated[int, typer.Option("--replicates", help="Episodes per experiment.")
                          ] = 50,
    out: Annotated[Path, typer.Option("--out", help="Output folder.")] = Path("pih-results"),
    jobs: Annotated[int, typer.Option("--jobs", help="Worker processes (same results as 1).")
                    ] = 1,
    no_plots: Annotated[bool, typer.Option("--no-plots", help="Skip the PNG plots.")] = False,
    force: Annotated[bool, typer.Option("--force", help="Write into a non-empty folder.")
                     ] = False,
    quiet: Annotated[bool, typer.Option("--quiet", "-q")] = False,
) -> None:
    """Vision-based dual-arm peg-in-hole (thesis chapter 4): the 24 experiments of Table 4.1."""

    def body() -> int:
        from collabassess.cases.pih.run import assess_pih, simulate_runs
        from collabassess.cli.progress import progress_bar
        from collabassess.fileio import OutputExists, write_atomic
        from collabassess.report.analysis import clean_json
        from collabassess.report.study import write_study

        if replicates < 2:
            raise UsageProblem(f"--replicates must be at least 2, got {replicates}")
        if jobs < 1:
            raise UsageProblem(f"--jobs must be at least 1, got {jobs}")
        if out.exists() and any(out.iterdir()) and not force:
            raise OutputExists(f"{out} exists and is not empty; pass --force to write into it")
        with progress_bar("simulating", quiet=quiet) as update:
            runs = simulate_runs(seed, replicates, jobs, progress=update)
        out.mkdir(parents=True, exist_ok=True)
        runs_path = out / "runs.csv"
        write_atomic(runs_path, runs, force=True)
        with progress_bar("assessing", quiet=quiet) as update:
            study, outcome = assess_pih(runs_path, runs, seed, replicates, progress=update)
        if not no_plots:
            from collabassess.cases.pih.study import PUBLISHED
            from collabassess.report.plots import pih_comparison_plot

            pih_comparison_plot(outcome.results["experiments"], PUBLISHED,
                                out / "plots" / "pih_comparison.png")
        write_study(study, out, force=True, plots=not no_plots, preamble=outcome.report_preamble,
                    extra_files={"results.json": clean_json(outcome.results),
                                 "study.json": clean_json(study.to_dict())})
        if not quiet:
            agree = sum(m["agrees"] for m in outcome.results["monte_carlo"])
            print(f"simulated 24 experiments x {replicates} episodes (seed {seed}); "
                  f"Monte Carlo agrees with the CTMC on {agree}/24; wrote {out}/report.md",
                  file=sys.stderr)
        return EXIT_OK

    raise typer.Exit(run_command(body))


def register(app: typer.Typer) -> None:
    app.add_typer(simulate_app, name="simulate")
