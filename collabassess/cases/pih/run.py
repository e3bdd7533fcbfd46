"""`simulate pih`: the 24 experiments of Table 4.1 simulated and assessed end to end."""

from __future__ import annotations

import contextlib
import functools
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from collabassess.analysis.study import StudyAssessment, TTestRequest, WhatIfRequest, assess_study
from collabassess.cases.pih.episodes import (
    DEFAULT_PARAMETERS,
    PhysicalParameters,
    simulate_experiment,
)
from collabassess.cases.pih.study import (
    PUBLISHED,
    PUBLISHED_REPLICATES,
    table_4_1,
    wilson_interval,
)
from collabassess.data.table import CsvText
from collabassess.engine.check import load_spec
from collabassess.exception import ParameterError
from collabassess.markov.montecarlo import ratio_interval
from collabassess.parallel import Runner, check_jobs, connect_runner
from collabassess.report.serialize import anova_dict, ttest_dict, whatif_dict
from collabassess.resources import bundled_display_name, bundled_spec_path
from collabassess.results import ExperimentResult
from collabassess.simulate.episodes import EpisodeRow, rows_to_csv
from collabassess.taskspec.spec import Spec

__all__ = [
    "MIN_REPLICATES",
    "PihOutcome",
    "assess_pih",
    "pih_spec",
    "simulate_runs",
    "throughput_interval",
]


@functools.cache
def pih_spec() -> Spec:
    """The bundled peg-in-hole spec, checked for errors (once per process).

    The simulation shows no spec warnings, so it skips searching for them.
    """
    return load_spec(bundled_spec_path(), bundled_display_name(), warnings=False)


def _simulate_one(args: tuple[int, int, int, PhysicalParameters]) -> list[EpisodeRow]:
    index, seed, replicates, params = args
    experiment = table_4_1()[index]
    child = np.random.SeedSequence(seed).spawn(len(table_4_1()))[index]
    spec = pih_spec()
    return simulate_experiment(
        spec,
        experiment.task_plan,
        experiment.variant,
        replicates,
        np.random.default_rng(child),
        experiment.name,
        params,
    )


#: The fewest replicates per experiment: the study's t-tests need two episodes in each.
MIN_REPLICATES = 2


def simulate_runs(
    seed: int,
    replicates: int,
    jobs: int = 1,
    params: PhysicalParameters = DEFAULT_PARAMETERS,
    progress: Callable[[int, int, str], None] | None = None,
    runner: Runner | None = None,
    scheduler: str | None = None,
) -> str:
    """The long runs CSV of all 24 experiments.

    Each experiment has its own spawned random stream, so the result does not
    depend on ``jobs`` or on the ``runner`` (local processes or a Dask cluster).
    Without a ``runner``, one is made for ``scheduler`` (a Dask address) or
    ``jobs`` local processes, once the counts are checked, and closed at the end.

    Raises
    ------
    ParameterError
        ``replicates`` below 2 (the study's t-tests need two episodes per
        experiment) or ``jobs`` below 1, before any work or connection.
    """
    if replicates < MIN_REPLICATES:
        raise ParameterError(
            f"replicates={replicates} must be at least {MIN_REPLICATES}", parameter="replicates"
        )
    check_jobs(jobs)
    if runner is None:
        with contextlib.closing(connect_runner(scheduler, jobs)) as own:
            return simulate_runs(seed, replicates, jobs, params, progress, own)
    experiments = table_4_1()
    tasks = [(i, seed, replicates, params) for i in range(len(experiments))]
    results: list[list[EpisodeRow]] = []
    if progress:
        progress(0, len(tasks), experiments[0].name)
    for i, rows in enumerate(runner.map(_simulate_one, tasks)):
        results.append(rows)
        if progress:
            progress(i + 1, len(tasks), experiments[i].name)
    meta = {
        e.name: {
            "task_plan": e.task_plan,
            "configuration": e.configuration,
            "task": e.task,
            **{k: "on" if v else "off" for k, v in e.variant.items()},
        }
        for e in experiments
    }
    return rows_to_csv([row for rows in results for row in rows], meta)


