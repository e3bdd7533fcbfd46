"""Money is computed in one place: the engine's results; the renderers only format.

The NPV and APR changes, the per-period costs and the IRR of a what-if are
properties of the engine's result (checked here against separate evaluations
of each side), and no module of ``collabassess/report`` does arithmetic on a
money figure (an AST scan: a percent, ``100 * x``, is formatting).
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

from collabassess.analysis.money import strategy_whatif
from collabassess.engine.check import load_spec
from collabassess.engine.evaluate import evaluate_spec
from collabassess.engine.materialise import evaluation_results
from collabassess.report.money import strategy_whatif_dict, strategy_whatif_text
from tests.conftest import ROOT, SPECS

MONEY = re.compile(
    r"npv|present_value|cash_flow|investment|cost|irr|rate_of_return|payback|breakeven"
)


def _money_arithmetic(path: Path) -> list[str]:
    found = []
    for node in ast.walk(ast.parse(path.read_text())):
        if not isinstance(node, ast.BinOp) or not isinstance(
            node.op, (ast.Add, ast.Sub, ast.Mult, ast.Div, ast.Pow)
        ):
            continue
        percent = isinstance(node.op, ast.Mult) and any(
            isinstance(side, ast.Constant) and side.value == 100 for side in (node.left, node.right)
        )
        names = [
            n.attr if isinstance(n, ast.Attribute) else n.id
            for n in ast.walk(node)
            if isinstance(n, (ast.Attribute, ast.Name))
        ]
        text = any(isinstance(n, ast.Constant) and isinstance(n.value, str) for n in ast.walk(node))
        if not percent and not text and any(MONEY.search(name) for name in names):
            found.append(f"{path.name}:{node.lineno}: {ast.unparse(node)}")
    return found


def test_no_renderer_computes_a_money_figure() -> None:
    found = [
        line
        for p in sorted((ROOT / "collabassess/report").glob("*.py"))
        for line in _money_arithmetic(p)
    ]
    assert not found, (
        "money computed in a renderer (compute it in the engine's result):\n" + "\n".join(found)
    )


def test_the_scan_finds_money_arithmetic(tmp_path: Path) -> None:
    bad = tmp_path / "bad.py"
    bad.write_text("def f(a, b):\n    return a.npv - b.npv, 100 * a.npv\n")
    assert len(_money_arithmetic(bad)) == 1


def test_the_strategy_whatif_changes_are_the_two_evaluations_difference() -> None:
    spec = load_spec(SPECS / "kitting.yaml")
    result = strategy_whatif(spec, "kitting", "CAM2")
    evaluated = {
        v.variant["CAM2"]: v for v in evaluation_results(evaluate_spec(spec)) if v.economics
    }
    off, on = evaluated[False], evaluated[True]
    assert on.economics is not None and off.economics is not None
    npv_on, npv_off = on.economics["net_present_value"], off.economics["net_present_value"]
    assert result.npv_change == pytest.approx(npv_on - npv_off, rel=1e-12)
    assert result.apr_change == pytest.approx(on.apr - off.apr, rel=1e-12)
    period = spec.model.economics.seconds_per_period  # type: ignore[union-attr]
    assert result.running_cost_per_period == pytest.approx(
        result.running_cost_per_second * period, rel=1e-15
    )
    data = strategy_whatif_dict(result)
    assert (data["apr_change"], data["npv_change"]) == (result.apr_change, result.npv_change)
    assert f"{result.running_cost_per_period:.6g}" in strategy_whatif_text(result)
