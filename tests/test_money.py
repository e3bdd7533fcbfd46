"""Strategies that carry money, cost per part, ranking by money and the money what-ifs.

Oracles: numpy-financial and exact fractions for the economics, the JSON
sorted by hand for the rankings, a bisection on the evaluated NPV for the
break-evens, and a hand computation for the cost per part.
"""

from __future__ import annotations

import copy
import json
import math
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np
import numpy_financial as npf
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from collabassess.analysis.money import action_whatif, strategy_whatif
from collabassess.api import from_dict, validate_files
from collabassess.engine.check import load_spec
from collabassess.engine.evaluate import evaluate_spec
from collabassess.engine.materialise import dominance, evaluation_results, ranking
from collabassess.engine.sweep import sweep_spec
from collabassess.exception import AnalysisError, SelectionError
from tests.conftest import SPECS, run_cli

#: One lane: A, then the check B, then C; strategy S only costs money.
EXAMPLE: dict[str, Any] = {
    "version": 1,
    "task": {"name": "cost-per-part-example"},
    "agents": {
        "R": {"type": "robot", "manipulators": ["arm"], "cost_per_hour": 36, "investment": 10000}
    },
    "actions": {
        "setup": {"kind": "setup", "time": 2},
        "recover": {"kind": "troubleshooting", "time": 8},
        "A": {"time": 6},
        "B": {
            "time": 2,
            "success": 0.8,
            "detection": True,
            "rework_cost_per_second": 0.5,
            "rework_cost_per_failure": 1,
        },
        "C": {"time": 2},
    },
    "task_plans": {"P": {"agent": "R", "sequence": ["A", "B", "C"], "factors": ["S"]}},
    "strategies": {
        "S": {
            "name": "Extra fixture",
            "investment": 5000,
            "cost_per_second": 0.002,
            "cost_per_period": 288,
        }
    },
    "economics": {
        "profit_per_product": 3,
        "interest_rate": 0.01,
        "periods": 12,
        "seconds_per_period": 28800,
        "currency": "EUR",
    },
}

T = Fraction(28800)
I_RATE = Fraction(1, 100)
N = 12
APR = Fraction(2, 29)  # E = 8 + 0.8 * 2 + 0.2 * (8 + 2) = 11.6 s, R = 0.8
REWORK = Fraction(2, 10) * Fraction(1, 2) + Fraction(1, 58)  # (1 - r) C + phi c, phi = 1/58
C_R = Fraction(36, 3600)
C_S = Fraction(2, 1000) + Fraction(288) / T


def _example(*, paying: bool = False, **changes: Any) -> dict[str, Any]:
    """The example; ``paying``: S also makes the check fail a quarter as often."""
    data = copy.deepcopy(EXAMPLE)
    if paying:
        data["strategies"]["S"]["effects"] = [{"change": "B", "failure_scale": 0.25}]
    for key, value in changes.items():
        data["strategies"]["S"][key] = value
    return data


def _by_variant(spec_data: dict[str, Any]) -> dict[bool, dict[str, float]]:
    evaluation = evaluate_spec(from_dict(spec_data))
    out = {}
    for result in evaluation_results(evaluation):
        assert result.economics is not None
        out[result.variant["S"]] = result.economics | {"apr": result.apr}
    return out


def _exact(strategy_on: bool) -> dict[str, Fraction]:
    running = C_R + (C_S if strategy_on else 0) + REWORK
    flow = APR * 3 - running
    investment = Fraction(15000 if strategy_on else 10000)
    annuity = sum((1 + I_RATE) ** -t for t in range(N + 1))
    crf = I_RATE * (1 + I_RATE) ** N / ((1 + I_RATE) ** N - 1)
    return {
        "flow": flow,
        "npv": flow * T * annuity - investment,
        "investment": investment,
        "cost_per_part": running / APR + investment * crf / (APR * T),
    }


