"""report.html: the whole assessment of a study as one self-contained HTML page.

The page opens with the decision summary, then the sections a reader scans:
warnings and assumptions, the ranking, the economics, where the time goes
(loss breakdown) and the improvement levers when there are any, the
cross-analysis of measured data with its plots, and an appendix with the
task plans and their chains drawn.  Nothing is fetched: the style sheet is
inline (with a print style sheet), plots and diagrams are inline SVG, and a
Content-Security-Policy forbids every request, so the file can be mailed,
archived and printed as it is.

:func:`study_html` builds the text from a computed
:class:`~collabassess.analysis.study.StudyAssessment` and pictures made
beforehand (:mod:`collabassess.report.svg`); it writes nothing.  The verdicts,
the experiments' P(best) and the time shares of the best variants are the
study's own (computed by :func:`~collabassess.analysis.study.assess_study`).
"""

from __future__ import annotations

import html
import math
from collections.abc import Collection, Iterable, Mapping, Sequence
from pathlib import Path

from collabassess._version import __version__
from collabassess.analysis.study import StudyAssessment
from collabassess.engine.materialise import evaluation_results
from collabassess.engine.ranking import RANK_WORDS
from collabassess.engine.sensitivity import VariantSensitivity
from collabassess.engine.verdict import Verdict, agreement
from collabassess.fileio import write_atomic
from collabassess.levels import strategies_label
from collabassess.report.analysis import (
    ANOVA_HEADER,
    anova_design_lines,
    anova_rows,
    effects_text,
    signed_percent,
)
from collabassess.report.decision import experiment_tables, horizon_table
from collabassess.report.style import PAGE_CSS
from collabassess.report.svg import Figure, diagram_figures, plot_figures
from collabassess.report.verdict import verdict_items, verdict_title
from collabassess.results import VariantDecision
from collabassess.units import SECONDS_PER_HOUR

__all__ = ["study_html", "write_html_report"]

#: No request of any kind leaves the page: styles inline, pictures inline or data: URLs.
_POLICY = "default-src 'none'; style-src 'unsafe-inline'; img-src data:"


def _e(text: object) -> str:
    return html.escape(str(text))


def _num(value: float | None, digits: int = 4) -> str:
    if value is None or not math.isfinite(value):
        return "-"
    return f"{value:.{digits}g}"


def _percent(value: float | None, digits: int = 3) -> str:
    return "-" if value is None or not math.isfinite(value) else f"{100 * value:.{digits}g} %"


def _table(
    headers: Sequence[str],
    rows: Iterable[Sequence[str]],
    *,
    numeric: Collection[int] = (),
    caption: str = "",
) -> str:
    """A table with a header row (``th scope=col``); cells are text, escaped here."""

    def cell(tag: str, i: int, text: str) -> str:
        kind = ' class="num"' if i in numeric else ""
        scope = ' scope="col"' if tag == "th" else ""
        return f"<{tag}{kind}{scope}>{_e(text)}</{tag}>"

    head = "".join(cell("th", i, h) for i, h in enumerate(headers))
    body = "".join(
        "<tr>" + "".join(cell("td", i, c) for i, c in enumerate(row)) + "</tr>\n" for row in rows
    )
    title = f"<caption>{_e(caption)}</caption>" if caption else ""
    return (
        f'<div class="table-wrap"><table>{title}<thead><tr>{head}</tr></thead>\n'
        f"<tbody>\n{body}</tbody></table></div>"
    )


def _section(anchor: str, title: str, *parts: str) -> str:
    return f'<section id="{anchor}">\n<h2>{_e(title)}</h2>\n' + "\n".join(parts) + "\n</section>"


def _para(text: str, css: str = "") -> str:
    return f'<p class="{css}">{_e(text)}</p>' if css else f"<p>{_e(text)}</p>"


def _items(lines: Iterable[str]) -> str:
    listed = "".join(f"<li>{_e(line)}</li>" for line in lines)
    return f"<ul>{listed}</ul>" if listed else ""


