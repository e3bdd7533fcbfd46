"""Renderings of a :class:`~collabassess.engine.verdict.Verdict`: plain lines, Markdown, JSON.

The plain lines end ``evaluate``'s text output and open ``report.md`` (as a
Markdown list); the JSON object is ``verdict`` of ``evaluate --format json``.
"""

from __future__ import annotations

import math
from typing import Any

from collabassess.engine.evaluate import Evaluation
from collabassess.engine.ranking import RANK_WORDS
from collabassess.engine.verdict import Contender, Verdict, decide
from collabassess.report.diagnostics import diagnostic_dict
from collabassess.units import SECONDS_PER_HOUR

__all__ = [
    "FINDING_LINES",
    "NO_UNCERTAINTY",
    "evaluation_verdict",
    "how_sure",
    "verdict_dict",
    "verdict_items",
    "verdict_lines",
    "verdict_markdown",
    "verdict_text",
    "verdict_title",
]

#: How sure a nominal answer is: the model's, for inputs taken as exact.
NO_UNCERTAINTY = "exact model answer, no input uncertainty given"


def evaluation_verdict(evaluation: Evaluation) -> Verdict | None:
    """The verdict of an evaluation with the spec's warnings; None when it lists no variant."""
    if not any(len(plan.variants) for plan in evaluation.plans):
        return None
    return decide(evaluation)


def _money(value: float | None, currency: str) -> str:
    if value is None or not math.isfinite(value):
        return "-"
    text = f"{value:,.0f}" if abs(value) >= 1000 else f"{value:.4g}"
    return f"{text} {currency}".rstrip()


def _signed_money(value: float, currency: str) -> str:
    return ("+" if value >= 0 else "-") + _money(abs(value), currency)


def _periods(value: float | None) -> str:
    if value is None or not math.isfinite(value):
        return "never"
    return f"{value:.3g} periods"


def _at_once(payback: float | None) -> str:
    """Why a payback of 0 periods is not a typo: the first period's cash flow counts at t = 0."""
    return " (the cash flow of the first period repays it)" if payback == 0 else ""


def _percent(value: float) -> str:
    return f"{value:+.3g} %" if math.isfinite(value) else ("+inf %" if value > 0 else "-inf %")


def _name(c: Contender) -> str:
    return f"{c.experiment} ({c.label})" if c.experiment is not None else c.label


def _figures(c: Contender, currency: str) -> str:
    text = f"{_name(c)}: APR {c.apr:.4g} 1/s ({c.apr * SECONDS_PER_HOUR:.4g} per hour)"
    if c.npv is not None:
        text += f", NPV {_money(c.npv, currency)}, payback {_periods(c.payback_periods)}"
    if c.cost_per_part is not None and math.isfinite(c.cost_per_part):
        text += f", cost per part {_money(c.cost_per_part, currency)}"
    if c.p_best is not None:
        text += f", P(best) {c.p_best:.3f}"
    return text


def _interval(c: Contender) -> str:
    assert c.apr_interval is not None
    return f"[{c.apr_interval[0]:.4g}, {c.apr_interval[1]:.4g}]"


def how_sure(v: Verdict) -> str:
    """The "how sure" sentence."""
    if v.certainty == "exact":
        if v.source == "measured":
            return "measured means without an interval (no bootstrap draws)"
        if v.ranged_inputs:
            return (
                f"the model's answer at the values of the {v.ranged_inputs} input(s) given as "
                "ranges; evaluate --input-draws N says how sure"
            )
        if any(d.code == "semantics-gap" for d in v.warnings):
            return (
                "exact answer of the thesis model, no input uncertainty given; but the "
                "semantics-gap warning below puts the concurrent semantics (time spread, "
                "checks that abort at once) apart from it: check "
                + ("the order" if v.runner_up is not None else "it")
                + " with --semantics concurrent"
            )
        return NO_UNCERTAINTY
    level = f"{100 * v.level:g} %" if v.level is not None else "its"
    what = {"monte-carlo": "Monte Carlo", "input-draws": "joint-draw"}.get(v.certainty, "bootstrap")
    parts = []
    if v.certainty == "input-draws":
        parts.append(f"over joint draws of the {v.ranged_inputs} input(s) given as ranges")
    if v.best.p_best is not None:
        parts.append(f"P(best) {v.best.p_best:.3f}")
    shown = [c for c in (v.best, v.runner_up) if c is not None and c.apr_interval is not None]
    words = ", ".join(("best " if c is v.best else "runner-up ") + _interval(c) for c in shown)
    parts.append(f"{level} {what} interval of each APR: {words} 1/s")
    if v.separated is not None:
        parts.append(
            "the intervals are apart"
            if v.separated
            else "the intervals overlap: the order may flip"
        )
    return "; ".join(parts)