@pytest.mark.parametrize("on", [False, True])
def test_variant_economics_with_a_strategy_investment(on: bool) -> None:
    economics = _by_variant(EXAMPLE)[on]
    exact = _exact(on)
    assert economics["apr"] == pytest.approx(float(APR), rel=1e-14)
    assert economics["cash_flow_per_second"] == pytest.approx(float(exact["flow"]), rel=1e-13)
    assert economics["investment"] == float(exact["investment"])
    assert economics["strategy_investment"] == (5000.0 if on else 0.0)
    assert economics["strategy_cost_per_second"] == pytest.approx(float(C_S) if on else 0.0)
    assert economics["net_present_value"] == pytest.approx(float(exact["npv"]), rel=1e-12)
    per_period = economics["cash_flow_per_period"]
    flows = [per_period - float(exact["investment"])] + [per_period] * N
    assert economics["net_present_value"] == pytest.approx(npf.npv(0.01, flows), rel=1e-12)
    assert economics["internal_rate_of_return"] == pytest.approx(npf.irr(flows), rel=1e-9)
    # payback: the interpolated period where the cumulative discounted flow meets I
    cumulative = np.cumsum([per_period / 1.01**t for t in range(N + 1)])
    k = int(np.searchsorted(cumulative, float(exact["investment"])))
    before = cumulative[k - 1] if k else 0.0
    by_hand = k - 1 + (float(exact["investment"]) - before) / (per_period / 1.01**k)
    assert economics["discounted_payback_periods"] == pytest.approx(by_hand, rel=1e-12)


def test_cost_per_part_by_hand_and_as_the_model_page_says() -> None:
    economics = _by_variant(EXAMPLE)
    for on in (False, True):
        exact = _exact(on)["cost_per_part"]
        assert economics[on]["cost_per_part"] == pytest.approx(float(exact), rel=1e-13)
    # the worked example of docs/model.md
    assert float((C_R + C_S + REWORK) / APR) == pytest.approx(2.019, rel=1e-15)
    assert round(economics[True]["cost_per_part"], 5) == 2.68999
    assert round(economics[False]["cost_per_part"], 5) == 2.29233
    text = (Path(__file__).resolve().parents[1] / "docs" / "model.md").read_text()
    assert "**2.68999 EUR per\n  part**" in text and "1.845 + 0.447329 = 2.29233" in text


def test_cost_per_part_is_null_at_zero_apr_and_without_periods() -> None:
    data = copy.deepcopy(EXAMPLE)
    data["actions"]["B"]["success"] = 0.0
    economics = _by_variant(data)
    assert economics[True]["apr"] == 0.0 and math.isnan(economics[True]["cost_per_part"])
    data = copy.deepcopy(EXAMPLE)
    data["economics"]["periods"] = 0
    economics = _by_variant(data)
    assert math.isnan(economics[True]["cost_per_part"])  # an investment, no period to recover it


def test_cost_per_hour_is_cost_per_second_times_3600() -> None:
    data = copy.deepcopy(EXAMPLE)
    data["agents"]["R"] = {
        "type": "robot",
        "manipulators": ["arm"],
        "cost_per_second": 0.01,
        "investment": 10000,
    }
    assert _by_variant(data) == _by_variant(EXAMPLE)


def test_applied_strategy_costs_in_every_variant() -> None:
    data = copy.deepcopy(EXAMPLE)
    data["task_plans"]["P"]["factors"] = []
    data["task_plans"]["P"]["apply"] = ["S"]
    (only,) = evaluation_results(evaluate_spec(from_dict(data)))
    assert only.economics is not None
    assert only.economics["net_present_value"] == pytest.approx(float(_exact(True)["npv"]))


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    st.floats(min_value=0, max_value=1e9, allow_nan=False),
    st.floats(min_value=0, max_value=1e9, allow_nan=False),
)
def test_npv_is_decreasing_and_linear_in_a_strategy_investment(a: float, b: float) -> None:
    npv_a = _by_variant(_example(investment=a))[True]["net_present_value"]
    npv_b = _by_variant(_example(investment=b))[True]["net_present_value"]
    npv_0 = _by_variant(_example(investment=0))[True]["net_present_value"]
    scale = max(1.0, abs(npv_0), a, b)
    assert npv_a - npv_b == pytest.approx(b - a, abs=1e-12 * scale)  # slope -1
    assert npv_a == pytest.approx(npv_0 - a, abs=1e-12 * scale)
    if a <= b:
        assert npv_a >= npv_b
    if b - a > 1e-9 * scale:  # beyond the resolution of the NPV: strictly decreasing
        assert npv_a > npv_b


