"""The report folder of a study: report.md, JSON and CSV results, and PNG plots.

Everything here renders a :class:`~collabassess.analysis.study.StudyAssessment`
that the analysis layer computed; nothing is computed again.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

from collabassess.analysis.study import StudyAssessment
from collabassess.diagnostics import Severity
from collabassess.engine.materialise import evaluation_results
from collabassess.engine.ranking import RANK_WORDS
from collabassess.engine.verdict import agreement
from collabassess.export.variant import export_selected
from collabassess.fileio import prepare_folder, write_atomic
from collabassess.levels import strategies_label
from collabassess.report.analysis import anova_markdown, effects_text, signed_percent
from collabassess.report.decision import (
    experiment_tables,
    horizon_table,
    markdown_table,
    shares_tables,
)
from collabassess.report.documents import study_document
from collabassess.report.evaluation import render_csv
from collabassess.report.jsonout import json_document
from collabassess.report.levers import levers_csv, levers_section
from collabassess.report.measured import measured_csv, subplan_times_csv
from collabassess.report.verdict import verdict_markdown
from collabassess.results import VariantDecision
from collabassess.units import SECONDS_PER_HOUR

__all__ = ["DIAGRAMS_FILE", "diagrams_markdown", "study_markdown", "write_study"]


def _fmt(value: float | None, digits: int = 4) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "-"
    return f"{value:.{digits}g}"


#: The appendix file with every diagram (Mermaid source renders only on some sites).
DIAGRAMS_FILE = "diagrams.md"


def _anchor(title: str) -> str:
    """The link target GitHub (and most Markdown viewers) give a heading."""
    kept = "".join(c for c in title.lower() if c.isalnum() or c in " -_")
    return kept.replace(" ", "-")


def _plans_section(study: StudyAssessment) -> list[str]:
    lines = ["## Task plans", ""]
    for plan in study.evaluation.plans:
        group = plan.groups[0]
        systems = ", ".join(f"{a} ({s})" for a, s in group.systems.items())
        lines += [
            f"### {plan.plan_id}",
            "",
            f"Pattern `{group.pattern}`; systems {systems}; "
            f"{group.subplan_count} equivalent sub-plans, "
            f"{group.subplan_count + 2} CTMC states; factors "
            f"{', '.join(plan.factors) or 'none'}. Its graph and chain: "
            f"[{DIAGRAMS_FILE}]({DIAGRAMS_FILE}#{_anchor(plan.plan_id)}).",
            "",
        ]
    return lines


def diagrams_markdown(study: StudyAssessment) -> str:
    """The appendix: each task plan as written, its graph and its chain (Mermaid)."""
    lines = [
        f"# Diagrams: {study.spec.model.task.name}",
        "",
        "Appendix of [report.md](report.md): each task plan as written (every factor off), "
        "its task-plan graph, then its chain. The diagrams are Mermaid source; GitHub, GitLab "
        "and most Markdown viewers with Mermaid draw them.",
        "",
    ]
    for plan in study.evaluation.plans:
        baseline = study.baselines[plan.plan_id]
        lines += [f"## {plan.plan_id}", ""]
        for graph in ("plan", "chain"):
            source = export_selected(baseline, "mermaid", graph=graph).rstrip()
            lines += ["```mermaid", source, "```", ""]
    return "\n".join(lines).rstrip() + "\n"


def _verdict_section(study: StudyAssessment) -> list[str]:
    lines = verdict_markdown(study.verdict) if study.verdict is not None else []
    if study.measured_verdict is not None:
        lines += verdict_markdown(study.measured_verdict, "### From the measured experiments")
    said = agreement(study.verdict, study.measured_verdict)
    if said is not None:
        lines += [f"- **against the model**: {said}", ""]
    return lines


def _assumptions(study: StudyAssessment) -> list[str]:
    econ = study.spec.model.economics
    if study.options.semantics == "concurrent":
        semantics = (
            "concurrent: every action a node of the plan's graph with a phase-type time of its "
            "mean and cv; a failing check aborts the attempt at once"
        )
    else:
        semantics = (
            "thesis: actions run in parallel lanes count as one equivalent sub-plan whose time "
            "is the critical path of mean times, and a check acts when its sub-plan ends; exact "
            "for deterministic times with every check on a checkpoint"
        )
    information = (
        "nominal: each action's time and success rate as the spec gives them, taken as exact "
        "(no ranges given)"
    )
    if study.measured is not None:
        information += f"; the experiments' information is measured from `{study.measured.file}`"
    lines = [f"- **Semantics** {semantics}.", f"- **Information** {information}."]
    lines.append(f"- **Ranking** by {RANK_WORDS[study.dominance.rank_by]}.")
    if econ is not None:
        lines.append(
            f"- **Money** in {econ.currency or 'currency'}: {econ.periods} periods of "
            f"{econ.seconds_per_period:g} operating seconds at {100 * econ.interest_rate:g} % "
            "per period."
        )
    return lines


def _warnings_section(study: StudyAssessment) -> list[str]:
    findings = study.spec.warnings
    lines = ["## Warnings and assumptions", "", *_assumptions(study), ""]
    if not findings:
        return [*lines, "The spec has no warnings.", ""]
    warned = sum(1 for d in findings if d.severity is Severity.WARNING)
    lines += [f"The spec's findings: {warned} warning(s), {len(findings) - warned} info.", ""]
    for d in findings:
        where = ", ".join(
            ([f"`{d.dotted_path}`"] if d.path else []) + ([f"line {d.line}"] if d.line else [])
        )
        hint = f" Hint: {d.hint}." if d.hint else ""
        lines.append(
            f"- **{d.severity.value}[{d.code}]**"
            + (f" ({where})" if where else "")
            + f": {d.message}.{hint}"
        )
    return [*lines, ""]


def _losses_section(study: StudyAssessment) -> list[str]:
    lines = ["## Where the time goes", ""]
    if not study.losses:
        return [*lines, "Computed for the thesis semantics only.", ""]
    shown = len(study.losses)
    lines += [
        f"The {'best ' + str(shown) + ' variants' if shown > 1 else 'variant'} of the ranking: "
        + (
            "the good products in the horizon asked for (`--horizon`); "
            if study.losses[0].horizon
            else ""
        )
        + "the long-run share of time in setup, troubleshooting, work on attempts that end in "
        "a good product and work on attempts that fail; the OEE split; and each agent's busy "
        "and idle share.",
        "",
    ]
    if study.losses[0].horizon is not None:
        lines += [*markdown_table(horizon_table(study.losses), "###"), ""]
    for table in shares_tables(study.losses):
        lines += [*markdown_table(table, "###"), ""]
    return lines + _measured_losses(study.measured_losses)


def _measured_losses(decisions: list[VariantDecision]) -> list[str]:
    """The same figures for the measured experiments (no agents: the data do not say who waited)."""
    if not decisions:
        return []
    lines = [
        "### In the measured experiments",
        "",
        "From each experiment's measured information (its sub-plans' mean times and success "
        "rates, its setup and troubleshooting times), through the same chain as its APR; "
        "point estimates.",
        "",
    ]
    for table in experiment_tables(decisions):
        lines += [*markdown_table(table, "####"), ""]
    return lines


def _ranking_section(study: StudyAssessment) -> list[str]:
    econ = study.spec.model.economics
    by = study.dominance.rank_by
    npv = f" NPV ({(econ.currency or 'currency')}) |" if econ is not None else ""
    lines = [
        "## Ranking of all variants (nominal information)",
        "",
        *([f"Ranked by {RANK_WORDS[by]}.", ""] if by != "apr" else []),
        f"| rank | task plan | strategies on | APR (1/s) | APR (1/h) |{npv}",
        "|---:|---|---|---:|---:|" + ("---:|" if npv else ""),
    ]
    for r in study.ranking:
        on = strategies_label(r.variant, ", ")
        lines.append(
            f"| {r.rank} | {r.task_plan} | {on} | {r.apr:.5g} | {r.apr * SECONDS_PER_HOUR:.4g} |"
            + (f" {_fmt(r.npv, 7)} |" if npv else "")
        )
    dom = study.dominance
    lines += [
        "",
        f"Leading configuration: **{dom.leader}**; its best APR over each "
        "configuration's best: "
        + ", ".join(f"{k} {_fmt(v)}" for k, v in dom.ratio_to_best.items())
        + ".",
        "",
    ]
    return lines


def _economics_section(study: StudyAssessment) -> list[str]:
    econ = study.spec.model.economics
    if econ is None:
        return []
    currency = econ.currency or "currency"
    lines = [
        "## Economics (nominal information)",
        "",
        f"Money in {currency}; a period is {econ.seconds_per_period:g} operating seconds, "
        f"{econ.periods} periods at {100 * econ.interest_rate:g} % per period; NPV after the "
        "one-time investment; payback in periods (discounted); IRR per period.",
        "",
        f"| task plan | strategies on | cash flow ({currency}/s) | PV | NPV | payback | IRR |",
        "|---|---|---:|---:|---:|---:|---:|",
    ]
    for v in evaluation_results(study.evaluation, explicit=False):
        e = v.economics or {}
        on = strategies_label(v.variant, ", ")
        irr = e.get("internal_rate_of_return")
        lines.append(
            f"| {v.task_plan} | {on} | {_fmt(e.get('cash_flow_per_second'), 6)} | "
            f"{_fmt(e.get('present_value'), 6)} | {_fmt(e.get('net_present_value'), 6)} | "
            f"{_fmt(e.get('discounted_payback_periods'))} | "
            f"{'-' if irr is None or irr != irr else f'{100 * irr:.3g} %'} |"
        )
    return [*lines, ""]


def _legend(study: StudyAssessment) -> list[str]:
    if study.options.semantics == "concurrent":
        return [
            "States of the concurrent chains: `done{...}` are the completed actions, "
            "`running{...}` the actions under way (`A 2/3`: in the second of its three "
            "phases); setup and troubleshooting run alone.",
            "",
        ]
    return [
        "States of the chains: S0 setup, S1 ... Sm executing equivalent sub-plan SP1 ... "
        "SPm, S(m+1) troubleshooting.",
        "",
    ]


def _measured_section(study: StudyAssessment) -> list[str]:
    if study.measured is None:
        return []
    chances = study.probability_best
    lines = [
        "## Measured experiments",
        "",
        "Each APR with its bootstrap interval, and P(best): the share of the joint bootstrap "
        "draws in which the experiment has the largest APR.",
        "",
        "| experiment | task plan | strategies on | episodes | Σt (s) | Πr (%) | "
        "APR (1/s) | interval | P(best) | observed throughput (1/s) |",
        "|---|---|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for e in study.measured.experiments:
        on = strategies_label(e.variant, ", ")
        interval = f"[{e.apr_ci[0]:.4f}, {e.apr_ci[1]:.4f}]" if e.apr_ci else "-"
        chance = f"{chances[e.experiment]:.3f}" if e.experiment in chances else "-"
        lines.append(
            f"| {e.experiment} | {e.task_plan} | {on} | {e.episodes} | "
            f"{e.total_time:.2f} | {100 * e.success:.1f} | {e.apr:.4f} | {interval} | "
            f"{chance} | {e.throughput:.4f} |"
        )
    return [*lines, ""]


def _ttest_section(study: StudyAssessment) -> list[str]:
    if not study.ttests:
        return []
    lines = [
        "## Data validation (t-tests on sub-plan times)",
        "",
        "| comparison | mean a (s) | mean b (s) | t | df | p | verdict |",
        "|---|---:|---:|---:|---:|---:|---|",
    ]
    for key, t in study.ttests.items():
        lines.append(
            f"| {key} | {t.mean_a:.4g} ± {t.sd_a:.3g} | {t.mean_b:.4g} ± "
            f"{t.sd_b:.3g} | {t.t:.4g} | {t.df:g} | {t.p:.3g} | {t.verdict} |"
        )
    return [*lines, ""]


def _strategy_sections(study: StudyAssessment) -> list[str]:
    lines: list[str] = []
    if study.anova or study.anova_skipped:
        lines += ["## Influence of strategies (ANOVA on APR)", ""]
        for key, result in study.anova.items():
            lines += [f"### {key}", "", anova_markdown(result)]
        for key, why in study.anova_skipped.items():
            lines += [f"### {key}", "", f"No ANOVA: {why}.", ""]
    if study.strategy_effects:
        lines += ["## Strategy on vs off in the measured experiments (mean APR, % change)", ""]
        for key, effects in study.strategy_effects.items():
            lines.append(f"- {key}: {effects_text(effects)}")
        lines.append("")
    return lines


def _configuration_section(study: StudyAssessment) -> list[str]:
    c = study.configuration
    if c is None:
        return []
    lines = [
        "## Configurations",
        "",
        "| task plan | n | mean APR | vs "
        f"{c.reference} (%) | best APR | best / {c.reference}'s best |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for g in c.groups:
        lines.append(
            f"| {g.group} | {g.n} | {g.mean:.5g} | "
            f"{signed_percent(c.percent_difference[g.group])} | {g.best:.5g} | "
            f"{_fmt(c.best_ratio[g.group])} |"
        )
    return [*lines, ""]


def _whatif_section(study: StudyAssessment) -> list[str]:
    if not study.whatifs:
        return []
    lines = ["## Estimation of a new strategy", ""]
    for key, w in study.whatifs.items():
        lines.append(
            f"- {key}: base APR {w.apr_base:.5g} 1/s; with success "
            f"{w.success_new:.3g} the strategy pays off while it adds less than "
            f"**{_fmt(w.breakeven_delta_t)} s** to {w.subplan}."
        )
    return [*lines, ""]


def _study_section(study: StudyAssessment) -> list[str]:
    model = study.spec.model
    lines = ["## The study", ""]
    for label, text in (
        ("Goal", model.task.goal),
        ("Initial state", model.task.initial_state),
        ("Final state", model.task.final_state),
    ):
        if text:
            lines.append(f"- {label}: {text}")
    lines += ["", f"Spec: `{study.spec.file}`", ""]
    if study.options.semantics == "concurrent":
        lines += [
            "Semantics: concurrent (every action a node of the plan's DAG, phase-type times, "
            "abort at a failing check); the sub-plans below describe the structure.",
            "",
        ]
    return lines


def study_markdown(
    study: StudyAssessment, plots: Sequence[str] = (), preamble: str = "", notes: Sequence[str] = ()
) -> str:
    """report.md: the verdict first, then warnings, data, losses, plans, ranking, analyses."""
    lines = [preamble.rstrip(), ""] if preamble else []
    lines += [f"{'##' if preamble else '#'} Assessment of {study.spec.model.task.name}", ""]
    for section in (
        _verdict_section,
        _warnings_section,
        _measured_section,
        _losses_section,
        _study_section,
        _legend,
        _plans_section,
        _ranking_section,
        _economics_section,
        _ttest_section,
        _strategy_sections,
        _configuration_section,
        _whatif_section,
    ):
        lines += section(study)
    lines += levers_section(study.levers, drawn=any(p.startswith("levers_") for p in plots))
    if plots:
        lines += ["## Plots", ""] + [f"![{p}](plots/{p})" for p in plots] + [""]
    lines += [f"Note: {n}" for n in [*study.notes, *notes]]
    return "\n".join(lines).rstrip() + "\n"


def write_study(
    study: StudyAssessment,
    out: Path,
    *,
    force: bool = False,
    plots: bool = True,
    extra_files: dict[str, str] | None = None,
    preamble: str = "",
) -> list[Path]:
    """Write the folder; refuse a non-empty existing folder unless ``force``."""
    prepare_folder(out, force=force)
    written = []
    plot_names, notes = _write_plots(study, out / "plots", force) if plots else ([], [])
    files = {
        "evaluation.csv": render_csv(study.evaluation),
        "results.json": json_document(
            "report", study_document(study), study.evaluation.spec.warnings
        ),
        "levers.csv": levers_csv(study.levers),
    }
    if study.measured is not None:
        files["results.csv"] = measured_csv(study.measured)
        files["subplan_times.csv"] = subplan_times_csv(study.measured)
    files.update(extra_files or {})
    files[DIAGRAMS_FILE] = diagrams_markdown(study)
    files["report.md"] = study_markdown(study, plot_names, preamble, notes)
    for name, text in files.items():
        path = out / name
        write_atomic(path, text, force=True)
        written.append(path)
    return written + [out / "plots" / p for p in plot_names]


def _write_plots(study: StudyAssessment, folder: Path, force: bool) -> tuple[list[str], list[str]]:
    from collabassess.report.plots import study_plots

    return study_plots(study, folder, force=force)