def _figure(figure: Figure) -> str:
    caption = f"<figcaption>{_e(figure.caption)}</figcaption>"
    if figure.svg is not None:
        return f'<figure class="picture">\n{figure.svg}\n{caption}</figure>'
    source = (
        f"<details><summary>DOT source</summary><pre>{_e(figure.source)}</pre></details>"
        if figure.source
        else ""
    )
    return f'<figure class="missing">{_para(figure.note, "note")}{source}{caption}</figure>'


def _verdict_block(verdict: Verdict) -> str:
    listed = "".join(f"<dt>{_e(k)}</dt><dd>{_e(v)}</dd>" for k, v in verdict_items(verdict))
    findings = _items(
        f"{d.severity.value}[{d.code}] {d.dotted_path + ': ' if d.path else ''}{d.message}"
        for d in verdict.warnings
    )
    title = verdict_title(verdict).removeprefix("Verdict: ")
    return (
        f'<div class="verdict {_e(verdict.source)}"><p class="lead">{_e(title.capitalize())}</p>'
        f'<dl class="verdict">{listed}</dl>{findings}</div>'
    )


def _summary_section(study: StudyAssessment, title: str) -> str:
    """The decision summary: one verdict per source of information, the measured one first."""
    verdicts = [v for v in (study.measured_verdict, study.verdict) if v is not None]
    blocks = [_verdict_block(v) for v in verdicts] or [_para("Nothing was evaluated.")]
    said = agreement(study.verdict, study.measured_verdict)
    if said is not None:
        blocks.append(_para(f"Against the model: {said}."))
    return (
        f'<section id="summary" class="summary">\n<h1>{_e(title)}</h1>\n'
        '<p class="kicker">Decision summary</p>\n' + "\n".join(blocks) + "\n</section>"
    )


def _warnings_section(study: StudyAssessment, notes: Sequence[str]) -> str:
    warnings = study.spec.warnings
    findings = _table(
        ["severity", "where", "code", "finding", "fix"],
        (
            [
                str(d.severity),
                d.file.rsplit("/", 1)[-1]
                + (f":{d.line}" if d.line else "")
                + (f" {d.dotted_path}" if d.path else ""),
                d.code,
                d.message,
                d.hint,
            ]
            for d in warnings
        ),
    )
    o = study.options
    assumed = [
        f"Semantics: {o.semantics}"
        + (f"; every action's coefficient of variation {o.cv:g}" if o.cv is not None else ""),
        "Nominal information: the spec's mean action times and success rates.",
        f"Ranked by {RANK_WORDS[study.dominance.rank_by]}.",
        *(
            [f"Measured information from {study.measured.file}."]
            if study.measured is not None
            else []
        ),
        *[f"Note: {n}" for n in [*study.notes, *notes]],
    ]
    body = findings if warnings else _para("No warnings about the spec (after --ignore, if given).")
    return _section("warnings", "Warnings and assumptions", body, _items(assumed))


def _ranking_section(study: StudyAssessment, figures: Mapping[str, Figure]) -> str:
    money = study.spec.model.economics is not None
    headers = ["rank", "task plan", "strategies on", "APR (1/s)", "APR (1/h)"]
    headers += ["NPV", "payback (periods)"] if money else []
    rows = [
        [
            str(r.rank),
            r.task_plan,
            strategies_label(r.variant, ", "),
            f"{r.apr:.5g}",
            f"{r.apr * SECONDS_PER_HOUR:.4g}",
            *([_num(r.npv, 7), _num(r.payback_periods)] if money else []),
        ]
        for r in study.ranking
    ]
    dom = study.dominance
    leader = _para(
        f"Leading configuration: {dom.leader}; its best APR over each configuration's best: "
        + ", ".join(f"{k} {_num(v)}" for k, v in dom.ratio_to_best.items())
        + "."
    )
    plot = [_figure(figures["apr_by_variant"])] if "apr_by_variant" in figures else []
    table = _table(headers, rows, numeric={0, 3, 4, 5, 6})
    return _section(
        "ranking", "Ranking of all variants (nominal information)", table, leader, *plot
    )


