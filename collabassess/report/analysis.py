"""Renderers of the cross-analyses: text, JSON and Markdown."""

from __future__ import annotations

import math

from collabassess.levels import variant_label
from collabassess.report.jsonout import json_document
from collabassess.report.serialize import anova_dict
from collabassess.results import (
    AnovaResult,
    Comparison,
    ErrorRow,
    SumOfSquares,
    TestedRow,
    TTestResult,
    WhatIf,
)

__all__ = [
    "ANOVA_HEADER",
    "anova_design_lines",
    "anova_json",
    "anova_markdown",
    "anova_rows",
    "anova_text",
    "compare_text",
    "effects_text",
    "signed_percent",
    "ttest_text",
    "whatif_text",
]


def _num(value: float | None, digits: int = 6) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    if isinstance(value, float) and math.isinf(value):
        return "inf" if value > 0 else "-inf"
    return f"{value:.{digits}g}"


def signed_percent(value: float) -> str:
    """A percent change with its sign, two decimals; ``-`` where it is undefined (NaN).

    >>> signed_percent(12.345), signed_percent(-0.0), signed_percent(float("nan"))
    ('+12.35', '+0.00', '-')
    """
    if math.isnan(value):
        return "-"
    return f"{value + 0.0:+.2f}"  # + 0.0: a -0.0 shows as +0.00


def effects_text(effects: dict[str, float]) -> str:
    """Each strategy's change of mean APR with it on against off, in percent.

    >>> effects_text({"SA": 12.5, "SB": float("nan")})
    'SA +12.50 %, SB undefined (its mean APR with SB off is 0)'
    """
    return ", ".join(
        f"{f} undefined (its mean APR with {f} off is 0)"
        if math.isnan(v)
        else f"{f} {signed_percent(v)} %"
        for f, v in effects.items()
    )


def ttest_text(result: TTestResult) -> str:
    """The t-test as text: samples, difference and interval, t, df, p and the verdict."""
    lines = [
        f"{result.test} t-test, {result.alternative}, alpha = {result.alpha:g}",
        f"  {'group':<12} {'n':>5} {'mean':>12} {'sd':>12}",
        f"  {result.label_a:<12} {result.n_a:>5} {_num(result.mean_a):>12} {_num(result.sd_a):>12}",
        f"  {result.label_b:<12} {result.n_b:>5} {_num(result.mean_b):>12} {_num(result.sd_b):>12}",
        f"  difference {_num(result.mean_a - result.mean_b)}; "
        f"{100 * (1 - result.alpha):g} % CI [{_num(result.ci[0])}, {_num(result.ci[1])}]",
        f"  t = {_num(result.t, 5)}, df = {_num(result.df, 5)}, p = {_num(result.p, 4)}, "
        f"Cohen's d = {_num(result.cohen_d, 4)}",
        f"  verdict: {result.verdict}",
    ]
    return "\n".join(lines) + "\n"


def _title(result: AnovaResult) -> str:
    if result.method == "contrasts":
        return (
            f"2^{len(result.factors)} factorial ANOVA of {result.response} "
            f"({result.runs} runs, {result.replicates} per cell), alpha = {result.alpha:g}"
        )
    extra = f", {result.centre_points} centre points" if result.centre_points else ""
    return (
        f"factorial ANOVA of {result.response} ({result.runs} runs{extra}; type "
        f"{result.ss_type} sums of squares), alpha = {result.alpha:g}"
    )


def _plain_row(name: str, part: SumOfSquares | ErrorRow | TestedRow) -> list[str]:
    df, ss = part.df, part.sum_sq
    ms = ss / df if isinstance(ss, float) and df else getattr(part, "mean_sq", None)
    return [
        name,
        str(df),
        _num(ss, 4),
        _num(ms, 4),
        _num(getattr(part, "F", None), 4),
        _num(getattr(part, "p", None), 3),
        *[""] * 6,
    ]


