"""Parts in a horizon and where the time goes, added to an evaluation's outputs.

Each renderer takes the evaluation's own output (text, JSON, CSV, Markdown)
and adds the decision figures of every variant it lists, in the same order:
JSON keys ``horizon``, ``time_shares``, ``oee`` and ``agents`` per result;
CSV columns after the evaluation's; a table in text and Markdown.
"""

from __future__ import annotations

import io
import re
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from collabassess.engine.decision import DecisionRequest, evaluation_decisions
from collabassess.engine.evaluate import Evaluation
from collabassess.report.console import TableStyle, print_titled, table_console
from collabassess.report.documents import evaluation_document
from collabassess.report.evaluation import PLAIN, render_csv, render_markdown, render_table
from collabassess.report.jsonout import json_document
from collabassess.report.serialize import DECISION_KEYS
from collabassess.report.verdict import evaluation_verdict, verdict_text
from collabassess.results import VariantDecision

__all__ = [
    "DECISION_RENDERERS",
    "DECISION_WIDTH",
    "DecisionTable",
    "csv_records",
    "decision_csv",
    "decision_dict",
    "decision_json",
    "decision_markdown",
    "decision_table",
    "experiment_tables",
    "horizon_table",
    "markdown_table",
    "render_decision",
    "request_dict",
    "shares_tables",
    "tables_text",
    "with_decision_columns",
]

#: One CSV record: quoted cells may hold commas, line breaks and doubled quotes.
_RECORD = re.compile(r'(?:"[^"]*"|[^"\r\n])*(?:\r\n|\n|\r|$)')


def decision_dict(decision: VariantDecision) -> dict[str, Any]:
    """The decision keys of a variant's JSON result (null where not asked for)."""
    out: dict[str, Any] = dict.fromkeys(DECISION_KEYS)
    h = decision.horizon
    if h is not None:
        out["horizon"] = {
            "seconds": h.seconds,
            "from": h.start,
            "expected": h.expected,
            "sd": h.sd,
            "p_at_least": None if h.target is None else {"n": h.target, "p": h.p_at_least},
            "first_product_time": h.first_product_time,
            "method": h.method,
            "steps": h.steps,
            "neglected": h.neglected,
            "renewal": {"expected": h.renewal_expected, "sd": h.renewal_sd},
        }
    if decision.time_shares is not None and decision.oee is not None:
        s, o = decision.time_shares, decision.oee
        out["time_shares"] = {
            "setup": s.setup,
            "troubleshooting": s.troubleshooting,
            "productive": s.productive,
            "wasted": s.wasted,
        }
        out["oee"] = {
            "availability": o.availability,
            "performance": o.performance,
            "quality": o.quality,
            "oee": o.oee,
            "ideal_rate": o.ideal_rate,
        }
        out["agents"] = (
            None  # a measured experiment's rows do not say who waited for whom
            if decision.agents is None
            else {name: {"busy": a.busy, "idle": a.idle} for name, a in decision.agents.items()}
        )
    return out


def decision_json(evaluation: Evaluation, request: DecisionRequest) -> str:
    """The evaluation's JSON document with each result's decision keys."""
    document = evaluation_document(evaluation, with_generator=True)
    for result, decision in zip(
        document["results"], evaluation_decisions(evaluation, request), strict=True
    ):
        result.update(decision_dict(decision))
    document["decision"] = request_dict(request)
    return json_document("evaluate", document, evaluation.spec.warnings)


def request_dict(request: DecisionRequest) -> dict[str, Any]:
    """The ``decision`` object of a JSON document: what was asked for."""
    return {
        "horizon_seconds": request.horizon,
        "from": request.start if request.horizon is not None else None,
        "target": request.target,
        "shares": request.shares,
        "truncation": request.truncation,
    }


def _columns(
    decisions: list[VariantDecision], request: DecisionRequest
) -> tuple[list[str], list[list[float | None]]]:
    """CSV column names and one list of values per variant (None: not applicable)."""
    agents = list(dict.fromkeys(n for d in decisions for n in (d.agents or {})))
    names: list[str] = []
    if request.horizon is not None:
        names += ["horizon_expected", "horizon_sd"]
        names += ["horizon_p_at_least"] if request.target is not None else []
        names += ["first_product_time"]
    if request.shares:
        names += ["share_setup", "share_troubleshooting", "share_productive", "share_wasted"]
        names += ["availability", "performance", "quality", "oee"]
        names += [f"busy_{a}" for a in agents]
    rows = []
    for d in decisions:
        row: list[float | None] = []
        if d.horizon is not None:
            h = d.horizon
            row += [h.expected, h.sd] + ([h.p_at_least] if h.target is not None else [])
            row.append(h.first_product_time)
        if d.time_shares is not None and d.oee is not None:
            s, o = d.time_shares, d.oee
            row += [s.setup, s.troubleshooting, s.productive, s.wasted]
            row += [o.availability, o.performance, o.quality, o.oee]
            own = d.agents or {}
            row += [own[a].busy if a in own else None for a in agents]
        rows.append(row)
    return names, rows