def throughput_interval(good: list[int], elapsed: list[float]) -> tuple[float, float, float]:
    """Good products per second over episodes, with its 95 % interval (see ratio_interval)."""
    return ratio_interval(np.asarray(good, dtype=float), np.asarray(elapsed, dtype=float))


@dataclass
class PihOutcome:
    """The case study's own results: published vs simulated, conclusions, Monte Carlo."""

    results: dict[str, Any]
    report_preamble: str
    runs_csv: str


def assess_pih(
    runs_path: Path,
    runs_csv: str,
    seed: int,
    replicates: int,
    progress: Callable[[int, int, str], None] | None = None,
) -> tuple[StudyAssessment, PihOutcome]:
    """Assess the simulated runs like any study, then compare with the published tables.

    ``runs_csv`` is assessed in memory; ``runs_path`` is the name it goes by (where
    it will be written).
    """
    study = assess_study(
        pih_spec(),
        CsvText(str(runs_path), runs_csv),
        ttests=[TTestRequest(subplan, "#12", "#16", required=False) for subplan in ("SP3", "SP4")],
        whatifs=[WhatIfRequest("#8", "SP3", 1.0)],
        progress=progress,
    )
    assert study.measured is not None
    experiments, monte_carlo = _experiment_rows(study.measured.experiments)
    anova = {
        key.split("-")[1]: anova_dict(value)
        for key, value in study.anova.items()
        if key.startswith("RD-")
    }
    results = {
        "simulated": True,
        "seed": seed,
        "replicates": replicates,
        "experiments": experiments,
        "anova": anova,
        "ttests": {k: ttest_dict(v) for k, v in study.ttests.items()},
        "whatif": whatif_dict(next(iter(study.whatifs.values()))),
        "dominance": _dominance(experiments),
        "monte_carlo": monte_carlo,
        "conclusions": conclusions(experiments),
        "probabilities": conclusion_probabilities(
            experiments,
            {e.experiment: e.apr_draws for e in study.measured.experiments},
            [e.name for e in table_4_1()],
        ),
    }
    return study, PihOutcome(results, preamble(results), runs_csv)


def _experiment_rows(
    measured_experiments: Sequence[ExperimentResult],
) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """Per experiment of Table 4.1: its measured row, and its CTMC APR against the throughput.

    ``agrees`` says whether the CTMC APR lies inside the 95 % interval of the simulated
    throughput (good products per second of simulated time).
    """
    by_name = {e.experiment: e for e in measured_experiments}
    experiments: list[dict[str, Any]] = []
    monte_carlo: list[dict[str, Any]] = []
    for exp in table_4_1():
        measured = by_name[exp.name]
        rate, low, high = throughput_interval(measured.episode_good, measured.episode_time)
        experiments.append(
            {
                "id": exp.id,
                "configuration": exp.configuration,
                "task": exp.task,
                "SA": exp.SA,
                "SB": exp.SB,
                "SC": exp.SC,
                "total_time": measured.total_time,
                "success": measured.success,
                "apr": measured.apr,
                "apr_ci": [low, high],
                "episodes": measured.episodes,
            }
        )
        monte_carlo.append(
            {
                "id": exp.id,
                "apr_ctmc": measured.apr,
                "apr_mc": rate,
                "ci_low": low,
                "ci_high": high,
                "agrees": bool(low <= measured.apr <= high),
            }
        )
    return experiments, monte_carlo


def _dominance(experiments: list[dict[str, Any]]) -> dict[str, float]:
    """Per task, RD's best APR over RS's best (above 1: RD dominates)."""
    dominance: dict[str, float] = {}
    for task in ("T1", "T2"):
        best = {
            c: max(
                float(e["apr"])
                for e in experiments
                if e["configuration"] == c and e["task"] == task
            )
            for c in ("RD", "RS")
        }
        dominance[task] = best["RD"] / best["RS"]
    return dominance