def _payback(v: Verdict) -> str | None:
    parts = []
    if v.best.npv is not None:
        payback = v.best.payback_periods
        parts.append(
            "the best never pays back its investment, within the horizon"
            if _periods(payback) == "never"
            else f"the best pays back its investment in {_periods(payback)}{_at_once(payback)}"
        )
    if v.extra_investment is not None:
        if v.extra_investment > 0:
            extra = v.extra_payback_periods
            parts.append(
                f"its extra investment of {_money(v.extra_investment, v.currency)} over the "
                + (
                    "runner-up never pays back, within the horizon"
                    if _periods(extra) == "never"
                    else f"runner-up pays back in {_periods(extra)}{_at_once(extra)}"
                )
            )
        else:
            parts.append("it needs no more investment than the runner-up")
    return "; ".join(parts) if parts else None


def _lever(v: Verdict) -> str | None:
    lever = v.top_lever
    if lever is None:
        return None
    if lever.parameter == "time":
        now, change = f"now {lever.value:.4g} s", "1 % less time"
    else:
        now, change = f"now {lever.value:.4g}", "1 % fewer failures"
    text = f"{lever.action} {lever.parameter} ({now}): {change} gives {lever.gain:+.3g} % APR"
    if lever.npv_gain is not None:
        text += f", NPV {_signed_money(lever.npv_gain, v.currency)}"
    return text


def _items(v: Verdict) -> list[tuple[str, str]]:
    """(label, text) of each line of the summary, in order."""
    items = [("best", _figures(v.best, v.currency))]
    if v.runner_up is None and v.kept_top is not None:
        items.append(
            (
                "runner-up",
                f"not kept: the sweep keeps each plan's best {v.kept_top} (top {v.kept_top}); "
                "keep two or more for the runner-up and the margin",
            )
        )
    elif v.runner_up is None or v.margin is None:
        items.append(("runner-up", "none: only one variant was evaluated"))
    else:
        m = v.margin
        items.append(("runner-up", _figures(v.runner_up, v.currency)))
        against = (
            _percent(m.apr_percent)
            if math.isfinite(m.apr_percent)
            else "the runner-up makes no good product"
        )
        margin = f"APR {m.apr:+.4g} 1/s ({against})"
        if m.npv is not None and m.npv_percent is not None:
            margin += f", NPV {_signed_money(m.npv, v.currency)} ({_percent(m.npv_percent)})"
        items.append(("margin", margin + (" (a tie)" if m.apr == 0 and not m.npv else "")))
    items.append(("how sure", how_sure(v)))
    for label, text in (("payback", _payback(v)), ("top lever", _lever(v))):
        if text is not None:
            items.append((label, text))
    warned = sum(1 for d in v.warnings if d.severity.value == "warning")
    counts = [f"{warned} warning(s)"] if warned else []
    counts += [f"{len(v.warnings) - warned} assumption(s)"] if len(v.warnings) > warned else []
    these = "these experiments" if v.source == "measured" else "these variants"
    said = " and ".join(counts) + f" affect {these}" if counts else f"none affect {these}"
    items.append(("warnings", said))
    return items


def _title(v: Verdict) -> str:
    what = "experiments" if v.source == "measured" else "variants"
    by = "APR" if v.rank_by == "apr" else RANK_WORDS[v.rank_by]
    information = "measured information" if v.source == "measured" else "nominal information"
    which = f"the best of {v.ranked:,} {what}" if v.ranked > 1 else f"the only {what[:-1]}"
    return f"Verdict: {which} by {by} ({v.semantics} semantics, {information})"


def _finding(d: Any) -> str:
    """A finding in one line: a spec's by its key path, a data file's by its file and line."""
    if _about_data(d):
        where = f"{d.file}:{d.line}: " if d.line else f"{d.file}: "
    else:
        where = f"{d.dotted_path}: " if d.path else ""
    return f"{d.severity.value}[{d.code}] {where}{d.message}"


def _about_data(d: Any) -> bool:
    """Whether a verdict's finding is about a data file's rows (located by a column), not the spec.

    The spec's findings a verdict keeps name what they are about by a key path
    of at least two parts (``actions.C.success``; see ``affects``).
    """
    return len(d.path) < 2


def verdict_lines(v: Verdict) -> list[str]:
    """The verdict as plain text lines (a title, then one line per figure, then the warnings).

    Examples
    --------
    >>> from collabassess.engine.check import load_spec
    >>> from collabassess.engine.evaluate import evaluate_spec
    >>> from collabassess.engine.verdict import decide
    >>> from collabassess.resources import bundled_spec_path
    >>> lines = verdict_lines(decide(evaluate_spec(load_spec(bundled_spec_path()))))
    >>> lines[0].startswith("Verdict: the best of"), lines[1].lstrip().startswith("best")
    (True, True)
    """
    items = _items(v)
    width = max(len(label) for label, _ in items)
    lines = [_title(v)]
    lines += [f"  {label:<{width}}  {text}" for label, text in items]
    lines += [f"    {_finding(d)}" for d in v.warnings]
    return lines


