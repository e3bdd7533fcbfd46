"""What to improve: the improvement levers of each variant, added to an evaluation's outputs.

JSON: each result's ``sensitivity`` (null without ``--sensitivity``) is
{``method``, ``detail``, ``rank_by``, ``levers``: [{``action``, ``parameter``,
``value``, ``d_apr``, ``elasticity``, ``gain``, ``d_npv``, ``npv_gain``}, ...]
best first}.  CSV (one row per
variant): the top lever's columns after the others.  The long format (one
row per variant and lever) is :func:`levers_csv`.  Text and Markdown: a
table of the best :data:`SHOWN_LEVERS` levers per variant.
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Iterable, Sequence
from dataclasses import asdict
from typing import Any

from collabassess.engine.sensitivity import Lever, VariantSensitivity
from collabassess.report.jsonout import json_text

__all__ = [
    "LONG_COLUMNS",
    "SHOWN_LEVERS",
    "TOP_COLUMNS",
    "lever_rows",
    "levers_csv",
    "levers_markdown",
    "levers_section",
    "levers_table",
    "sensitivity_dict",
    "with_levers",
]

#: Levers shown per variant in the text and Markdown tables.
SHOWN_LEVERS = 5
#: The columns a variant's CSV row gains (its best lever).
TOP_COLUMNS = (
    "top_lever",
    "top_lever_parameter",
    "top_lever_value",
    "top_lever_gain",
    "top_lever_d_apr",
    "top_lever_npv_gain",
)
#: The columns of the long format, one row per variant and lever.
LONG_COLUMNS = (
    "task_plan",
    "variant",
    "rank",
    "action",
    "parameter",
    "value",
    "d_apr",
    "elasticity",
    "gain",
    "d_npv",
    "npv_gain",
    "method",
)


def _lever_dict(lever: Lever) -> dict[str, Any]:
    """action, parameter, value, d_apr, elasticity, gain, d_npv, npv_gain (in that order)."""
    return asdict(lever)


def sensitivity_dict(found: VariantSensitivity) -> dict[str, Any]:
    """The ``sensitivity`` key of a variant's JSON result."""
    return {
        "method": found.method,
        "detail": found.detail,
        "rank_by": found.rank_by,
        "levers": [_lever_dict(lever) for lever in found.levers],
    }


def _field(value: object) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return ""
    return repr(float(value)) if isinstance(value, float) else str(value)


def _json(document_text: str, found: Sequence[VariantSensitivity]) -> str:
    document = json.loads(document_text)
    for result, sensitivity in zip(document["results"], found, strict=True):
        result["sensitivity"] = sensitivity_dict(sensitivity)
    return json_text(document)


def _csv(table_text: str, found: Sequence[VariantSensitivity]) -> str:
    lines = table_text.splitlines()
    out = [lines[0] + "," + ",".join(TOP_COLUMNS)]
    for line, sensitivity in zip(lines[1:], found, strict=True):
        top = sensitivity.levers[0] if sensitivity.levers else None
        values = (
            [top.action, top.parameter, top.value, top.gain, top.d_apr, top.npv_gain]
            if top is not None
            else [None] * len(TOP_COLUMNS)
        )
        out.append(line + "," + ",".join(_csv_quoted(v) for v in values))
    return "\n".join(out) + "\n"


def _csv_quoted(value: object) -> str:
    text = _field(value)
    if any(c in text for c in ',"\n'):
        return '"' + text.replace('"', '""') + '"'
    return text


def lever_rows(found: Iterable[VariantSensitivity]) -> list[list[object]]:
    """The long format's rows (:data:`LONG_COLUMNS`), variant by variant, best lever first."""
    rows: list[list[object]] = []
    for sensitivity in found:
        for rank, lever in enumerate(sensitivity.levers, start=1):
            rows.append(
                [
                    sensitivity.task_plan,
                    sensitivity.label,
                    rank,
                    *_lever_dict(lever).values(),
                    sensitivity.method,
                ]
            )
    return rows