def _economics_section(study: StudyAssessment) -> str:
    econ = study.spec.model.economics
    if econ is None:
        return ""
    currency = econ.currency or "currency"
    intro = _para(
        f"Money in {currency}; a period is {econ.seconds_per_period:g} operating seconds, "
        f"{econ.periods} periods at {100 * econ.interest_rate:g} % per period; NPV after the "
        "one-time investment; payback in periods (discounted); IRR per period."
    )
    rows = []
    for v in evaluation_results(study.evaluation, explicit=False):
        e = v.economics or {}
        rows.append(
            [
                v.task_plan,
                strategies_label(v.variant, ", "),
                _num(e.get("cash_flow_per_second"), 6),
                _num(e.get("present_value"), 6),
                _num(e.get("net_present_value"), 6),
                _num(e.get("discounted_payback_periods")),
                _percent(e.get("internal_rate_of_return")),
            ]
        )
    headers = ["task plan", "strategies on", f"cash flow ({currency}/s)", "PV", "NPV"]
    table = _table([*headers, "payback", "IRR"], rows, numeric={2, 3, 4, 5, 6})
    return _section("economics", "Economics (nominal information)", intro, table)


#: The four time shares, in the order of the bars, with their colours.
_SHARES = (
    ("productive", "#2e7d32"),
    ("wasted", "#c62828"),
    ("setup", "#f9a825"),
    ("troubleshooting", "#6a1b9a"),
)


def _shares_chart(decisions: Sequence[VariantDecision]) -> str:
    """A stacked bar per variant of where its time goes (the widths are the shares)."""
    left, width, height = 170.0, 430.0, 22.0
    parts = []
    for i, d in enumerate(decisions):
        assert d.time_shares is not None
        y, x = 20 + i * height, left
        parts.append(f'<text x="{left - 6}" y="{y + 14}" text-anchor="end">{_e(d.label)}</text>')
        for name, colour in _SHARES:
            share = getattr(d.time_shares, name)
            parts.append(
                f'<rect x="{x:.2f}" y="{y:.1f}" width="{share * width:.2f}" height="{height - 4}" '
                f'fill="{colour}"><title>{name} {100 * share:.2f} %</title></rect>'
            )
            x += share * width
    legend = "".join(
        f'<rect x="{left + 110 * k}" y="2" width="10" height="10" fill="{colour}"/>'
        f'<text x="{left + 14 + 110 * k}" y="11">{name}</text>'
        for k, (name, colour) in enumerate(_SHARES)
    )
    total = 24 + len(decisions) * height
    return (
        f'<svg class="shares" viewBox="0 0 {left + width + 10:g} {total:g}" role="img" '
        f'aria-label="time shares of the best variants" font-size="11" '
        f'font-family="sans-serif">{legend}{"".join(parts)}</svg>'
    )


def _loss_section(study: StudyAssessment) -> str:
    decisions = study.losses
    if not decisions:
        return ""
    rows = []
    for d in decisions:
        s, oee = d.time_shares, d.oee
        assert s is not None and oee is not None
        rows.append(
            [
                d.label,
                *(_percent(getattr(s, n)) for n, _ in _SHARES),
                *(_percent(x) for x in (oee.availability, oee.quality, oee.oee)),
            ]
        )
    headers = ["variant", *(f"{n} (time)" for n, _ in _SHARES), "availability", "quality", "OEE"]
    best = decisions[0]
    busy = _table(
        ["agent", "busy", "idle"],
        ([name, _percent(a.busy), _percent(a.idle)] for name, a in (best.agents or {}).items()),
        numeric={1, 2},
        caption=f"Who waits in {best.label}",
    )
    intro = _para(
        f"Long-run shares of time of the {len(decisions)} best-ranked variants: productive "
        "work ends in a good product, wasted work in a failed attempt; OEE = APR over the "
        "ideal rate 1 / Σ τ (availability × performance × quality)."
    )
    table = _table(headers, rows, numeric=set(range(1, 8)))
    shift = ""  # the parts in the horizon asked for, first
    if best.horizon is not None:
        h = horizon_table(decisions)
        numeric = set(range(1, len(h.header)))
        shift = _table(h.header, h.rows, numeric=numeric, caption=h.title) + _para(h.note)
    return _section(
        "losses",
        "Where the time goes (loss breakdown)",
        shift + intro,
        table,
        _shares_chart(decisions),
        busy,
        _measured_losses(study.measured_losses),
    )


