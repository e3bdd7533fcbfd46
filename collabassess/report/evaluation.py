"""Renderers of an evaluation: table (rich), JSON, CSV and Markdown."""

from __future__ import annotations

import io
import math
from collections.abc import Callable
from typing import Any

from collabassess.engine.evaluate import Evaluation
from collabassess.engine.materialise import dominance, ranking, variant_results
from collabassess.engine.ranking import RANK_WORDS
from collabassess.engine.sweep import plan_summaries
from collabassess.export.diagrams import chain_mermaid, plan_mermaid
from collabassess.levels import strategies_label
from collabassess.report.console import TableStyle, print_titled, table_console
from collabassess.report.documents import evaluation_document
from collabassess.report.jsonout import json_document
from collabassess.report.tabular import render_csv
from collabassess.report.verdict import evaluation_verdict, verdict_markdown, verdict_text
from collabassess.results import VariantResult
from collabassess.streaming import HISTOGRAM_RELATIVE_WIDTH
from collabassess.units import SECONDS_PER_HOUR

#: The tables as written to a file: 120 columns, no colour.
PLAIN = TableStyle()

__all__ = [
    "EVALUATION_RENDERERS",
    "PLAIN",
    "render_csv",
    "render_json",
    "render_markdown",
    "render_table",
]


def _fmt(value: float | None, digits: int = 6) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    return f"{value:.{digits}g}"


def _summary_table(evaluation: Evaluation) -> Any:
    from rich.table import Table

    summaries = plan_summaries(evaluation)
    binned = any(not s.quartiles_exact for s in summaries.values())
    title = "Sweep summary (APR in 1/s" + (
        f"; quartiles binned within ±{HISTOGRAM_RELATIVE_WIDTH:.1e})" if binned else ")"
    )
    table = Table(title=title, title_justify="left")
    for col in ("task plan", "variants", "shown", "best", "best variant", "worst", "Q1"):
        table.add_column(col, justify="left" if col in ("task plan", "best variant") else "right")
    table.add_column("median", justify="right")
    table.add_column("Q3", justify="right")
    for plan_id, s in summaries.items():
        table.add_row(
            plan_id,
            f"{s.variants:,}",
            f"{s.shown:,}",
            f"{s.best.apr:.6g}",
            strategies_label(s.best.variant),
            f"{s.worst.apr:.6g}",
            *(f"{q:.6g}" for q in s.quartiles),
        )
    return table


def _summary_rows(evaluation: Evaluation) -> list[str]:
    rows = []
    for plan_id, s in plan_summaries(evaluation).items():
        q = " | ".join(f"{v:.6g}" for v in s.quartiles)
        rows.append(
            f"| {plan_id} | {s.variants:,} | {s.shown:,} | {s.best.apr:.6g} | "
            f"{strategies_label(s.best.variant)} | {s.worst.apr:.6g} | {q} |"
        )
    if any(not s.quartiles_exact for s in plan_summaries(evaluation).values()):
        rows += ["", f"Quartiles binned: within a relative {HISTOGRAM_RELATIVE_WIDTH:.1e}."]
    return rows


def _ranking_title(evaluation: Evaluation) -> str:
    listed = sum(len(p.variants) for p in evaluation.plans)
    total = sum(s.variants for s in plan_summaries(evaluation).values())
    by = "APR" if evaluation.rank_by == "apr" else RANK_WORDS[evaluation.rank_by]
    if evaluation.top is not None and evaluation.top < total:
        return f"Ranking by {by} (the best {min(evaluation.top, listed):,} of {total:,})"
    return f"Ranking by {by}"


def _payback(value: float | None) -> str:
    return "never" if value is None or math.isnan(value) else f"{value:.4g}"


def _payback_periods(value: float | None) -> str:
    """``2.313 periods``, or ``never (within the horizon)``."""
    shown = _payback(value)
    return "never (within the horizon)" if shown == "never" else f"{shown} periods"