def verdict_markdown(v: Verdict, heading: str = "## Verdict") -> list[str]:
    """The verdict as a Markdown section under ``heading``: a list, then the findings."""
    title = _title(v).removeprefix("Verdict: ")
    lines = [heading, "", title[0].upper() + title[1:] + ".", ""]
    lines += [f"- **{label}**: {text}" for label, text in _items(v)]
    lines += [f"  - {_finding(d)}" for d in v.warnings]
    return [*lines, ""]


def _contender_dict(c: Contender | None) -> dict[str, Any] | None:
    if c is None:
        return None
    return {
        "rank": c.rank,
        "task_plan": c.task_plan,
        "variant": c.variant,
        "label": c.label,
        "experiment": c.experiment,
        "apr": c.apr,
        "npv": c.npv,
        "payback_periods": c.payback_periods,
        "cost_per_part": c.cost_per_part,
        "investment": c.investment,
        "apr_interval": list(c.apr_interval) if c.apr_interval is not None else None,
        "p_best": c.p_best,
    }


def _lever_dict(v: Verdict) -> dict[str, Any] | None:
    lever = v.top_lever
    if lever is None:
        return None
    keys = ("action", "parameter", "value", "d_apr", "elasticity", "gain", "d_npv", "npv_gain")
    return {key: getattr(lever, key) for key in keys}


def verdict_dict(v: Verdict) -> dict[str, Any]:
    """``verdict`` of the JSON document (keys documented in docs/model.md, the verdict)."""
    m = v.margin
    return {
        "source": v.source,
        "semantics": v.semantics,
        "rank_by": v.rank_by,
        "ranked": v.ranked,
        "best": _contender_dict(v.best),
        "runner_up": _contender_dict(v.runner_up),
        "margin": None
        if m is None
        else {
            "apr": m.apr,
            "apr_percent": m.apr_percent,
            "npv": m.npv,
            "npv_percent": m.npv_percent,
        },
        "certainty": v.certainty,
        "how_sure": how_sure(v),
        "level": v.level,
        "separated": v.separated,
        "currency": v.currency,
        "extra_investment": v.extra_investment,
        "extra_payback_periods": v.extra_payback_periods,
        "top_lever": _lever_dict(v),
        "warnings": [diagnostic_dict(d) for d in v.warnings],
        "kept_top": v.kept_top,
    }


#: Lines of the text verdict that one kind of finding may take (the JSON has them whole).
FINDING_LINES = 3


def _finding_lines(v: Verdict, width: int) -> list[str]:
    """Per kind (code) of finding: the first in at most FINDING_LINES lines, the others' keys."""
    import textwrap

    kinds: dict[str, list[Any]] = {}
    for d in v.warnings:
        kinds.setdefault(d.code, []).append(d)
    out = []
    for code, found in kinds.items():
        text = textwrap.shorten(_finding(found[0]), FINDING_LINES * (width - 8), placeholder=" …")
        out += textwrap.wrap(text, width, initial_indent="    ", subsequent_indent="      ")
        if len(found) > 1:
            keys = ", ".join(
                f"{d.file}:{d.line}" if _about_data(d) else d.dotted_path or d.file
                for d in found[1:]
            )
            more = f"and {len(found) - 1} more {code}: {keys}"
            out.append("      " + textwrap.shorten(more, width - 6, placeholder=" …"))
    return out


def verdict_text(v: Verdict, width: int = 100) -> str:
    """The verdict wrapped to ``width`` columns, continuations indented under their text.

    The findings are cut short (:func:`_finding_lines`); ``collabassess validate`` on
    the spec, the JSON and the Markdown give them in full.
    """
    import textwrap

    items = _items(v)
    column = max(len(label) for label, _ in items)
    out = textwrap.wrap(_title(v), width)
    for label, text in items:
        about_spec = [d for d in v.warnings if not _about_data(d)]
        if label == "warnings" and about_spec:
            text += f"; in full: collabassess validate {about_spec[0].file}"
        out += textwrap.wrap(
            f"  {label:<{column}}  {text}",
            width,
            subsequent_indent=" " * (column + 4),
            break_on_hyphens=False,
        )
    return "\n".join(out + _finding_lines(v, width)) + "\n"


def verdict_items(v: Verdict) -> list[tuple[str, str]]:
    """(label, text) of each figure of the verdict, in order (for other renderings: HTML)."""
    return _items(v)


def verdict_title(v: Verdict) -> str:
    """The verdict's title line: what was ranked, by what, under which semantics."""
    return _title(v)