def levers_csv(found: Iterable[VariantSensitivity]) -> str:
    """The long format: one row per variant and lever (:data:`LONG_COLUMNS`)."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(LONG_COLUMNS)
    for row in lever_rows(found):
        writer.writerow([_field(v) for v in row])
    return buffer.getvalue()


_HEADER = ["#", "action", "parameter", "value", "elasticity", "dAPR/dx", "APR gain %", "NPV gain"]


def _rows(found: VariantSensitivity, shown: int) -> list[list[str]]:
    rows = []
    for rank, lever in enumerate(found.levers[:shown], start=1):
        rows.append(
            [
                str(rank),
                lever.action,
                lever.parameter,
                f"{lever.value:.6g}",
                f"{lever.elasticity:+.4f}",
                f"{lever.d_apr:+.4g}",
                f"{lever.gain:.4f}",
                "-" if lever.npv_gain is None else f"{lever.npv_gain:,.2f}",
            ]
        )
    return rows


def _title(found: VariantSensitivity) -> str:
    if not found.levers:
        return f"Improvement levers of {found.label}: {found.detail}"
    return f"Improvement levers of {found.label} ({found.detail})"


LEGEND = (
    "APR gain % = the APR's gain in % for a 1 % improvement (1 % less time, or 1 % fewer "
    "failures); NPV gain = the NPV's gain for that improvement; elasticity = d ln APR / d ln x."
)


def levers_table(found: Sequence[VariantSensitivity], shown: int = SHOWN_LEVERS) -> str:
    """Terminal tables: the best ``shown`` levers of every variant, and the legend."""
    from rich.console import Console
    from rich.table import Table

    from collabassess.report.console import print_titled

    console = Console(
        file=io.StringIO(), width=160, color_system=None, force_terminal=False, markup=False
    )
    for sensitivity in found:
        table = Table()
        for i, name in enumerate(_HEADER):
            table.add_column(name, justify="left" if i in (1, 2) else "right")
        for row in _rows(sensitivity, shown):
            table.add_row(*row)
        print_titled(console, _title(sensitivity), table)
    console.print(LEGEND)
    file = console.file
    assert isinstance(file, io.StringIO)
    return file.getvalue()


def levers_markdown(found: Sequence[VariantSensitivity], shown: int = SHOWN_LEVERS) -> str:
    """A Markdown table of the best ``shown`` levers per variant (## headings)."""
    lines = []
    for sensitivity in found:
        lines += ["", f"## {_title(sensitivity)}", ""]
        lines += ["| " + " | ".join(_HEADER) + " |", "|---:|---|---|" + "---:|" * 5]
        lines += ["| " + " | ".join(row) + " |" for row in _rows(sensitivity, shown)]
    return "\n".join([*lines, "", LEGEND]) + "\n"


def with_levers(text: str, output_format: str, found: Sequence[VariantSensitivity]) -> str:
    """An evaluation's output (``text`` in ``output_format``) with the levers of ``found`` added.

    ``found`` lists the variants in the order of the output's results.
    """
    if output_format == "json":
        return _json(text, found)
    if output_format == "csv":
        return _csv(text, found)
    if output_format == "markdown":
        return text.rstrip("\n") + "\n" + levers_markdown(found)
    return text + levers_table(found)


def levers_section(
    found: Sequence[VariantSensitivity], shown: int = SHOWN_LEVERS, *, drawn: bool = False
) -> list[str]:
    """report.md's "What to improve" section: the levers of each configuration's best variant.

    ``drawn``: the report folder holds their plots (``plots/levers_*.png``), so the
    section points to them; without plots it names only ``levers.csv``.
    """
    if not found:
        return []
    where = (
        "`levers.csv` lists all, `plots/levers_*.png` draws them"
        if drawn
        else ("`levers.csv` lists all")
    )
    lines = [
        "## What to improve (levers)",
        "",
        "The exact sensitivities of each configuration's best variant, best lever first "
        f"(the best {shown}; {where}).",
    ]
    for sensitivity in found:
        lines += ["", f"### {_title(sensitivity)}", ""]
        if sensitivity.levers:
            lines += ["| " + " | ".join(_HEADER) + " |", "|---:|---|---|" + "---:|" * 5]
            lines += ["| " + " | ".join(row) + " |" for row in _rows(sensitivity, shown)]
    return [*lines, "", LEGEND, ""]