def _ranking_rows(evaluation: Evaluation, sep: str) -> tuple[list[str], list[list[str]]]:
    """The ranking's columns and rows: APR always; NPV, payback and cost per part with money."""
    econ = evaluation.spec.model.economics
    currency = (econ.currency if econ else "") or "currency"
    head = ["rank", "task plan", "variant", "APR (1/s)", "APR (1/h)"]
    if econ is not None:
        head += [f"NPV ({currency})", "payback (periods)", f"cost per part ({currency})"]
    rows = []
    for r in ranking(evaluation):
        row = [str(r.rank), r.task_plan, strategies_label(r.variant, sep)]
        row += [f"{r.apr:.6g}", f"{r.apr * SECONDS_PER_HOUR:.4g}"]
        if econ is not None:
            row += [_fmt(r.npv, 7), _payback(r.payback_periods), _fmt(r.cost_per_part, 5)]
        rows.append(row)
    return head, rows


def render_json(evaluation: Evaluation) -> str:
    """The JSON document, generators included (NaN and infinities as null)."""
    return json_document(
        "evaluate", evaluation_document(evaluation, with_generator=True), evaluation.spec.warnings
    )


def _chain_lines(v: VariantResult) -> list[str]:
    """What the terminal table says about a variant's chain (and its Monte Carlo)."""
    if v.semantics == "concurrent":
        lines = [f"  concurrent semantics, {v.method_detail}"]
        if v.apr_ci is not None:
            lines.append(
                f"  the APR above is this Monte Carlo estimate: 95 % CI "
                f"[{v.apr_ci[0]:.6g}, {v.apr_ci[1]:.6g}] 1/s"
            )
        if v.stationary:
            lines[0] += (
                f"; setup {v.stationary[0]:.4g} and troubleshooting "
                f"{v.stationary[1]:.4g} of the time"
            )
        if v.failure_flows:
            lines.append(
                "  failures per hour: "
                + ", ".join(
                    f"{a} {flow * SECONDS_PER_HOUR:.4g}" for a, flow in v.failure_flows.items()
                )
            )
        lines += [f"  phases: {note}" for note in v.phase_notes]
    else:
        lines = [
            "  stationary: "
            + "  ".join(f"{st}={p:.4g}" for st, p in zip(v.states, v.stationary, strict=True))
        ]
    if v.monte_carlo is not None:
        m = v.monte_carlo
        lines.append(
            f"  cross-check, {_beside(v)} ({m.distribution} times, "
            f"{m.episodes:,} attempts, seed {m.seed}): APR {m.apr:.6g} 1/s, 95 % CI "
            f"[{m.ci_low:.6g}, {m.ci_high:.6g}]"
        )
    return lines


def _beside(v: VariantResult) -> str:
    """What a ``--monte-carlo`` cross-check simulates: the concurrent semantics, always."""
    if v.semantics == "concurrent":
        return "Monte Carlo beside the answer"
    return "Monte Carlo of the concurrent semantics (lanes at once, a failed check aborting)"


#: Markdown lists the states of a concurrent chain up to this many.
MARKDOWN_STATES = 40


def _markdown_chain(v: VariantResult) -> list[str]:
    if v.semantics == "concurrent":
        lines = ["", f"Concurrent semantics, {v.method_detail}."]
        if v.apr_ci is not None:
            lines.append(
                f"The APR is this Monte Carlo estimate: 95 % CI [{v.apr_ci[0]:.6g}, "
                f"{v.apr_ci[1]:.6g}] 1/s."
            )
        lines += [f"Phases: {note}." for note in v.phase_notes]
        if v.stationary and v.state_count <= MARKDOWN_STATES:
            lines += ["", "| state | stationary probability |", "|---|---:|"]
            lines += [f"| {s} | {p:.6g} |" for s, p in zip(v.states, v.stationary, strict=True)]
    else:
        taus = [s.time for s in v.subplans]
        rates = [s.success for s in v.subplans]
        lines = [
            "",
            "```mermaid",
            chain_mermaid(
                taus, rates, v.setup_time, v.troubleshooting_time, v.state_meanings
            ).rstrip(),
            "```",
        ]
        lines += ["", "| state | meaning | stationary probability |", "|---|---|---:|"]
        for state, meaning, p in zip(v.states, v.state_meanings, v.stationary, strict=True):
            lines.append(f"| {state} | {meaning} | {p:.6g} |")
    if v.monte_carlo is not None:
        m = v.monte_carlo
        lines += [
            "",
            f"Cross-check, {_beside(v)} ({m.distribution} times, "
            f"{m.episodes:,} attempts, seed {m.seed}): APR {m.apr:.6g} 1/s, 95 % CI "
            f"[{m.ci_low:.6g}, {m.ci_high:.6g}].",
        ]
    return lines