def with_decision_columns(
    csv_text: str, decisions: list[VariantDecision], request: DecisionRequest
) -> str:
    """A CSV (header, then one row per decision, in order) with the decision columns appended.

    The records are split where a line break lies outside quotes, so a
    quoted cell that holds a line break (an experiment named so in the
    data) stays in its row.
    """
    records = csv_records(csv_text)
    names, rows = _columns(decisions, request)
    out = [records[0] + "," + ",".join(names)]
    out += [
        line + "," + ",".join(map(_field, row)) for line, row in zip(records[1:], rows, strict=True)
    ]
    return "\n".join(out) + "\n"


def csv_records(csv_text: str) -> list[str]:
    r"""The records of a CSV text, each without its line break.

    Examples
    --------
    >>> csv_records('a,b\n"two\nlines",1\n')
    ['a,b', '"two\nlines",1']
    """
    found = (m.group() for m in _RECORD.finditer(csv_text))
    return [record.rstrip("\r\n") for record in found if record]


def _field(value: float | None) -> str:
    if value is None or value != value or value in (float("inf"), float("-inf")):
        return ""
    return repr(float(value))


def decision_csv(evaluation: Evaluation, request: DecisionRequest) -> str:
    """The evaluation's CSV with the decision columns appended to every row."""
    decisions = list(evaluation_decisions(evaluation, request))
    return with_decision_columns(render_csv(evaluation), decisions, request)


def _percent(value: float) -> str:
    return f"{100 * value:.2f}"


@dataclass(frozen=True)
class DecisionTable:
    """A decision table: title, header, rows, and a note on how it was computed."""

    title: str
    header: list[str]
    rows: list[list[str]]
    note: str = ""


def horizon_table(decisions: list[VariantDecision]) -> DecisionTable:
    """The parts in the horizon of each variant: E[N], sd, P(N >= target), first product."""
    h = decisions[0].horizon
    assert h is not None
    header = ["variant", "E[N]", "sd"]
    header += [f"P(N >= {h.target})"] if h.target is not None else []
    header += ["first product (s)"]
    rows = []
    for d in decisions:
        assert d.horizon is not None
        x = d.horizon
        row = [d.label, f"{x.expected:.2f}", f"{x.sd:.2f}"]
        row += [f"{x.p_at_least:.4f}"] if x.p_at_least is not None else []
        rows.append([*row, f"{x.first_product_time:.4g}"])
    title = f"Parts in {h.seconds / 3600:.4g} h from {h.start}"
    methods = {d.label: d.horizon.method for d in decisions if d.horizon is not None}
    if len(set(methods.values())) == 1:
        return DecisionTable(title, header, rows, f"Computed by {h.method}.")
    each = "; ".join(f"{label}: {method}" for label, method in methods.items())
    return DecisionTable(title, header, rows, f"Computed by: {each}.")


#: What the OEE note adds under the concurrent semantics, where one factor has no loss to show.
CONCURRENT_PERFORMANCE_NOTE = (
    " Concurrent semantics: performance is 1 by construction (the ideal cycle is the mean"
    " makespan of an attempt whose checks pass); lanes waiting for each other show as idle time."
)


def shares_tables(
    decisions: list[VariantDecision], semantics: str = "thesis"
) -> list[DecisionTable]:
    """Where the time goes (shares and the OEE split), then who is busy (one row per agent)."""
    header = ["variant", "setup %", "trouble %", "productive %", "wasted %"]
    header += ["avail.", "perf.", "quality", "OEE"]
    shares, agents = [], []
    for d in decisions:
        assert d.time_shares is not None and d.oee is not None
        s, o = d.time_shares, d.oee
        row = [d.label, *map(_percent, (s.setup, s.troubleshooting, s.productive, s.wasted))]
        shares.append(row + [f"{v:.4f}" for v in (o.availability, o.performance, o.quality, o.oee)])
        agents += [
            [d.label, name, _percent(a.busy), _percent(a.idle)]
            for name, a in (d.agents or {}).items()
        ]
    return [
        DecisionTable(
            "Where the time goes (long-run shares)",
            header,
            shares,
            "OEE = availability x performance x quality (docs/model.md, where the time goes)."
            + (CONCURRENT_PERFORMANCE_NOTE if semantics == "concurrent" else ""),
        ),
        DecisionTable(
            "Who is busy (long-run shares)", ["variant", "agent", "busy %", "idle %"], agents
        ),
    ]


