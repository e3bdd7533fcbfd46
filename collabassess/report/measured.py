"""Renderers of measured experiments (``evaluate --data``)."""

from __future__ import annotations

import io
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from collabassess.diagnostics import Diagnostic
from collabassess.engine.verdict import Verdict
from collabassess.levels import strategies_label
from collabassess.report.jsonout import json_document
from collabassess.report.serialize import experiment_dict
from collabassess.report.verdict import verdict_dict, verdict_markdown, verdict_text
from collabassess.results import ActionCv, ExperimentResult, MeasuredStudy, VariantDecision

if TYPE_CHECKING:
    from collabassess.engine.decision import DecisionRequest

__all__ = [
    "MeasuredDecisions",
    "draws_csv",
    "measured_csv",
    "measured_dict",
    "measured_json",
    "measured_markdown",
    "measured_table",
    "subplan_times_csv",
]


@dataclass(frozen=True)
class MeasuredDecisions:
    """``evaluate --data --horizon/--shares``: what was asked, and each experiment's figures."""

    request: DecisionRequest
    decisions: list[VariantDecision]


def measured_dict(
    study: MeasuredStudy,
    spec_file: str,
    verdict: Verdict | None = None,
    figures: MeasuredDecisions | None = None,
) -> dict[str, Any]:
    """The JSON document of ``evaluate --data``: one result per experiment, and the verdict.

    An experiment's own columns (configuration, task, factor levels) are in
    its ``metadata`` object, so that a result's keys are the same for every CSV.
    With ``figures``, each result has the decision keys of ``evaluate --horizon
    --shares`` (``agents`` null: the rows do not say who waited) and ``decision``
    says what was asked; without, they are null.
    """
    from collabassess.report.decision import decision_dict, request_dict
    from collabassess.report.serialize import DECISION_KEYS

    results = [experiment_dict(e) for e in study.experiments]
    for i, result in enumerate(results):
        result.update(
            decision_dict(figures.decisions[i])
            if figures is not None
            else dict.fromkeys(DECISION_KEYS)
        )
    return {
        "spec": spec_file,
        "data": study.file,
        "results": results,
        "decision": request_dict(figures.request) if figures is not None else None,
        "verdict": verdict_dict(verdict) if verdict is not None else None,
    }


def measured_json(
    study: MeasuredStudy,
    spec_file: str,
    verdict: Verdict | None = None,
    warnings: Sequence[Diagnostic] = (),
    figures: MeasuredDecisions | None = None,
) -> str:
    """The JSON document of ``evaluate --data``, with its verdict and ``warnings``.

    The ``warnings`` are the spec's (those given), then each experiment's own
    findings about its rows (a cut-off episode).
    """
    found = [d for e in study.experiments for d in e.findings if d not in warnings]
    document = measured_dict(study, spec_file, verdict, figures)
    return json_document("evaluate-data", document, [*warnings, *found])


def measured_csv(study: MeasuredStudy, figures: MeasuredDecisions | None = None) -> str:
    """experiment, metadata columns, total_time, success, apr, per sub-plan time and success.

    Under the concurrent semantics, then ``<action>_cv`` and ``<action>_cv_source``
    for every action of any experiment (empty where an experiment lacks it).
    With ``figures``, then the columns of ``evaluate --horizon --shares``
    (no ``busy_*``: the rows do not say who waited).
    """
    text = _measured_csv(study)
    if figures is None:
        return text
    from collabassess.report.decision import with_decision_columns

    return with_decision_columns(text, figures.decisions, figures.request)