def render_markdown(evaluation: Evaluation) -> str:
    """Markdown: ranking, dominance, plan graphs and every variant with its chain."""
    model = evaluation.spec.model
    econ = model.economics
    currency = (econ.currency if econ else "") or "currency"
    lines = [f"# Assessment of {model.task.name}", ""]
    if model.task.goal:
        lines += [f"Goal: {model.task.goal}", ""]
    lines += [f"Spec: `{evaluation.spec.file}`", ""]
    verdict = evaluation_verdict(evaluation)
    lines += verdict_markdown(verdict) if verdict is not None else []
    lines += _ranking_markdown(evaluation)
    lines += _dominance_markdown(evaluation)
    lines += _graphs_markdown(evaluation)
    lines += ["## Variants", ""]
    for plan in evaluation.plans:
        for v in variant_results(plan):
            lines += _variant_markdown(v, currency)
    return "\n".join(lines)


def _ranking_markdown(evaluation: Evaluation) -> list[str]:
    """The sweep summary per task plan and the ranking of the variants shown."""
    lines = [
        "## Sweep summary",
        "",
        "| task plan | variants | shown | best APR (1/s) | best variant | worst APR (1/s) "
        "| Q1 | median | Q3 |",
        "|---|---:|---:|---:|---|---:|---:|---:|---:|",
        *_summary_rows(evaluation),
        "",
        f"## {_ranking_title(evaluation)}",
        "",
    ]
    head, rows = _ranking_rows(evaluation, ", ")
    lines += ["| " + " | ".join(head) + " |"]
    lines += [
        "|" + "|".join("---" if c in ("task plan", "variant") else "---:" for c in head) + "|"
    ]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return lines


def _dominance_markdown(evaluation: Evaluation) -> list[str]:
    """Each configuration's best variant and the leader's APR over its APR."""
    dom = dominance(evaluation)
    lines = ["", "## Dominance of configurations", ""]
    if dom.rank_by != "apr":
        lines += [f"Each configuration's best variant by {RANK_WORDS[dom.rank_by]}.", ""]
    lines += [
        "| task plan | best APR (1/s) | best variant | leader's APR / this |",
        "|---|---:|---|---:|",
    ]
    for plan_id, best in dom.best.items():
        on = strategies_label(best.variant, ", ")
        lines.append(
            f"| {plan_id} | {best.apr:.6g} | {on} | {_fmt(dom.ratio_to_best[plan_id], 4)} |"
        )
    return lines


def _graphs_markdown(evaluation: Evaluation) -> list[str]:
    """A Mermaid graph of each task plan's reduced DAG (its first structure)."""
    lines = ["", "## Task-plan graphs", ""]
    for plan in evaluation.plans:
        group = plan.groups[0]
        label = plan.plan_id + (
            f" (structure with {', '.join(group.structural)})" if group.structural else ""
        )
        lines += [
            f"### {label}",
            "",
            "```mermaid",
            plan_mermaid(evaluation.spec.model, group.reduction).rstrip(),
            "```",
            "",
        ]
    return lines


def _variant_markdown(v: VariantResult, currency: str) -> list[str]:
    """One variant: pattern, systems, APR, its sub-plans, its chain and its money."""
    lines = [
        f"### {v.label}",
        "",
        f"Pattern `{v.pattern}`; systems: "
        + ", ".join(f"{a} {s}" for a, s in v.systems.items())
        + f". APR = {v.apr:.6g} 1/s ({v.apr_per_hour:.4g} per hour).",
        "",
        "| sub-plan | actions | t (s) | r |",
        "|---|---|---:|---:|",
    ]
    for s in v.subplans:
        lines.append(f"| {s.id} | {', '.join(s.actions)} | {s.time:.6g} | {s.success:.6g} |")
    lines += _markdown_chain(v)
    if v.economics:
        e = v.economics
        lines += [
            "",
            f"Cash flow {e['cash_flow_per_second']:.6g} {currency}/s; "
            f"present value {e['present_value']:.6g} {currency}; "
            f"NPV after investment {e['net_present_value']:.6g} {currency}; "
            f"discounted payback {_fmt(e['discounted_payback_periods'], 4)} "
            f"periods; cost per part {_fmt(e['cost_per_part'], 5)} {currency}.",
        ]
    lines.append("")
    return lines


