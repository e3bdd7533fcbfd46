"""What ``evaluate --input-draws`` adds to each output: intervals from ranged inputs, P(best)."""

from __future__ import annotations

import csv
import io
import json
from typing import Any

from collabassess.engine.inputs import InputUncertainty, VariantSpread
from collabassess.exception import InternalError
from collabassess.report.jsonout import json_text

__all__ = [
    "INPUT_CSV_COLUMNS",
    "input_uncertainty_dict",
    "input_uncertainty_lines",
    "with_input_uncertainty",
]

#: Per-variant CSV columns (``input_`` keeps them apart from the ``--data`` intervals).
INPUT_CSV_COLUMNS = (
    "input_apr_median",
    "input_apr_low",
    "input_apr_high",
    "input_npv_median",
    "input_npv_low",
    "input_npv_high",
    "input_p_best",
    "input_parts_median",
    "input_parts_low",
    "input_parts_high",
)


def _variant_dict(v: VariantSpread) -> dict[str, Any]:
    return {
        "task_plan": v.plan_id,
        "variant": v.variant,
        "label": v.label,
        "apr_nominal": v.apr_nominal,
        "apr_median": v.apr_median,
        "apr_low": v.apr_interval[0],
        "apr_high": v.apr_interval[1],
        "npv_median": v.npv_median,
        "npv_low": None if v.npv_interval is None else v.npv_interval[0],
        "npv_high": None if v.npv_interval is None else v.npv_interval[1],
        "probability_best": v.probability_best,
        "parts_nominal": v.parts_nominal,
        "parts_median": v.parts_median,
        "parts_low": None if v.parts_interval is None else v.parts_interval[0],
        "parts_high": None if v.parts_interval is None else v.parts_interval[1],
    }


def input_uncertainty_dict(u: InputUncertainty) -> dict[str, Any]:
    """The JSON object ``input_uncertainty`` (keys documented in docs/model.md)."""
    return {
        "draws": u.draws,
        "level": u.level,
        "seed": u.seed,
        "best_by": u.best_by,
        "horizon": None if u.horizon is None else {"seconds": u.horizon, "from": u.start},
        "inputs": [
            {
                "input": i.name,
                "value": i.range.value,
                "low": i.range.low,
                "high": i.range.high,
                "distribution": i.range.distribution,
            }
            for i in u.inputs
        ],
        "variants": [_variant_dict(v) for v in u.variants],
        "better": None
        if u.better is None
        else {
            "a": u.better.a,
            "b": u.better.b,
            "probability": u.better.probability,
            "difference_median": u.better.difference_median,
            "difference_low": u.better.difference_interval[0],
            "difference_high": u.better.difference_interval[1],
        },
    }


def _duration(seconds: float) -> str:
    hours = seconds / 3600
    return f"{hours:g} h" if hours >= 1 else f"{seconds:g} s"


def _per_hour(interval: tuple[float, float]) -> str:
    return f"[{3600 * interval[0]:.2f}, {3600 * interval[1]:.2f}]"


def _money(interval: tuple[float, float] | None) -> str:
    return "" if interval is None else f"  NPV [{interval[0]:,.0f}, {interval[1]:,.0f}]"


def _parts(v: VariantSpread) -> str:
    if v.parts_interval is None or v.parts_median is None:
        return ""
    low, high = v.parts_interval
    return f"  parts {v.parts_median:,.1f} [{low:,.1f}, {high:,.1f}]"


def input_uncertainty_lines(u: InputUncertainty) -> str:
    """The text section: per variant the APR (1/h), NPV and parts-per-shift intervals, P(best)."""
    level = f"{100 * u.level:g} %"
    lines = [
        "",
        f"How sure: {u.draws} joint draws of {len(u.inputs)} ranged inputs (thesis "
        f"semantics; {level} intervals; P(best) by {u.best_by.upper()})",
    ]
    for v in sorted(u.variants, key=lambda v: -v.probability_best):
        lines.append(
            f"  {v.label}: APR {3600 * v.apr_median:.2f}/h {_per_hour(v.apr_interval)}"
            f"{_money(v.npv_interval)}{_parts(v)}  P(best) {100 * v.probability_best:.1f} %"
        )
    if u.horizon is not None:
        lines.append(
            f"  parts = E[N(T)] in {_duration(u.horizon)} from a {u.start} start: the mean "
            "count, its interval over the inputs (not the shift-to-shift spread)"
        )
    if u.better is not None:
        better = u.better
        scale, unit, digits = (3600, "/h", 2) if u.best_by == "apr" else (1, "", 0)
        median, low, high = (
            f"{scale * x:+,.{digits}f}"
            for x in (better.difference_median, *better.difference_interval)
        )
        lines.append(
            f"  P({better.a} better than {better.b}) = {100 * better.probability:.1f} %; "
            f"{u.best_by.upper()} difference {median}{unit} [{low}, {high}]"
        )
    return "\n".join(lines) + "\n"


def _csv_cells(v: VariantSpread) -> list[str]:
    npv, parts = v.npv_interval, v.parts_interval
    cells: list[float | None] = [v.apr_median, *v.apr_interval]
    cells += [v.npv_median, *npv] if npv is not None else [None] * 3
    cells.append(v.probability_best)
    cells += [v.parts_median, *parts] if parts is not None else [None] * 3
    return ["" if c is None else repr(float(c)) for c in cells]


def _with_columns(text: str, u: InputUncertainty) -> str:
    """The evaluation's CSV with the input columns appended, row by row in variant order."""
    rows = list(csv.reader(io.StringIO(text)))
    if len(rows) - 1 != len(u.variants):
        raise InternalError("the CSV rows and the input draws' variants differ")
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow([*rows[0], *INPUT_CSV_COLUMNS])
    for row, spread in zip(rows[1:], u.variants, strict=True):
        if row[0] != spread.plan_id:
            raise InternalError(f"CSV row of {row[0]!r} met the draws of {spread.plan_id!r}")
        writer.writerow([*row, *_csv_cells(spread)])
    return out.getvalue()


def with_input_uncertainty(text: str, output_format: str, u: InputUncertainty) -> str:
    """An evaluation's output (text, table, markdown, json or csv) with the draws' figures."""
    if output_format == "json":
        document = json.loads(text)
        document["input_uncertainty"] = input_uncertainty_dict(u)
        return json_text(document)
    if output_format == "csv":
        return _with_columns(text, u)
    section = input_uncertainty_lines(u)
    if output_format == "markdown":
        title, *items = section.strip("\n").splitlines()
        section = "\n".join(["", f"## {title}", "", *(f"- {i.strip()}" for i in items)]) + "\n"
    return text + section