def _measured_csv(study: MeasuredStudy) -> str:
    m = max((len(e.subplans) for e in study.experiments), default=0)
    cv_actions = list(dict.fromkeys(a for e in study.experiments for a in e.action_cv))
    header = [
        "experiment",
        *study.metadata_columns,
        "task_plan_resolved",
        "total_time",
        "success",
        "apr",
        "apr_low",
        "apr_high",
        "episodes",
    ]
    for j in range(m):
        header += [f"SP{j + 1}_time", f"SP{j + 1}_success"]
    for a in cv_actions:
        header += [f"{a}_cv", f"{a}_cv_source"]
    lines = [",".join(_quote(c) for c in header)]
    for e in study.experiments:
        row = [
            e.experiment,
            *(e.metadata[c] for c in study.metadata_columns),
            e.task_plan,
            repr(e.total_time),
            repr(e.success),
            repr(e.apr),
            repr(e.apr_ci[0]) if e.apr_ci else "",
            repr(e.apr_ci[1]) if e.apr_ci else "",
            str(e.episodes),
        ]
        for j in range(m):
            row += (
                [repr(e.subplans[j].time), repr(e.subplans[j].success)]
                if j < len(e.subplans)
                else ["", ""]
            )
        for a in cv_actions:
            cv = e.action_cv.get(a)
            row += [repr(cv.cv), cv.source] if cv is not None else ["", ""]
        lines.append(",".join(_quote(c) for c in row))
    return "\n".join(lines) + "\n"


def draws_csv(study: MeasuredStudy) -> str:
    """The bootstrap APR draws: a ``draw`` column, then one column per experiment (1/s)."""
    names = [e.experiment for e in study.experiments if e.apr_draws is not None]
    columns = [e.apr_draws for e in study.experiments if e.apr_draws is not None]
    lines = [",".join(_quote(c) for c in ["draw", *names])]
    for k, values in enumerate(zip(*columns, strict=True)):
        lines.append(",".join([str(k + 1), *map(repr, map(float, values))]))
    return "\n".join(lines) + "\n"


def _quote(cell: str) -> str:
    return '"' + cell.replace('"', '""') + '"' if any(c in cell for c in ',"\n\r') else cell


def subplan_times_csv(study: MeasuredStudy) -> str:
    """One row per episode and completed sub-plan: experiment, replicate, subplan, time."""
    out = io.StringIO()
    out.write("experiment,replicate,subplan,time\n")
    for t in study.subplan_times:
        out.write(f"{_quote(t.experiment)},{_quote(t.replicate)},{t.subplan},{t.time!r}\n")
    return out.getvalue()


def measured_table(
    study: MeasuredStudy,
    spec_file: str,
    verdict: Verdict | None = None,
    figures: MeasuredDecisions | None = None,
) -> str:
    """Measured experiments as aligned text, then the decision tables asked for, the verdict."""
    lines = [
        f"measured experiments of {study.file} (spec {spec_file})",
        f"  {'experiment':<14} {'task plan':<10} {'variant':<18} {'episodes':>8} "
        f"{'sum t (s)':>10} {'prod r %':>9} {'APR (1/s)':>11} {_ci_title(study):>22}",
    ]
    for e in study.experiments:
        on = strategies_label(e.variant)
        lines.append(
            f"  {e.experiment:<14} {e.task_plan:<10} {on:<18} {e.episodes:>8} "
            f"{e.total_time:>10.3f} {100 * e.success:>9.1f} {e.apr:>11.5f} {_ci(e):>22}"
        )
    lines += _ci_legend(study)
    lines += _concurrent_lines(study)
    tables = ""
    if figures is not None:
        from collabassess.report.decision import experiment_tables, tables_text

        tables = tables_text(experiment_tables(figures.decisions))
    tail = "\n" + verdict_text(verdict) if verdict is not None else ""
    return "\n".join(lines) + "\n" + tables + tail


#: What the table's sub-plan columns are under the concurrent semantics.
_THESIS_COLUMNS = (
    "sum t and prod r are the thesis structure's (equivalent sub-plans, parallel lanes at "
    "the critical path of mean times), shown for comparison; the APR and its interval are "
    "the concurrent chain's, with each action's time variability (cv) below"
)


def _cv_words(cv: ActionCv) -> str:
    """``0.312`` for a measured cv, ``0.5 (spec)`` or ``0.2 (--cv)`` for one taken elsewhere."""
    source = {"measured": "", "override": " (--cv)"}.get(cv.source, f" ({cv.source})")
    return f"{cv.cv:.3g}{source}"