def conclusions(experiments: list[dict[str, Any]]) -> dict[str, Any]:
    """The thesis's qualitative findings, checked on the simulated experiments."""

    def mean(values: list[float]) -> float:
        return sum(values) / len(values)

    rd = [e for e in experiments if e["configuration"] == "RD"]
    out: dict[str, Any] = {}
    out["rd_best_beats_rs_best"] = {
        task: max(e["apr"] for e in rd if e["task"] == task)
        > max(e["apr"] for e in experiments if e["configuration"] == "RS" and e["task"] == task)
        for task in ("T1", "T2")
    }
    out["sc_lowers_mean_apr"] = mean([e["apr"] for e in rd if e["SC"]]) < mean(
        [e["apr"] for e in rd if not e["SC"]]
    )
    gain = {}
    for task in ("T1", "T2"):
        on = mean([e["apr"] for e in rd if e["task"] == task and e["SA"]])
        off = mean([e["apr"] for e in rd if e["task"] == task and not e["SA"]])
        gain[task] = 100 * (on - off) / off
    out["sa_gain_percent"] = gain
    out["sa_helps_more_on_t2"] = gain["T2"] > gain["T1"]
    sb_on = mean([e["apr"] for e in rd if e["SB"]])
    sb_off = mean([e["apr"] for e in rd if not e["SB"]])
    out["sb_change_percent"] = 100 * (sb_on - sb_off) / sb_off
    out["sb_below_5_percent"] = abs(out["sb_change_percent"]) < 5
    return out


def conclusion_probabilities(
    experiments: list[dict[str, Any]], draws: dict[str, Any], names: list[str]
) -> dict[str, Any]:
    """How often each conclusion holds over the bootstrap draws of the APRs.

    Draw k of every experiment makes one joint draw (the experiments' streams
    are independent); each conclusion is evaluated on it as on the estimates.
    """
    samples = np.vstack([draws[n] for n in names])  # (24, draws)
    holds: dict[str, list[Any]] = {}
    for k in range(samples.shape[1]):
        drawn = [{**e, "apr": float(samples[i, k])} for i, e in enumerate(experiments)]
        for key, value in conclusions(drawn).items():
            yes_or_no = isinstance(value, bool) or (
                isinstance(value, dict) and all(isinstance(v, bool) for v in value.values())
            )
            if yes_or_no:
                holds.setdefault(key, []).append(value)
    out: dict[str, Any] = {}
    for key, values in holds.items():
        if isinstance(values[0], dict):
            out[key] = {t: float(np.mean([v[t] for v in values])) for t in values[0]}
        else:
            out[key] = float(np.mean(values))
    return out


def preamble(results: dict[str, Any]) -> str:
    """The study's Markdown page: simulated against published values, conclusions, Monte Carlo."""
    lines = [
        "# Simulated peg-in-hole study (thesis chapter 4)",
        "",
        "**All numbers here are simulated**: synthetic scenes, a simulated head depth "
        "sensor and hand cameras, and the detection algorithms of the thesis decide each "
        "pick and insertion; nothing was measured on a robot.",
        "",
        f"Seed {results['seed']}, {results['replicates']} replicates per experiment "
        f"(the thesis used {PUBLISHED_REPLICATES}).",
        "",
        "![simulated vs published APR](plots/pih_comparison.png)",
        "",
        "## Simulated vs published (Tables 4.2 and 4.3)",
        "",
        "| # | plan | SA | SB | SC | Σt (s) | thesis | Πr (%) | thesis [95 % Wilson] | "
        "APR (1/s) | thesis | diff |",
        "|---:|---|---|---|---|---:|---:|---:|---|---:|---:|---:|",
    ]
    lines += _published_rows(results["experiments"])
    lines += _conclusion_lines(results)
    lines += _monte_carlo_lines(results["monte_carlo"])
    return "\n".join(lines) + "\n\n"