def test_breakeven_investment_closed_form_and_bisection() -> None:
    result = strategy_whatif(from_dict(_example(paying=True)), "P", "S")
    assert result.off.npv is not None and result.on.npv is not None
    assert result.on.npv > result.off.npv and result.breakeven_investment is not None
    star = result.breakeven_investment
    at_star = _by_variant(_example(paying=True, investment=star))[True]
    assert at_star["net_present_value"] == pytest.approx(result.off.npv, rel=1e-9)

    def gap(investment: float) -> float:
        on = _by_variant(_example(paying=True, investment=investment))[True]
        return on["net_present_value"] - (result.off.npv or 0.0)

    low, high = 0.0, 1e6
    assert gap(low) > 0 > gap(high)
    while high - low > 1e-6:
        middle = (low + high) / 2
        low, high = (middle, high) if gap(middle) >= 0 else (low, middle)
    assert star == pytest.approx((low + high) / 2, abs=1e-5)


def test_breakeven_running_cost_closed_form() -> None:
    result = strategy_whatif(from_dict(_example(paying=True)), "P", "S")
    assert result.breakeven_running_cost_per_second is not None
    assert result.npv_per_running_cost is not None and result.off.npv is not None
    assert result.running_cost_per_second == pytest.approx(float(C_S))
    star = result.breakeven_running_cost_per_second
    assert star > result.running_cost_per_second
    # the same running cost said per second only
    at_star = _by_variant(_example(paying=True, cost_per_second=star, cost_per_period=0))[True]
    assert at_star["net_present_value"] == pytest.approx(result.off.npv, rel=1e-9)
    annuity = float(sum((1 + I_RATE) ** -t for t in range(N + 1)))
    assert result.npv_per_running_cost == pytest.approx(-28800 * annuity, rel=1e-14)


def test_strategy_that_never_pays_has_a_negative_breakeven() -> None:
    result = strategy_whatif(from_dict(_example(investment=0, cost_per_period=0)), "P", "S")
    # S changes nothing but costs 0.002 EUR/s: it never pays, even free of investment
    assert result.breakeven_investment is not None and result.breakeven_investment < 0
    assert result.breakeven_running_cost_per_second == pytest.approx(0.0, abs=1e-12)


def test_breakeven_on_the_bundled_kitting_spec() -> None:
    spec = load_spec(SPECS / "kitting.yaml")
    result = strategy_whatif(spec, "kitting", "CAM2")
    assert result.on.apr > result.off.apr
    assert result.on.npv is not None and result.off.npv is not None
    assert result.on.npv > result.off.npv
    assert result.breakeven_investment == pytest.approx(
        8000 + result.on.npv - result.off.npv, rel=1e-12
    )
    assert result.payback_periods is not None and 0 < result.payback_periods < 36
    data = yaml.safe_load((SPECS / "kitting.yaml").read_text())
    data["strategies"]["CAM2"]["investment"] = result.breakeven_investment
    changed = evaluate_spec(from_dict(data))
    npv_on = [
        v.economics["net_present_value"]
        for v in evaluation_results(changed)
        if v.variant["CAM2"] and v.economics
    ]
    assert npv_on == [pytest.approx(result.off.npv, rel=1e-9)]


def test_strategy_whatif_under_the_concurrent_semantics() -> None:
    from collabassess.engine.concurrent import EvaluationOptions

    spec = load_spec(SPECS / "kitting.yaml")
    options = EvaluationOptions(semantics="concurrent", cv=0.5)
    result = strategy_whatif(spec, "kitting", "CAM2", options=options)
    evaluation = evaluate_spec(spec, options=options)
    npv = {
        v.variant["CAM2"]: v.economics["net_present_value"]
        for v in evaluation_results(evaluation)
        if v.economics
    }
    assert result.semantics == "concurrent"
    assert (result.off.npv, result.on.npv) == (npv[False], npv[True])
    assert result.breakeven_investment == pytest.approx(8000 + npv[True] - npv[False])