def _concurrent_lines(study: MeasuredStudy, width: int = 100) -> list[str]:
    """Under the concurrent semantics: what the sub-plan columns are, and each experiment's cvs."""
    import textwrap

    with_cvs = [e for e in study.experiments if e.action_cv]
    if not with_cvs:
        return []
    lines = textwrap.wrap(
        "  note: " + _THESIS_COLUMNS, width, subsequent_indent="    ", break_on_hyphens=False
    )
    lines += textwrap.wrap(
        "  cv (sd / mean of the experiment's times of the action; spec: fewer than 2 times or "
        "a mean of 0, the spec's cv):",
        width,
        subsequent_indent="    ",
    )
    for e in with_cvs:
        text = ", ".join(f"{a} {_cv_words(cv)}" for a, cv in e.action_cv.items())
        lines += textwrap.wrap(
            f"    {e.experiment}: {text}", width, subsequent_indent="      ", break_on_hyphens=False
        )
    return lines


def _ci_title(study: MeasuredStudy) -> str:
    levels = {e.ci_level for e in study.experiments if e.ci_level is not None}
    return f"{100 * levels.pop():g} % interval" if len(levels) == 1 else "interval"


def _ci(e: ExperimentResult) -> str:
    return "-" if e.apr_ci is None else f"[{e.apr_ci[0]:.5f}, {e.apr_ci[1]:.5f}]"


def _ci_legend(study: MeasuredStudy) -> list[str]:
    draws = {len(e.apr_draws) for e in study.experiments if e.apr_draws is not None}
    if not draws:
        return []
    return [
        f"  intervals: the APR is the estimate from the episodes observed; its interval is "
        f"the percentile interval of the same estimate on {draws.pop():,} resamples of those "
        "episodes (drawn with replacement, mean times and success rates recomputed, through "
        "the same chain), so it contains the estimate; a check that never failed has r = 1 "
        "in both, and with few episodes the interval cannot show failures it never saw"
    ]


def measured_markdown(
    study: MeasuredStudy,
    spec_file: str,
    verdict: Verdict | None = None,
    figures: MeasuredDecisions | None = None,
) -> str:
    """The verdict, the measured experiments as a Markdown table, then the decision tables."""
    lines = [f"# Measured experiments: {study.file}", "", f"Spec: `{spec_file}`", ""]
    lines += verdict_markdown(verdict) if verdict is not None else []
    lines += [
        "## Experiments",
        "",
        "| experiment | task plan | variant | episodes | Σt (s) | Πr (%) | APR (1/s) | "
        f"{_ci_title(study)} |",
        "|---|---|---|---:|---:|---:|---:|---:|",
    ]
    for e in study.experiments:
        on = strategies_label(e.variant, ", ")
        lines.append(
            f"| {e.experiment} | {e.task_plan} | {on} | {e.episodes} | "
            f"{e.total_time:.3f} | {100 * e.success:.1f} | {e.apr:.5f} | {_ci(e)} |"
        )
    legend = _ci_legend(study)
    lines += ["", legend[0].strip()[0].upper() + legend[0].strip()[1:] + "."] if legend else []
    if any(e.action_cv for e in study.experiments):
        lines += [
            "",
            "The table's " + _THESIS_COLUMNS.replace("sum t", "Σt").replace("prod r", "Πr") + ".",
            "",
            "| experiment | action | cv | from | times |",
            "|---|---|---:|---|---:|",
        ]
        lines += [
            f"| {e.experiment} | {a} | {cv.cv:.3g} | {cv.source} | {cv.observations} |"
            for e in study.experiments
            for a, cv in e.action_cv.items()
        ]
    if figures is not None:
        from collabassess.report.decision import experiment_tables, markdown_table

        for table in experiment_tables(figures.decisions):
            lines += ["", *markdown_table(table)]
    return "\n".join(lines) + "\n"