def anova_rows(result: AnovaResult) -> list[list[str]]:
    """The cells of the ANOVA table under :data:`ANOVA_HEADER`, one list per row."""
    rows = []
    if result.block is not None:
        rows.append(_plain_row("Blocks", result.block))
    for t in result.terms:
        rows.append(
            [
                t.term,
                str(t.df),
                _num(t.sum_sq, 4),
                _num(t.mean_sq, 4),
                _num(t.F, 4),
                _num(t.p, 3),
                _num(t.effect, 4),
                f"{t.percent_contribution:.2f}",
                _num(t.mean_on, 5),
                _num(t.mean_off, 5),
                _num(t.percent_change, 4),
                "-" if t.significant is None else ("yes" if t.significant else "no"),
            ]
        )
    if result.curvature is not None:
        rows.append(_plain_row("Curvature", result.curvature))
    rows.append(_plain_row("Error", result.error))
    if result.lack_of_fit is not None and result.pure_error is not None:
        # Error split in two; without lack of fit the pure error would repeat the Error row.
        rows.append(_plain_row("  Lack of fit", result.lack_of_fit))
        rows.append(_plain_row("  Pure error", result.pure_error))
    rows.append(
        [
            "Total",
            str(result.total.df),
            _num(result.total.sum_sq, 4),
            *[""] * 9,
        ]
    )
    return rows


def anova_design_lines(result: AnovaResult) -> list[str]:
    """What the table does not show: method, aliases, coefficients, means, post-hoc, Lenth."""
    lines = []
    if result.method != "contrasts":
        lines.append(f"method: {result.method}")
    if result.confounded:
        lines.append("confounded with blocks (not estimated): " + ", ".join(result.confounded))
    if result.defining_relation:
        lines.append("defining relation: I = " + " = ".join(result.defining_relation))
        lines += ["alias chain: " + " = ".join(chain) for chain in result.aliases]
    if result.coefficients:
        lines.append(
            "coefficients (coded units): "
            + ", ".join(f"{k} {_num(v, 6)}" for k, v in result.coefficients.items())
        )
    if result.natural_coefficients:
        lines.append(
            "coefficients (natural units): "
            + ", ".join(f"{k} {_num(v, 6)}" for k, v in result.natural_coefficients.items())
        )
    for factor, means in result.level_means.items():
        lines.append(
            f"means of {factor}: " + ", ".join(f"{k} {_num(v, 6)}" for k, v in means.items())
        )
    lines += _posthoc_lines(result)
    if result.lenth:
        lenth = result.lenth
        if any(t.F is not None for t in result.terms):
            lines.append(
                "Lenth's method, a second reading: the F column is the verdict; read Lenth "
                f"instead only if the pooled {', '.join(result.pooled) or 'terms'} may hold "
                "real effects"
            )
        lines.append(
            f"Lenth: PSE = {_num(lenth.pse, 4)}, margin of error = "
            f"{_num(lenth.margin_of_error, 4)}, simultaneous margin = "
            f"{_num(lenth.simultaneous_margin_of_error, 4)} (df {_num(lenth.df, 3)})"
        )
        for term, entry in lenth.effects.items():
            lines.append(f"  Lenth {term}: t = {_num(entry.t, 4)}, p = {_num(entry.p, 3)}")
    return lines


def _posthoc_lines(result: AnovaResult) -> list[str]:
    """Tukey's comparisons, each family headed by its error and slice."""
    if not result.posthoc:
        return []
    first = result.posthoc[0]
    test = "Tukey" if first.test == "tukey" else "Dunnett"
    what = "Tukey's HSD" if test == "Tukey" else "Dunnett's test against the control a"
    lines = [
        f"{what} on the model's error (MS_E = {_num(first.ms_error, 5)} on "
        f"{first.df_error} df), difference = mean of b - mean of a:"
    ]
    for row in result.posthoc:
        within = "".join(f" within {k}={v}" for k, v in row.within.items())
        lines.append(
            f"{test} {row.factor}{within}: {row.a} vs {row.b}: difference "
            f"{_num(row.mean_difference, 5)}, adjusted p = {_num(row.p_adjusted, 3)}, "
            f"CI [{_num(row.ci[0], 5)}, {_num(row.ci[1], 5)}]"
            + (" (differs)" if row.differs else "")
        )
    return lines


def _critical_values(result: AnovaResult) -> str:
    """F(alpha; df, df_E) once per df pair of the table's terms."""
    pairs = dict.fromkeys((t.df, t.f_critical) for t in result.terms if t.f_critical is not None)
    if not pairs:
        return f"F({result.alpha:g}; 1, {result.error.df}) = {_num(result.f_critical, 5)}"
    return "; ".join(
        f"F({result.alpha:g}; {df}, {result.error.df}) = {_num(value, 5)}" for df, value in pairs
    )


ANOVA_HEADER = [
    "term",
    "df",
    "SS",
    "MS",
    "F0",
    "p",
    "effect",
    "% contrib",
    "mean on",
    "mean off",
    "% change",
    "signif.",
]