def _apr_line(v: VariantResult, currency: str) -> str:
    line = f"  APR = {v.apr:.6g} 1/s = {v.apr_per_hour:.4g} per hour"
    if v.economics:
        e = v.economics
        line += (
            f"; cash flow {e['cash_flow_per_second']:.6g} {currency}/s; "
            f"PV {e['present_value']:.6g} {currency}; "
            f"NPV {e['net_present_value']:.6g} {currency}; "
            f"payback {_payback_periods(e['discounted_payback_periods'])}; "
            f"cost per part {_fmt(e['cost_per_part'], 5)} {currency}"
        )
    return line


def render_table(
    evaluation: Evaluation, *, style: TableStyle = PLAIN, with_verdict: bool = True
) -> str:
    """Terminal tables (rich; bold titles and headers with colour), then the verdict.

    Every variant, the ranking and dominance come first; ``with_verdict`` false
    leaves the verdict out (for a caller that adds tables after these and ends
    with it).
    """
    from rich.table import Table
    from rich.text import Text

    console = table_console(style)
    model = evaluation.spec.model
    econ = model.economics
    currency = (econ.currency if econ else "") or "currency"
    console.print(Text.assemble((model.task.name, "bold"), f"  ({evaluation.spec.file})"))
    if evaluation.options.semantics == "thesis":
        console.print(
            "States: S0 setup, S1 ... Sm executing sub-plan SP1 ... SPm, S(m+1) "
            "troubleshooting; stationary = long-run share of time in each."
        )
    for plan in evaluation.plans:
        for v in variant_results(plan):
            title = f"{v.label} — {v.pattern}; " + ", ".join(
                f"{a}: {s}" for a, s in v.systems.items()
            )
            table = Table()
            table.add_column("sub-plan")
            table.add_column("actions")
            table.add_column("t (s)", justify="right")
            table.add_column("r", justify="right")
            for s in v.subplans:
                table.add_row(s.id, " ".join(s.actions), f"{s.time:.6g}", f"{s.success:.6g}")
            print_titled(console, title, table)
            for line in _chain_lines(v):
                console.print(line)
            console.print(_apr_line(v, currency))
    console.print(_summary_table(evaluation))
    rank = Table(title=_ranking_title(evaluation), title_justify="left")
    head, rows = _ranking_rows(evaluation, ",")
    for col in head:
        rank.add_column(col, justify="left" if col in ("task plan", "variant") else "right")
    for row in rows:
        rank.add_row(*row)
    console.print(rank)
    dom = dominance(evaluation)
    money = dom.rank_by != "apr"
    parts = [
        f"{k}: best {b.apr:.6g} 1/s"
        + (f", NPV {_fmt(b.npv, 7)} {currency}" if money else "")
        + f" (leader/this = {_fmt(dom.ratio_to_best[k], 4)})"
        for k, b in dom.best.items()
    ]
    by = f" (best by {RANK_WORDS[dom.rank_by]}; leader/this in APR)" if money else ""
    console.print(f"Dominance{by}: " + "; ".join(parts))
    file = console.file
    assert isinstance(file, io.StringIO)
    verdict = evaluation_verdict(evaluation) if with_verdict else None
    tail = "\n" + verdict_text(verdict, min(style.width, 100)) if verdict is not None else ""
    return file.getvalue() + tail


EVALUATION_RENDERERS: dict[str, Callable[[Evaluation], str]] = {
    "text": render_table,
    "table": render_table,
    "json": render_json,
    "csv": render_csv,
    "markdown": render_markdown,
}