def _published_rows(experiments: list[dict[str, Any]]) -> list[str]:
    """Table rows of each simulated experiment beside the thesis's (Tables 4.2 and 4.3)."""
    lines = []
    for e in experiments:
        total, success, apr = PUBLISHED[e["id"]]
        lo, hi = wilson_interval(success / 100 * PUBLISHED_REPLICATES, PUBLISHED_REPLICATES)
        mark = "" if lo <= e["success"] <= hi else " ⚠"
        lines.append(
            f"| {e['id']} | {e['configuration']}-{e['task']} | {_onoff(e['SA'])} | "
            f"{_onoff(e['SB'])} | {_onoff(e['SC'])} | {e['total_time']:.2f} | {total:.2f} | "
            f"{100 * e['success']:.1f}{mark} | {success} [{100 * lo:.1f}, {100 * hi:.1f}] | "
            f"{e['apr']:.4f} | {apr:.4f} | {100 * (e['apr'] - apr) / apr:+.1f} % |"
        )
    lines += [
        "",
        "⚠ marks a simulated Πr outside the 95 % Wilson interval of the thesis's "
        f"{PUBLISHED_REPLICATES}-replicate value.",
    ]
    return lines


def _conclusion_lines(results: dict[str, Any]) -> list[str]:
    """The thesis's conclusions as checked on the simulated data, with their bootstrap shares."""
    c = results["conclusions"]
    pr = results["probabilities"]
    return [
        "",
        "## The thesis's conclusions on the simulated data",
        "",
        f"- RD's best APR beats RS's best: T1 {c['rd_best_beats_rs_best']['T1']}, "
        f"T2 {c['rd_best_beats_rs_best']['T2']} (dominance ratio RD/RS: "
        f"T1 {results['dominance']['T1']:.3f}, T2 {results['dominance']['T2']:.3f}; "
        f"holds in {100 * pr['rd_best_beats_rs_best']['T1']:.1f} % / "
        f"{100 * pr['rd_best_beats_rs_best']['T2']:.1f} % of the draws).",
        f"- SC lowers RD's mean APR: {c['sc_lowers_mean_apr']} "
        f"({100 * pr['sc_lowers_mean_apr']:.1f} % of the draws).",
        f"- SA changes RD's mean APR by {c['sa_gain_percent']['T1']:+.2f} % on T1 and "
        f"{c['sa_gain_percent']['T2']:+.2f} % on T2 (helps more on T2: "
        f"{c['sa_helps_more_on_t2']}; {100 * pr['sa_helps_more_on_t2']:.1f} % of the draws).",
        f"- SB changes RD's mean APR by {c['sb_change_percent']:+.2f} % "
        f"(below 5 %: {c['sb_below_5_percent']}; "
        f"{100 * pr['sb_below_5_percent']:.1f} % of the draws).",
        "",
        "The shares of the draws come from the bootstrap of every experiment's APR "
        "(2000 resamples of its episodes, success rates and mean times recomputed): how "
        "often the conclusion holds when the finite trials are taken into account.",
    ]


def _monte_carlo_lines(monte_carlo: list[dict[str, Any]]) -> list[str]:
    """How often the CTMC APR lies inside the simulated throughput's interval, and the table."""
    agree = sum(m["agrees"] for m in monte_carlo)
    lines = [
        "",
        "## Monte Carlo vs CTMC",
        "",
        f"For {agree} of 24 experiments the CTMC APR computed from the measured "
        "information vectors lies inside the 95 % confidence interval of the simulated "
        "throughput (good products per second of simulated time, setup and "
        "troubleshooting included).",
        "",
        "| # | APR (CTMC) | throughput (MC) | 95 % CI | agrees |",
        "|---:|---:|---:|---|---|",
    ]
    for m in monte_carlo:
        lines.append(
            f"| {m['id']} | {m['apr_ctmc']:.5f} | {m['apr_mc']:.5f} | "
            f"[{m['ci_low']:.5f}, {m['ci_high']:.5f}] | {'yes' if m['agrees'] else 'no ⚠'} |"
        )
    return lines


def _onoff(value: bool) -> str:
    return "on" if value else "off"