def test_action_whatif_re_evaluates_the_changed_spec() -> None:
    spec = from_dict(EXAMPLE)
    result = action_whatif(spec, "P", "A", time=4.0)
    data = copy.deepcopy(EXAMPLE)
    data["actions"]["A"]["time"] = 4.0
    by_hand = _by_variant(data)[False]
    assert result.changed.before == 6.0 and result.changed.after == 4.0
    assert result.after.apr == pytest.approx(by_hand["apr"], rel=1e-15)
    assert result.after.npv == pytest.approx(by_hand["net_present_value"], rel=1e-15)
    assert result.before.apr == pytest.approx(float(APR))
    success = action_whatif(spec, "P", "B", {"S": True}, success=0.9)
    data["actions"]["A"]["time"] = 6.0
    data["actions"]["B"]["success"] = 0.9
    assert success.after.npv == pytest.approx(_by_variant(data)[True]["net_present_value"])
    with pytest.raises(AnalysisError, match="not a detection action"):
        action_whatif(spec, "P", "A", success=0.5)
    with pytest.raises(AnalysisError, match="time"):
        action_whatif(spec, "P", "A", time=-1.0)
    with pytest.raises(SelectionError):
        action_whatif(spec, "P", "nope", time=1.0)
    with pytest.raises(SelectionError):
        strategy_whatif(spec, "P", "S", {"S": True})


def _ranked_by_hand(document: dict[str, Any], key: str) -> list[tuple[str, dict[str, bool]]]:
    rows = []
    for index, result in enumerate(document["results"]):
        economics = result["economics"] or {}
        value = {
            "apr": -result["apr"],
            "npv": -(economics.get("net_present_value") or -math.inf),
            "cost-per-part": economics.get("cost_per_part"),
            "payback": economics.get("discounted_payback_periods"),
        }[key]
        plans = list(dict.fromkeys(r["task_plan"] for r in document["results"]))
        missing = value is None or (isinstance(value, float) and math.isnan(value))
        rows.append(
            (missing, math.inf if missing else value, plans.index(result["task_plan"]), index)
        )
    rows.sort()
    results = document["results"]
    return [(results[i]["task_plan"], results[i]["variant"]) for *_, i in rows]


@pytest.mark.parametrize("key", ["apr", "npv", "cost-per-part", "payback"])
@pytest.mark.parametrize("spec", ["pih.yaml", "hrc-screwing.yaml", "kitting.yaml"])
def test_rank_by_orders_as_the_json_sorted_by_hand(key: str, spec: str) -> None:
    result = run_cli("evaluate", str(SPECS / spec), "-f", "json", "--all", "--rank-by", key)
    assert result.returncode == 0, result.stderr
    document = json.loads(result.stdout)
    assert document["rank_by"] == key and document["dominance"]["rank_by"] == key
    ranked = [(r["task_plan"], r["variant"]) for r in document["ranking"]]
    assert len(ranked) == min(20, len(document["results"]))  # the top 20 over all plans
    assert ranked == _ranked_by_hand(document, key)[: len(ranked)]
    for row in document["ranking"]:
        assert row["apr"] > 0 and row["npv"] is not None  # APR and NPV either way
    first = document["ranking"][0]
    best = document["dominance"]["best"][first["task_plan"]]
    assert (best["variant"], best["npv"]) == (first["variant"], first["npv"])
    assert document["dominance"]["leader"] == first["task_plan"]


def test_rank_by_npv_and_apr_disagree_where_the_money_says_so() -> None:
    spec = load_spec(SPECS / "hrc-screwing.yaml")
    by_apr = sweep_spec(spec, ["dual-arm"], top=1)
    by_npv = sweep_spec(spec, ["dual-arm"], top=1, rank_by="npv")
    assert ranking(by_apr)[0].variant == {"RG": False}
    assert ranking(by_npv)[0].variant == {"RG": True}  # lower APR, higher NPV
    assert dominance(by_npv).best["dual-arm"].variant == {"RG": True}
    assert by_npv.summaries["dual-arm"].best.variant == {"RG": False}  # the APR summary