def anova_text(result: AnovaResult | dict[str, AnovaResult], by: str | None = None) -> str:
    """The ANOVA table as aligned text (one table per group of ``by``)."""
    if isinstance(result, dict):
        return "".join(f"== {by} = {k}\n{anova_text(v)}\n" for k, v in result.items())
    rows = [ANOVA_HEADER, *anova_rows(result)]
    widths = [max(len(r[i]) for r in rows) for i in range(len(ANOVA_HEADER))]
    lines = [_title(result)]
    lines += ["  " + "  ".join(c.rjust(w) for c, w in zip(r, widths, strict=True)) for r in rows]
    lines.append(f"  {_critical_values(result)}")
    lines += [f"  {line}" for line in anova_design_lines(result)]
    if result.rounded_to is not None:
        lines.append(f"  response rounded to {result.rounded_to} decimals first")
    lines += [f"  note: {n}" for n in result.notes]
    return "\n".join(lines) + "\n"


def anova_markdown(result: AnovaResult | dict[str, AnovaResult], by: str | None = None) -> str:
    """The ANOVA table as Markdown (one table per group of ``by``)."""
    if isinstance(result, dict):
        return "".join(f"### {by} = {k}\n\n{anova_markdown(v)}\n" for k, v in result.items())
    lines = [
        "| " + " | ".join(ANOVA_HEADER) + " |",
        "|" + "|".join(["---"] + ["---:"] * (len(ANOVA_HEADER) - 1)) + "|",
    ]
    lines += ["| " + " | ".join(r) + " |" for r in anova_rows(result)]
    lines += ["", f"{_critical_values(result)}."]
    lines += (
        ["", *(f"- {line}" for line in anova_design_lines(result))]
        if anova_design_lines(result)
        else []
    )
    lines += [f"{n[0].upper()}{n[1:]}." for n in result.notes]
    return "\n".join(lines) + "\n"


def anova_json(result: AnovaResult | dict[str, AnovaResult]) -> str:
    """The ANOVA as JSON (``groups`` per value of ``by``)."""
    if isinstance(result, dict):
        return json_document("anova-by", {"groups": {k: anova_dict(v) for k, v in result.items()}})
    return json_document("anova", anova_dict(result))


def compare_text(result: Comparison) -> str:
    """The comparison as text: groups, % difference, best values and verdicts."""
    lines = [
        f"{result.response} by {result.by} (reference {result.reference})",
        f"  {'group':<16} {'n':>5} {'mean':>12} {'vs ref %':>10} {'best':>12} "
        f"{'best/ref best':>14}",
    ]
    lines[1:1] = [f"  note: {note}" for note in result.notes]
    for g in result.groups:
        lines.append(
            f"  {g.group:<16} {g.n:>5} {_num(g.mean):>12} "
            f"{signed_percent(result.percent_difference[g.group]):>10} {_num(g.best):>12} "
            f"{_num(result.best_ratio[g.group], 4):>14}"
        )
    lines += [f"  {group}: {verdict}" for group, verdict in result.verdicts.items()]
    if result.probability_best:
        of_group = "its rows' mean" if result.group_value == "mean" else "its best row's"
        lines.append(
            f"  P(best) from the APR draws (a group's value: {of_group}): "
            + ", ".join(f"{g} {100 * p:.1f} %" for g, p in result.probability_best.items())
        )
        best_rows = sorted(result.row_probability_best.items(), key=lambda kv: -kv[1])[:5]
        lines.append(
            "  rows most often best: " + ", ".join(f"{n} {100 * p:.1f} %" for n, p in best_rows)
        )
    if result.winner:
        lines.append(f"  {result.winner}")
    return "\n".join(lines) + "\n"


def whatif_text(result: WhatIf) -> str:
    """The what-if as text: base APR, break-even extra time and the region."""
    lines = [
        f"what-if on {variant_label(result.task_plan, result.variant)} {result.subplan} "
        f"(tau = {_num(result.tau)} s, r {_num(result.success_base)} -> "
        f"{_num(result.success_new)})",
        f"  APR base {_num(result.apr_base)} 1/s; with the new success and no extra time "
        f"{_num(result.apr_new_at_zero)} 1/s",
        f"  break-even extra time: {_num(result.breakeven_delta_t)} s "
        + (
            "(cost-effective below it)"
            if result.breakeven_delta_t > 0
            else "(never cost-effective)"
        ),
    ]
    lines.append("  success -> break-even extra time (s):")
    for point in result.region[:: max(1, len(result.region) // 5)]:
        lines.append(f"    r = {point['success']:.3f}: {_num(point['breakeven_delta_t'], 5)}")
    return "\n".join(lines) + "\n"