def experiment_tables(decisions: list[VariantDecision]) -> list[DecisionTable]:
    """The horizon (if asked for) and the time shares of measured experiments, titled so.

    No agents' table: the rows give each action's mean time, not who waited.
    """
    import dataclasses

    tables = shares_tables(decisions)[:1]
    if decisions and decisions[0].horizon is not None:
        tables.insert(0, horizon_table(decisions))
    return [
        dataclasses.replace(t, title=t.title + ", measured", header=["experiment", *t.header[1:]])
        for t in tables
    ]


def _tables(decisions: list[VariantDecision], semantics: str) -> list[DecisionTable]:
    """The horizon table and the shares tables, those asked for."""
    first = decisions[0] if decisions else None
    tables = []
    if first is not None and first.horizon is not None:
        tables.append(horizon_table(decisions))
    if first is not None and first.time_shares is not None:
        tables += shares_tables(decisions, semantics)
    return tables


#: Width of the decision tables in text at most (they fit it whatever the number of agents).
DECISION_WIDTH = 110


def decision_table(
    evaluation: Evaluation, request: DecisionRequest, *, style: TableStyle = PLAIN
) -> str:
    """The evaluation's terminal tables, then the decision tables, then the verdict."""
    decisions = list(evaluation_decisions(evaluation, request))
    tables = tables_text(_tables(decisions, evaluation.options.semantics), style)
    verdict = evaluation_verdict(evaluation)
    tail = "\n" + verdict_text(verdict, min(style.width, 100)) if verdict is not None else ""
    return render_table(evaluation, style=style, with_verdict=False) + tables + tail


def tables_text(tables: list[DecisionTable], style: TableStyle = PLAIN) -> str:
    """Decision tables as terminal text: each titled, its note under it."""
    from dataclasses import replace

    from rich.table import Table

    console = table_console(replace(style, width=min(style.width, DECISION_WIDTH)))
    for t in tables:
        table = Table()
        for i, name in enumerate(t.header):
            text = i == 0 or name == "agent"
            table.add_column(name, justify="left" if text else "right", no_wrap=True)
        for row in t.rows:
            table.add_row(*row)
        print_titled(console, t.title, table)
        if t.note:
            console.print(t.note)
    file = console.file
    assert isinstance(file, io.StringIO)
    return file.getvalue()


def markdown_table(t: DecisionTable, level: str = "##") -> list[str]:
    """A decision table as a Markdown section: heading, table, note."""
    lines = [f"{level} {t.title}", ""]
    align = ["---" if i == 0 or name == "agent" else "---:" for i, name in enumerate(t.header)]
    lines += ["| " + " | ".join(t.header) + " |", "|" + "|".join(align) + "|"]
    lines += ["| " + " | ".join(row) + " |" for row in t.rows]
    return lines + (["", t.note] if t.note else [])


def decision_markdown(evaluation: Evaluation, request: DecisionRequest) -> str:
    """The evaluation's Markdown, then a section per decision table."""
    lines = []
    decisions = list(evaluation_decisions(evaluation, request))
    for t in _tables(decisions, evaluation.options.semantics):
        lines += ["", *markdown_table(t)]
    return render_markdown(evaluation).rstrip("\n") + "\n" + "\n".join(lines) + "\n"


DECISION_RENDERERS: dict[str, Callable[[Evaluation, DecisionRequest], str]] = {
    "text": decision_table,
    "table": decision_table,
    "json": decision_json,
    "csv": decision_csv,
    "markdown": decision_markdown,
}


def render_decision(
    evaluation: Evaluation,
    output_format: str,
    request: DecisionRequest,
    *,
    style: TableStyle = PLAIN,
) -> str:
    """The evaluation in ``output_format`` with the decision figures of ``request``.

    ``style`` (width, colour) is for the text tables only.
    """
    if output_format in ("text", "table"):
        return decision_table(evaluation, request, style=style)
    return DECISION_RENDERERS[output_format](evaluation, request)