def test_money_ranking_is_refused_without_economics(tmp_path: Path) -> None:
    data = yaml.safe_load((SPECS / "kitting.yaml").read_text())
    del data["economics"]
    path = tmp_path / "no-money.yaml"
    path.write_text(yaml.safe_dump(data))
    for key in ("npv", "cost-per-part", "payback"):
        for fmt in ("text", "csv", "json"):
            result = run_cli("evaluate", str(path), "-f", fmt, "--rank-by", key)
            assert result.returncode == 2, (key, fmt)
            assert "--rank-by" in result.stderr and "economics" in result.stderr
            assert result.stdout == ""
    plain = run_cli("evaluate", str(path), "--rank-by", "apr")
    assert plain.returncode == 0 and "NPV" not in plain.stdout
    with pytest.raises(SelectionError):
        ranking(evaluate_spec(load_spec(path)), "npv")
    report = run_cli("report", str(path), "-o", str(tmp_path / "r"), "--rank-by", "npv")
    assert report.returncode == 2


def test_report_ranks_by_npv(tmp_path: Path) -> None:
    result = run_cli(
        "report",
        str(SPECS / "hrc-screwing.yaml"),
        "-o",
        str(tmp_path / "r"),
        "--no-plots",
        "--rank-by",
        "npv",
        "-q",
    )
    assert result.returncode == 0, result.stderr
    text = (tmp_path / "r" / "report.md").read_text()
    assert "Ranked by NPV, high to low." in text
    rows = [line for line in text.splitlines() if line.startswith("| 1 | dual-arm | RG |")]
    assert rows, text


SPEC_ERRORS = {
    "both_costs": (
        "  R: {type: robot, manipulators: [arm], cost_per_second: 0.01, cost_per_hour: 36}\n",
        "cost-per-hour-and-second",
        (7, 64),
    ),
    "negative_investment": ("", "out-of-range", (16, 17)),
    "unknown_key": ("", "unknown-key", (16, 5)),
}


def _bad_spec(kind: str) -> str:
    agent = (
        SPEC_ERRORS["both_costs"][0]
        if kind == "both_costs"
        else ("  R: {type: robot, manipulators: [arm], cost_per_second: 0.01}\n")
    )
    strategy = {
        "both_costs": "    investment: 100\n",
        "negative_investment": "    investment: -100\n",
        "unknown_key": "    invest_ment: 100\n",
    }[kind]
    return (
        "version: 1\n"
        "task: {name: t}\n"
        "economics: {profit_per_product: 1}\n"
        "agents:\n"
        "  H: {type: human}\n"
        "  # the robot\n" + agent + "actions:\n"
        "  s: {kind: setup, time: 1}\n"
        "  f: {kind: troubleshooting, time: 1}\n"
        "  a: {time: 1}\n"
        "task_plans:\n"
        "  P: {agent: R, sequence: [a], factors: [S]}\n"
        "strategies:\n"
        "  S:\n" + strategy
    )


@pytest.mark.parametrize("kind", sorted(SPEC_ERRORS))
def test_money_spec_errors_are_located(kind: str, tmp_path: Path) -> None:
    _, code, (line, column) = SPEC_ERRORS[kind]
    path = tmp_path / f"{kind}.yaml"
    path.write_text(_bad_spec(kind))
    outcome = validate_files([path])
    found = [(d.code, d.line, d.column) for d in outcome.diagnostics]
    assert (code, line, column) in found, outcome.diagnostics
    assert all(d.hint and d.message for d in outcome.diagnostics)
    result = run_cli("validate", str(path))
    assert result.returncode == 1
    assert f"{path}:{line}:{column}:" in result.stdout


def test_whatif_cli_strategy_action_and_refusals() -> None:
    kitting = str(SPECS / "kitting.yaml")
    text = run_cli("whatif", kitting, "--strategy", "CAM2")
    assert text.returncode == 0, text.stderr
    assert "break-even investment" in text.stdout and "NPV is linear" in text.stdout
    as_json = json.loads(run_cli("whatif", kitting, "--strategy", "CAM2", "-f", "json").stdout)
    assert as_json["npv_change"] == pytest.approx(as_json["on"]["npv"] - as_json["off"]["npv"])
    assert as_json["breakeven_investment"] == pytest.approx(8000 + as_json["npv_change"])
    action = json.loads(
        run_cli("whatif", kitting, "--action", "Inspect", "--time", "3", "-f", "json").stdout
    )
    assert action["changed"] == {"action": "Inspect", "field": "time", "before": 4.0, "after": 3.0}
    assert action["after"]["apr"] > action["before"]["apr"]
    both = json.loads(
        run_cli(
            "whatif",
            kitting,
            "--strategy",
            "CAM2",
            "--action",
            "R1_Check_A",
            "--success",
            "0.9",
            "-f",
            "json",
        ).stdout
    )
    assert both["changed"]["after"] == 0.9 and both["npv_change"] > as_json["npv_change"]
    for args in (
        [],
        ["--action", "Inspect"],
        ["--action", "Inspect", "--time", "3", "--success", "0.9"],
        ["--strategy", "NOPE"],
        ["--strategy", "CAM2", "--where", "CAM2=on"],
        ["--strategy", "CAM2", "--plot", "x.png"],
        ["--subplan", "SP1", "--success", "1", "--strategy", "CAM2"],
        ["--time", "3"],
    ):
        refused = run_cli("whatif", kitting, *args)
        assert refused.returncode == 2, args
        assert "Traceback" not in refused.stderr and "error" in refused.stderr, args