def _measured_losses(decisions: list[VariantDecision]) -> str:
    """The parts in the horizon and the shares of the measured experiments (no agents)."""
    if not decisions:
        return ""
    intro = _para(
        "In the measured experiments, from each one's measured information (sub-plan mean "
        "times and success rates, setup and troubleshooting times) through the same chain as "
        "its APR; point estimates."
    )
    return intro + "".join(
        _table(t.header, t.rows, numeric=set(range(1, len(t.header))), caption=t.title)
        for t in experiment_tables(decisions)
    )


def _levers_section(found: Sequence[VariantSensitivity], currency: str) -> str:
    """Each configuration's best variant with its levers: what 1 % better gains."""
    blocks = []
    for sensitivity in found:
        if not sensitivity.levers:
            continue
        rows = [
            [
                lever.action,
                lever.parameter,
                _num(lever.value, 6),
                f"{lever.gain:+.3g}",
                _num(lever.elasticity),
                "-" if lever.npv_gain is None else f"{lever.npv_gain:+,.0f}",
            ]
            for lever in sensitivity.levers[:10]
        ]
        headers = [
            "action",
            "parameter",
            "now",
            "% APR per 1 % better",
            "elasticity",
            f"NPV per 1 % better ({currency})",
        ]
        blocks.append(
            f"<h3>{_e(sensitivity.label)} ({_e(sensitivity.method)})</h3>"
            + _table(headers, rows, numeric={2, 3, 4, 5})
        )
    if not blocks:
        return ""
    return _section("levers", "Improvement levers", "".join(blocks))


def _measured_table(study: StudyAssessment) -> str:
    if study.measured is None:
        return ""
    chance = study.probability_best
    rows = [
        [
            e.experiment,
            e.task_plan,
            strategies_label(e.variant, ", "),
            str(e.episodes),
            f"{e.total_time:.2f}",
            f"{100 * e.success:.1f}",
            f"{e.apr:.4f}",
            f"[{e.apr_ci[0]:.4f}, {e.apr_ci[1]:.4f}]" if e.apr_ci else "-",
            _percent(chance.get(e.experiment)),
            f"{e.throughput:.4f}",
        ]
        for e in study.measured.experiments
    ]
    level = next((e.ci_level for e in study.measured.experiments if e.ci_level), 0.95)
    headers = ["experiment", "task plan", "strategies on", "episodes", "Σt (s)", "Πr (%)"]
    headers += ["APR (1/s)", f"APR {100 * level:g} % interval", "P(best)", "throughput (1/s)"]
    table = _table(headers, rows, numeric={3, 4, 5, 6, 7, 8, 9})
    return "<h3>Measured experiments</h3>\n" + table


def _ttest_table(study: StudyAssessment) -> str:
    if not study.ttests:
        return ""
    rows = [
        [
            key,
            f"{t.mean_a:.4g} ± {t.sd_a:.3g}",
            f"{t.mean_b:.4g} ± {t.sd_b:.3g}",
            f"{t.t:.4g}",
            f"{t.df:g}",
            f"{t.p:.3g}",
            t.verdict,
        ]
        for key, t in study.ttests.items()
    ]
    headers = ["comparison", "mean a (s)", "mean b (s)", "t", "df", "p", "verdict"]
    return "<h3>Data validation (t-tests on sub-plan times)</h3>\n" + _table(
        headers, rows, numeric={1, 2, 3, 4, 5}
    )


