"""Text and JSON of the money what-ifs: a strategy off against on, an action changed."""

from __future__ import annotations

import math
from dataclasses import asdict
from typing import Any

from collabassess.levels import variant_words
from collabassess.results import ActionChange, MoneyFigures, StrategyWhatIf, VariantWhatIf

__all__ = [
    "strategy_whatif_dict",
    "strategy_whatif_text",
    "variant_whatif_dict",
    "variant_whatif_text",
]


def _num(value: float | None, digits: int = 6) -> str:
    if value is None or not math.isfinite(value):
        return "-"
    return f"{value:.{digits}g}"


def _payback(value: float | None) -> str:
    if value is None:
        return "-"
    return "never" if math.isnan(value) else f"{value:.4g}"


def _repaid_in(value: float | None) -> str:
    """``in 2.313 periods``, or ``never`` (within the horizon) where it is not repaid."""
    shown = _payback(value)
    return "never, within the horizon" if shown == "never" else f"in {shown} periods"


def _change(before: float | None, after: float | None) -> str:
    if before is None or after is None or not (math.isfinite(before) and math.isfinite(after)):
        return "-"
    delta = after - before
    percent = f" ({100 * delta / abs(before):+.2f} %)" if before else ""
    return f"{delta:+.6g}{percent}"


def _table(heads: tuple[str, str], a: MoneyFigures, b: MoneyFigures, currency: str) -> list[str]:
    unit = currency or "currency"
    rows = [("", heads[0], heads[1], "change")]
    rows.append(("APR (1/s)", _num(a.apr), _num(b.apr), _change(a.apr, b.apr)))
    if a.npv is not None and b.npv is not None:
        rows.append((f"NPV ({unit})", _num(a.npv, 8), _num(b.npv, 8), _change(a.npv, b.npv)))
        rows.append(
            ("payback (periods)", _payback(a.payback_periods), _payback(b.payback_periods), "")
        )
        rows.append(
            (
                f"cost per part ({unit})",
                _num(a.cost_per_part, 5),
                _num(b.cost_per_part, 5),
                _change(a.cost_per_part, b.cost_per_part),
            )
        )
    widths = [max(len(r[c]) for r in rows) for c in range(4)]
    return [
        "  "
        + "  ".join(
            cell.rjust(w) if c else cell.ljust(w)
            for c, (cell, w) in enumerate(zip(row, widths, strict=True))
        ).rstrip()
        for row in rows
    ]


def _changed_line(change: ActionChange | None) -> list[str]:
    if change is None:
        return []
    return [
        f"  with {change.action}'s {change.field} {_num(change.before)} -> {_num(change.after)}"
        " (its base value; strategies' effects apply on top)"
    ]


def strategy_whatif_text(result: StrategyWhatIf) -> str:
    """The strategy what-if as text: off/on table, its costs and the break-evens."""
    unit = result.currency or "currency"
    others = variant_words(result.variant) or "no other factors"
    title = f"{result.strategy} ({result.name})" if result.name else result.strategy
    lines = [
        f"what-if: strategy {title} off and on in {result.task_plan} [{others}], "
        f"{result.semantics} semantics",
        *_changed_line(result.changed),
        *_table(
            (f"without {result.strategy}", f"with {result.strategy}"),
            result.off,
            result.on,
            result.currency,
        ),
    ]
    if result.breakeven_investment is None or result.npv_per_running_cost is None:
        lines.append("  no break-even: the spec has no economics")
        return "\n".join(lines) + "\n"
    gain = result.npv_change or 0.0
    lines += [
        f"  {result.strategy} costs: investment {_num(result.investment, 8)} {unit}, running "
        f"{_num(result.running_cost_per_second)} {unit}/s "
        f"({_num(result.running_cost_per_period, 6)} {unit} per period)",
        f"  {'pays' if gain >= 0 else 'does not pay'}: NPV {_change(result.off.npv, result.on.npv)}"
        f" {unit} with it; its own investment is repaid (discounted) "
        + (
            "by the cash flow of the first period (counted at t = 0)"
            if result.payback_periods == 0 and result.investment > 0
            else _repaid_in(result.payback_periods)
        ),
    ]
    be_i, be_c = result.breakeven_investment, result.breakeven_running_cost_per_second
    be_c_period = result.breakeven_running_cost_per_period
    assert be_c is not None and be_c_period is not None
    if be_i >= 0:
        lines.append(
            f"  break-even investment: {_num(be_i, 8)} {unit} (NPV with it >= without up to "
            "this one-time cost, at its running cost)"
        )
    else:
        lines.append("  break-even investment: none (it does not pay even for nothing)")
    if be_c >= 0:
        lines.append(
            f"  break-even running cost: {_num(be_c)} {unit}/s = {_num(be_c_period, 6)} "
            f"{unit} per period (at its investment)"
        )
    else:
        lines.append("  break-even running cost: none (it does not pay even when free to run)")
    lines.append(
        f"  NPV is linear in both: -1 per {unit} of investment, "
        f"{_num(result.npv_per_running_cost, 8)} per {unit}/s of running cost (-T A)"
    )
    return "\n".join(lines) + "\n"


def strategy_whatif_dict(result: StrategyWhatIf) -> dict[str, Any]:
    """The strategy what-if as JSON-ready data (with the NPV and APR changes)."""
    return asdict(result) | {"apr_change": result.apr_change, "npv_change": result.npv_change}


def variant_whatif_text(result: VariantWhatIf) -> str:
    """The action what-if as text: the variant before and after."""
    c = result.changed
    lines = [
        f"what-if: {c.action}'s {c.field} {_num(c.before)} -> {_num(c.after)} in "
        f"{result.task_plan} [{variant_words(result.variant) or 'no factors'}], "
        f"{result.semantics} semantics",
        *_table(("before", "after"), result.before, result.after, result.currency),
    ]
    return "\n".join(lines) + "\n"


def variant_whatif_dict(result: VariantWhatIf) -> dict[str, Any]:
    """The action what-if as JSON-ready data."""
    return asdict(result) | {"apr_change": result.apr_change, "npv_change": result.npv_change}