def test_kitting_is_bundled_clean_and_the_camera_pays() -> None:
    outcome = validate_files([SPECS / "kitting.yaml"])
    assert outcome.diagnostics == [] and not outcome.unusable
    result = run_cli("evaluate", str(SPECS / "kitting.yaml"), "--rank-by", "npv", "-f", "json")
    document = json.loads(result.stdout)
    first, second = document["ranking"]
    assert first["variant"] == {"CAM2": True} and first["npv"] > second["npv"]
    assert first["payback_periods"] < second["payback_periods"]
    with_camera = next(r for r in document["results"] if r["variant"]["CAM2"])
    assert with_camera["economics"]["strategy_investment"] == 8000
    assert with_camera["economics"]["strategy_cost_per_second"] == pytest.approx(40 / 576000)
    assert document["units"]["money"] == "EUR"


def test_an_investment_the_first_period_repays_is_said_so_not_zero_periods() -> None:
    """The first period's cash flow counts at t = 0, so a small investment pays back in
    0 periods: the text says what that means instead of "in 0 periods"."""
    from collabassess.report.money import strategy_whatif_text

    quick = strategy_whatif(from_dict(_example(paying=True, investment=1.0)), "P", "S")
    assert quick.payback_periods == 0
    assert "repaid (discounted) by the cash flow of the first period" in (
        strategy_whatif_text(quick)
    )
    slow = strategy_whatif(from_dict(_example(paying=True)), "P", "S")
    assert slow.payback_periods is not None and slow.payback_periods > 0
    assert f"repaid (discounted) in {slow.payback_periods:.4g} periods" in (
        strategy_whatif_text(slow)
    )
    # An investment the whole horizon does not repay: "never", not "in never periods".
    costly = strategy_whatif(from_dict(_example(paying=True, investment=1e12)), "P", "S")
    assert costly.payback_periods is not None and math.isnan(costly.payback_periods)
    said = strategy_whatif_text(costly)
    assert "repaid (discounted) never, within the horizon" in said and "never periods" not in said


def test_a_person_a_robot_action_is_bonded_to_is_paid_and_an_idle_one_is_not() -> None:
    """C_r and the investment sum the plan's robot and every person its actions are
    bonded to (docs/model.md): 0.002 + 36 / 3600 EUR/s and 1,000 + 50 EUR; the third
    agent, in no action of the plan, costs the plan nothing."""
    from collabassess.engine.evaluate import plan_economic_inputs
    from collabassess.plan.variants import resolve_plan

    data = copy.deepcopy(EXAMPLE)
    data["agents"] = {
        "R": {
            "type": "robot",
            "manipulators": ["arm"],
            "cost_per_second": 0.002,
            "investment": 1000,
        },
        "H": {"type": "human", "cost_per_hour": 36, "investment": 50},
        "U": {"type": "human", "cost_per_second": 5.0, "investment": 1e6},
    }
    plan = data["task_plans"]["P"]
    plan["agent"] = "R"
    data["actions"][plan["sequence"][0]]["bonded_to"] = "H"
    spec = from_dict(data)
    inputs = plan_economic_inputs(spec, resolve_plan(spec.model, "P"))
    assert inputs is not None
    assert inputs.system_cost_per_second == pytest.approx(0.002 + 0.01, rel=1e-15)
    assert inputs.investment == 1050