def _anova_parts(study: StudyAssessment) -> list[str]:
    if not (study.anova or study.anova_skipped):
        return []
    parts = ["<h3>Influence of strategies (ANOVA on APR)</h3>"]
    for key, result in study.anova.items():
        table = _table(ANOVA_HEADER, anova_rows(result), numeric=set(range(1, 11)), caption=key)
        lines = [*anova_design_lines(result), *result.notes]
        parts += [table, _items(lines)]
    parts += [_para(f"{key}: no ANOVA: {why}.") for key, why in study.anova_skipped.items()]
    if study.strategy_effects:
        parts.append("<h3>Strategy on vs off in the measured experiments (mean APR, % change)</h3>")
        parts.append(
            _items(
                f"{key}: {effects_text(effects)}" for key, effects in study.strategy_effects.items()
            )
        )
    return parts


def _configuration_table(study: StudyAssessment) -> str:
    c = study.configuration
    if c is None:
        return ""
    rows = [
        [
            g.group,
            str(g.n),
            f"{g.mean:.5g}",
            signed_percent(c.percent_difference[g.group]),
            f"{g.best:.5g}",
            _num(c.best_ratio[g.group]),
        ]
        for g in c.groups
    ]
    ref = c.reference
    headers = ["task plan", "n", "mean APR", f"vs {ref} (%)", "best APR", f"best / {ref}'s best"]
    return "<h3>Configurations</h3>\n" + _table(headers, rows, numeric={1, 2, 3, 4, 5})


def _whatif_list(study: StudyAssessment) -> str:
    if not study.whatifs:
        return ""
    return "<h3>Estimation of a new strategy</h3>\n" + _items(
        f"{key}: base APR {w.apr_base:.5g} 1/s; with success {w.success_new:.3g} the strategy "
        f"pays off while it adds less than {_num(w.breakeven_delta_t)} s to {w.subplan}."
        for key, w in study.whatifs.items()
    )


def _analysis_section(study: StudyAssessment, figures: Mapping[str, Figure]) -> str:
    parts = [
        _measured_table(study),
        _ttest_table(study),
        *_anova_parts(study),
        _configuration_table(study),
        _whatif_list(study),
    ]
    plots = [_figure(f) for name, f in figures.items() if name != "apr_by_variant"]
    if plots:
        parts += ["<h3>Plots</h3>", '<div class="plots">', *plots, "</div>"]
    parts = [p for p in parts if p]
    if not parts:
        return ""
    return _section("analysis", "Cross-analysis", *parts)


def _legend(study: StudyAssessment) -> str:
    if study.options.semantics == "concurrent":
        return _para(
            "States of the concurrent chains: done{...} are the completed actions, "
            "running{...} the actions under way (A 2/3: in the second of its three phases); "
            "setup and troubleshooting run alone."
        )
    return _para(
        "States of the chains: S0 setup, S1 ... Sm executing equivalent sub-plan SP1 ... SPm, "
        "S(m+1) troubleshooting; detection actions are starred and double-framed."
    )


def _appendix(study: StudyAssessment, diagrams: Mapping[str, Sequence[Figure]]) -> str:
    parts = [_legend(study)]
    for plan in study.evaluation.plans:
        group = plan.groups[0]
        systems = ", ".join(f"{a} ({s})" for a, s in group.systems.items())
        parts += [
            f'<h3 id="plan-{_e(plan.plan_id)}">{_e(plan.plan_id)}</h3>',
            _para(
                f"Pattern {group.pattern}; systems {systems}; {group.subplan_count} equivalent "
                f"sub-plans, {group.subplan_count + 2} CTMC states; factors "
                f"{', '.join(plan.factors) or 'none'}. Drawn with every factor off."
            ),
            *(_figure(f) for f in diagrams.get(plan.plan_id, ())),
        ]
    return _section("appendix", "Appendix: task plans and their chains", *parts)


_TOC = (
    ("warnings", "Warnings and assumptions"),
    ("ranking", "Ranking"),
    ("economics", "Economics"),
    ("losses", "Loss breakdown"),
    ("levers", "Levers"),
    ("analysis", "Cross-analysis"),
    ("appendix", "Appendix"),
)


def study_html(
    study: StudyAssessment,
    *,
    plots: Mapping[str, Figure] | None = None,
    diagrams: Mapping[str, Sequence[Figure]] | None = None,
    notes: Sequence[str] = (),
) -> str:
    """The page: the summary first, then each section that has something to show.

    ``plots`` are keyed by the plot's name (``apr_by_variant`` goes with the
    ranking, the others with the cross-analysis); ``diagrams`` by task plan;
    the levers are the study's (each configuration's best variant).  The
    warnings shown are the spec's (the CLI leaves out what ``--ignore`` drops
    before the study is assessed).
    """
    plots, diagrams = plots or {}, diagrams or {}
    model = study.spec.model
    econ = model.economics
    sections = {
        "warnings": _warnings_section(study, notes),
        "ranking": _ranking_section(study, plots),
        "economics": _economics_section(study),
        "losses": _loss_section(study),
        "levers": _levers_section(study.levers, (econ.currency if econ else "") or "currency"),
        "analysis": _analysis_section(study, plots),
        "appendix": _appendix(study, diagrams),
    }
    toc = "".join(f'<li><a href="#{k}">{_e(t)}</a></li>' for k, t in _TOC if sections[k])
    task = model.task
    about = [
        f"{label}: {text}"
        for label, text in (
            ("Goal", task.goal),
            ("Initial state", task.initial_state),
            ("Final state", task.final_state),
        )
        if text
    ]
    footer = f"Written by collabassess {__version__} from {study.spec.file}."
    return (
        "\n".join(
            [
                "<!DOCTYPE html>",
                '<html lang="en">',
                "<head>",
                '<meta charset="utf-8">',
                f'<meta http-equiv="Content-Security-Policy" content="{_POLICY}">',
                '<meta name="viewport" content="width=device-width, initial-scale=1">',
                f"<title>{_e(task.name)}: assessment</title>",
                '<link rel="icon" href="data:,">',
                f"<style>{PAGE_CSS}</style>",
                "</head>",
                "<body>",
                "<main>",
                _summary_section(study, f"Assessment of {task.name}"),
                f'<nav aria-label="contents"><ol>{toc}</ol></nav>',
                _items(about),
                *(s for s in sections.values() if s),
                "</main>",
                f"<footer>{_para(footer)}</footer>",
                "</body>",
                "</html>",
            ]
        )
        + "\n"
    )


def write_html_report(
    study: StudyAssessment,
    folder: Path,
    *,
    force: bool,
    plots: bool = True,
    pdf: bool = False,
) -> list[Path]:
    """Write ``report.html`` (and with ``pdf`` its print, ``report.pdf``) into ``folder``.

    The plots are drawn again as SVG (the same plots as the folder's PNGs) and
    the diagrams by Graphviz; without Graphviz the page says so in their place.

    Raises
    ------
    OutputError
        A file cannot be written (exists without ``force``, ...).
    ExportError
        With ``pdf``: no browser, or it could not print the page.
    """
    figures, notes = plot_figures(study) if plots else ({}, [])
    text = study_html(
        study,
        plots=figures,
        diagrams=diagram_figures(study),
        notes=notes,
    )
    page = folder / "report.html"
    write_atomic(page, text, force=force)
    if not pdf:
        return [page]
    from collabassess.report.pdf import print_pdf

    return [page, print_pdf(page, folder / "report.pdf", force=force)]
