"""Inputs given as ranges: validation, and Monte Carlo over them (``evaluate --input-draws``)."""

from __future__ import annotations

import copy
import json
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats

from collabassess.analysis.money import action_whatif
from collabassess.api import evaluate, from_dict, from_model, input_draws, load
from collabassess.engine.inputs import (
    RangedInput,
    draw_inputs,
    input_uncertainty,
    ranged_inputs,
)
from collabassess.exception import AnalysisError, SpecInvalid
from collabassess.taskspec.models import InputRange, SpecModel, spec_mapping
from tests.conftest import SPECS, run_cli


def _spec_data(success: Any = 0.9, time: Any = 3.0, other_time: Any = 2.0) -> dict[str, Any]:
    """Two task plans: P runs a detection action (success, time) then c, Q a plain one."""
    return {
        "version": 1,
        "task": {"name": "t"},
        "agents": {"R": {"type": "robot"}},
        "actions": {
            "s": {"kind": "setup", "time": 1.0},
            "f": {"kind": "troubleshooting", "time": 4.0},
            "a": {"time": time, "success": success, "detection": True},
            "b": {"time": other_time},
            "c": {"time": 0.5},
        },
        "task_plans": {
            "P": {"agent": "R", "sequence": ["a", "c"], "setup": "s", "troubleshooting": "f"},
            "Q": {"agent": "R", "sequence": ["b"], "setup": "s", "troubleshooting": "f"},
        },
    }


def _apr(data: dict[str, Any], plan: str) -> float:
    """The APR of a plan of a plain (range-free) spec, by the ordinary evaluation."""
    return float(evaluate(from_dict(data), [plan]).plans[0].apr[0])


def test_a_range_reads_as_its_value_for_every_existing_command() -> None:
    ranged = load(SPECS / "kitting-ranges.yaml")
    plain = load(SPECS / "kitting.yaml")
    assert isinstance(ranged.model.actions["Inspect"].time, float)
    assert ranged.model.actions["Inspect"].time == plain.model.actions["Inspect"].time
    for a, b in zip(evaluate(ranged).plans, evaluate(plain).plans, strict=True):
        np.testing.assert_array_equal(a.apr, b.apr)
        for key, values in b.economics.items():
            np.testing.assert_array_equal(a.economics[key], values)
    assert len(ranged_inputs(ranged.model)) == 11
    assert ranged_inputs(plain.model) == []


def test_cli_outputs_of_a_ranged_spec_equal_the_plain_ones() -> None:
    runs = [
        run_cli("evaluate", str(SPECS / n), "-f", "json")
        for n in ("kitting.yaml", "kitting-ranges.yaml")
    ]
    assert [r.returncode for r in runs] == [0, 0]
    plain, ranged = (json.loads(r.stdout) for r in runs)
    assert plain["results"] == ranged["results"]
    assert "--input-draws" in runs[1].stderr and "--input-draws" not in runs[0].stderr


def test_apr_quantiles_are_the_apr_at_the_inputs_triangular_quantiles() -> None:
    # APR rises with the one ranged success rate, so APR's q-quantile is the APR
    # at the input's q-quantile: scipy's triangular ppf is the oracle.
    low, mode, high = 0.8, 0.9, 0.95
    data = _spec_data(success={"value": mode, "low": low, "high": high})
    draws = 2000
    u = input_uncertainty(from_dict(data), draws, rng=np.random.default_rng(2026), task_plans=["P"])
    apr = u.samples["P"]
    shape = stats.triang(c=(mode - low) / (high - low), loc=low, scale=high - low)
    for q in (0.025, 0.25, 0.5, 0.75, 0.975):
        at_q = _apr(_spec_data(success=float(shape.ppf(q))), "P")
        # The share of draws below APR(r_q) is q up to binomial error.
        assert abs(np.mean(apr <= at_q) - q) < 4 * np.sqrt(q * (1 - q) / draws)
    spread = u.variants[0]
    q_low, q_high = (_apr(_spec_data(success=float(shape.ppf(q))), "P") for q in (0.025, 0.975))
    assert spread.apr_interval == pytest.approx((q_low, q_high), rel=5e-3)
    assert spread.apr_median == pytest.approx(
        _apr(_spec_data(success=float(shape.ppf(0.5))), "P"), rel=5e-3
    )
    assert spread.apr_nominal == _apr(_spec_data(success=mode), "P")
    # docs/model.md's worked example: APR = r / (8 - 4.5 r), and the figures it quotes.
    for r in (0.8, mode, high):
        assert _apr(_spec_data(success=r), "P") == pytest.approx(r / (8 - 4.5 * r), rel=1e-12)
    per_hour = [round(3600 * x, 2) for x in (q_low, spread.apr_median, q_high)]
    assert per_hour[0] == 683.93 and per_hour[2] == 890.16
    drawn = [round(3600 * x, 2) for x in (spread.apr_median, *spread.apr_interval)]
    assert drawn == [797.59, 684.80, 890.78]


@settings(max_examples=15, deadline=None)
@given(
    success=st.floats(0.3, 1.0),
    time=st.floats(0.1, 50.0),
    distribution=st.sampled_from(["triangular", "uniform", "beta-pert"]),
)
def test_a_degenerate_range_draws_the_nominal_apr_exactly(
    success: float, time: float, distribution: str
) -> None:
    point = {"low": success, "value": success, "high": success, "distribution": distribution}
    data = _spec_data(success=point, time={"value": time, "low": time, "high": time})
    u = input_uncertainty(from_dict(data), 5, rng=np.random.default_rng(0))
    for plan in ("P", "Q"):
        nominal = _apr(_spec_data(success=success, time=time), plan)
        assert (u.samples[plan] == nominal).all()


def _two_ranged_times() -> tuple[Any, int, Any, Any]:
    """P and Q with a ranged time each: the spec, 60 draws, their result and the drawn values
    (drawn again from the same seed, for a direct count)."""
    spec = from_dict(
        _spec_data(
            time={"value": 2.0, "low": 1.5, "high": 3.0},
            other_time={"value": 3.4, "low": 2.6, "high": 4.2, "distribution": "uniform"},
        )
    )
    draws = 60
    u = input_uncertainty(spec, draws, rng=np.random.default_rng(3))
    values = draw_inputs(ranged_inputs(spec.model), draws, np.random.default_rng(3))
    return spec, draws, u, values


def test_probability_best_and_better_match_a_direct_count() -> None:
    _, draws, u, values = _two_ranged_times()
    wins = 0
    for a_time, b_time in values:
        plain = _spec_data(time=float(a_time), other_time=float(b_time))
        wins += _apr(plain, "P") > _apr(plain, "Q")
    p = {v.label: v.probability_best for v in u.variants}
    assert p["P"] == pytest.approx(wins / draws)
    assert p["Q"] == pytest.approx(1 - wins / draws)
    assert 0 < wins < draws  # the ranges overlap: a real comparison
    assert u.better is not None
    assert u.better.probability == pytest.approx(
        p[u.better.a]
    )  # two variants: P(A > B) = P(A best)
    assert {u.better.a, u.better.b} == {"P", "Q"}
    difference = u.samples[u.better.a] - u.samples[u.better.b]
    assert u.better.difference_median == np.median(difference)
    assert np.mean(difference <= u.better.difference_interval[0]) == pytest.approx(
        0.025, abs=1 / draws
    )


def test_the_verdict_of_input_draws_says_how_sure_by_a_direct_count() -> None:
    """The verdict over input draws: the nominal ranking, with each contender's P(best)
    equal to a direct count of the draws its plain spec wins, and its APR interval."""
    from collabassess.engine.verdict import decide
    from collabassess.report.verdict import how_sure

    spec, draws, u, values = _two_ranged_times()
    apr_p = [_apr(_spec_data(time=float(a), other_time=float(b)), "P") for a, b in values]
    apr_q = [_apr(_spec_data(time=float(a), other_time=float(b)), "Q") for a, b in values]
    wins = {"P": np.mean(np.greater(apr_p, apr_q)), "Q": np.mean(np.greater(apr_q, apr_p))}
    verdict = decide(u.evaluation)
    assert verdict.certainty == "input-draws" and verdict.level == 0.95
    assert verdict.separated is None and verdict.ranged_inputs == 2
    nominal = decide(evaluate(spec))
    assert verdict.best.label == nominal.best.label and nominal.certainty == "exact"
    assert verdict.runner_up is not None
    for contender in (verdict.best, verdict.runner_up):
        drawn = {"P": apr_p, "Q": apr_q}[contender.task_plan]
        assert contender.p_best == pytest.approx(wins[contender.task_plan])
        assert contender.apr_interval is not None
        low, high = contender.apr_interval
        assert low <= float(np.median(drawn)) <= high
        assert np.mean(np.less(drawn, low)) == pytest.approx(0.025, abs=1.5 / draws)
    assert "over joint draws of the 2 input(s) given as ranges" in how_sure(verdict)


def test_a_ranged_strategy_effect_is_drawn_into_the_variant_with_it_on() -> None:
    def data(scale: Any) -> dict[str, Any]:
        spec = _spec_data()
        spec["task_plans"]["P"]["factors"] = ["S"]
        spec["strategies"] = {"S": {"effects": [{"change": "a", "failure_scale": scale}]}}
        return spec

    spec = from_dict(data({"value": 0.5, "low": 0.2, "high": 0.9, "distribution": "beta-pert"}))
    [ranged] = ranged_inputs(spec.model)
    assert ranged.name == "strategies.S.effects[0].failure_scale"
    u = input_uncertainty(spec, 8, rng=np.random.default_rng(5), task_plans=["P"])
    scales = draw_inputs([ranged], 8, np.random.default_rng(5))[:, 0]
    on = [
        float(evaluate(from_dict(data(float(x))), ["P"], {"S": True}).plans[0].apr[0])
        for x in scales
    ]
    np.testing.assert_allclose(u.samples["P[S]"], on, rtol=1e-15)
    assert (u.samples["P[none]"] == _apr(_spec_data(), "P")).all()
    assert u.variants[0].probability_best == 1.0  # fewer failures: S on is always better


@pytest.mark.parametrize(
    ("where", "twin", "given"),
    [
        (("actions", "a"), "time_range", {"value": 9.0, "low": 8.0, "high": 10.0}),
        (("actions", "a"), "success_range", {"value": 0.8, "low": 0.7, "high": 0.9}),
        (("agents", "R"), "investment_range", {"value": 10.0, "low": 5.0, "high": 20.0}),
    ],
)
def test_a_range_twin_written_by_hand_is_an_unknown_key(
    where: tuple[str, str], twin: str, given: dict[str, float]
) -> None:
    """``time: 3, time_range: {...}`` would be evaluated at 3 but drawn from 8-10: refused."""
    data = _spec_data()
    data[where[0]][where[1]][twin] = given
    with pytest.raises(SpecInvalid) as caught:
        from_dict(data)
    [finding] = caught.value.diagnostics
    assert (finding.code, ".".join(finding.path)) == ("unknown-key", ".".join((*where, twin)))
    field = twin.removesuffix("_range")
    assert f"give the range as the value of {field!r}" in finding.hint


def test_allowed_keys_name_no_range_twin() -> None:
    data = _spec_data()
    data["actions"]["a"]["tme"] = 1.0
    with pytest.raises(SpecInvalid) as caught:
        from_dict(data)
    [finding] = caught.value.diagnostics
    assert finding.code == "unknown-key" and "did you mean 'time'?" in finding.hint
    assert "_range" not in finding.hint and "success" in finding.hint


def test_a_range_twin_in_a_file_is_located_and_the_commands_refuse_it(tmp_path: Any) -> None:
    text = (SPECS / "kitting.yaml").read_text()
    bad = text.replace(
        "Inspect:    {time: 4.0,",
        "Inspect:    {time: 4.0, time_range: {value: 9, low: 8, high: 10},",
    )
    assert bad != text
    path = tmp_path / "twin.yaml"
    path.write_text(bad)
    line = next(i for i, t in enumerate(bad.splitlines(), 1) if "time_range" in t)
    column = bad.splitlines()[line - 1].index("time_range") + 1
    checked = run_cli("validate", str(path))
    drawn = run_cli("evaluate", str(path), "--input-draws", "10")
    assert (checked.returncode, drawn.returncode) == (1, 2)
    for said in (checked.stdout, drawn.stderr):  # validate reports its findings on stdout
        assert f"twin.yaml:{line}:{column}: actions.Inspect.time_range" in said
        assert "unknown key 'time_range'" in said and "time: {value:" in said
        assert "Traceback" not in said


@settings(max_examples=25, deadline=None)
@given(
    low=st.floats(0.5, 2.0),
    width=st.floats(0.0, 3.0),
    success=st.floats(0.5, 0.99),
    scale=st.floats(0.1, 0.9),
)
def test_spec_mapping_validates_back_to_the_same_model(
    low: float, width: float, success: float, scale: float
) -> None:
    """Ranges fold back into their fields, so the mapping validates to the same model and
    evaluates to the same APR; every bundled spec does the same."""
    data = _spec_data(
        success={"value": success, "low": success * 0.9, "high": min(1.0, success * 1.05)},
        time={"value": low + width / 2, "low": low, "high": low + width},
    )
    data["task_plans"]["P"]["factors"] = ["S"]
    data["strategies"] = {
        "S": {
            "effects": [{"change": "a", "failure_scale": {"value": scale, "low": 0.0, "high": 1.0}}]
        }
    }
    model = from_dict(data).model
    again = SpecModel.model_validate(spec_mapping(model))
    assert again == model
    for a, b in zip(
        evaluate(from_model(model)).plans, evaluate(from_dict(data)).plans, strict=True
    ):
        np.testing.assert_array_equal(a.apr, b.apr)
    assert len(ranged_inputs(again)) == 3


@pytest.mark.parametrize("name", sorted(p.name for p in SPECS.glob("*.yaml")))
def test_every_bundled_spec_survives_spec_mapping(name: str) -> None:
    """Through from_model's whole check too: a default written out would count as given
    (kitting's OP gives cost_per_hour; a cost_per_second: 0.0 beside it is refused)."""
    model = load(SPECS / name).model
    assert SpecModel.model_validate(spec_mapping(model)) == model
    assert from_model(model).model == model


def test_a_ranged_value_edited_after_validation_is_kept() -> None:
    """model_copy(update=...) edits the plain value: the range follows it within its
    bounds and is dropped outside them, never the edit."""
    ranged = from_dict(_spec_data(time={"value": 3.0, "low": 2.0, "high": 4.0})).model
    old = ranged.actions["a"]
    for edited, bounds in ((3.5, (2.0, 4.0)), (5.0, None)):
        new = old.model_copy(update={"time": edited})
        model = ranged.model_copy(update={"actions": {**ranged.actions, "a": new}})
        again = from_model(model).model.actions["a"]
        assert again.time == edited
        got = None if again.time_range is None else (again.time_range.low, again.time_range.high)
        assert got == bounds


def test_an_action_what_if_on_a_ranged_spec_equals_the_plain_specs() -> None:
    """kitting-ranges is kitting with ranges: re-validating its changed action keeps working."""
    ranged, plain = (load(SPECS / n) for n in ("kitting-ranges.yaml", "kitting.yaml"))
    for spec_a, spec_b in ((ranged, plain),):
        a = action_whatif(spec_a, "kitting", "Inspect", time=3.0)
        b = action_whatif(spec_b, "kitting", "Inspect", time=3.0)
        assert (a.before.apr, a.after.apr, a.after.npv) == (b.before.apr, b.after.apr, b.after.npv)
        assert a.after.apr != a.before.apr


def test_sampled_distributions_have_their_shape() -> None:
    rng = np.random.default_rng(11)
    ranges = [
        InputRange(value=2.0, low=1.0, high=5.0),
        InputRange(value=2.0, low=1.0, high=5.0, distribution="uniform"),
        InputRange(value=2.0, low=1.0, high=5.0, distribution="beta-pert"),
    ]
    x = draw_inputs([RangedInput(("x", str(i)), r) for i, r in enumerate(ranges)], 4000, rng)
    assert stats.kstest(x[:, 0], stats.triang(c=0.25, loc=1, scale=4).cdf).pvalue > 1e-3
    assert stats.kstest(x[:, 1], stats.uniform(loc=1, scale=4).cdf).pvalue > 1e-3
    # beta-PERT: Beta(1 + 4 (m - a)/(b - a), 1 + 4 (b - m)/(b - a)) on [a, b].
    assert stats.kstest(x[:, 2], stats.beta(2, 4, loc=1, scale=4).cdf).pvalue > 1e-3


@pytest.mark.parametrize(
    ("success", "found"),
    [
        ({"value": 0.95, "low": 0.96, "high": 0.97}, [("bad-range", "actions.a.success")]),
        ({"value": 0.95, "low": 0.9, "high": 1.2}, [("out-of-range", "actions.a.success.high")]),
        (
            {"value": 0.95, "lo": 0.9, "high": 0.97},
            [("missing-key", "actions.a.success"), ("unknown-key", "actions.a.success.lo")],
        ),
        ({"low": 0.9, "high": 0.97}, [("missing-key", "actions.a.success")]),
        ({"value": 0.9, "low": 0.0, "high": 0.97}, []),
    ],
)
def test_bad_ranges_are_located(success: dict[str, float], found: list[tuple[str, str]]) -> None:
    if not found:  # a success range may reach 0 (a time range may not)
        assert from_dict(_spec_data(success=success)).model.actions["a"].success == 0.9
        return
    with pytest.raises(SpecInvalid) as caught:
        from_dict(_spec_data(success=success))
    assert [(d.code, ".".join(map(str, d.path))) for d in caught.value.diagnostics] == found


def test_a_bad_range_in_a_file_is_a_located_error_exit_2(tmp_path: Any) -> None:
    text = (SPECS / "kitting-ranges.yaml").read_text()
    bad = text.replace(
        "time: {value: 4.0, low: 3.2, high: 5.5}", "time: {value: 4.0, low: 0, high: 5.5}"
    )
    assert bad != text
    path = tmp_path / "bad.yaml"
    path.write_text(bad)
    line = next(i for i, t in enumerate(bad.splitlines(), 1) if "low: 0," in t)
    result = run_cli("evaluate", str(path), "--input-draws", "10")
    assert result.returncode == 2
    assert f"bad.yaml:{line}:" in result.stderr and "actions.Inspect.time.low" in result.stderr
    assert "a ranged time is > 0" in result.stderr  # the fix
    assert "Traceback" not in result.stderr


def test_input_draws_on_the_cli(tmp_path: Any) -> None:
    spec = str(SPECS / "kitting-ranges.yaml")
    text = run_cli("evaluate", spec, "--input-draws", "40", "--ci-level", "0.9")
    assert text.returncode == 0, text.stderr
    assert "How sure: 40 joint draws of 11 ranged inputs" in text.stdout
    # The draws add to the output and say how sure in the verdict; the rest is the plain run's.
    plain = run_cli("evaluate", spec)
    before, _, _ = plain.stdout.partition("Verdict:")
    assert text.stdout.startswith(before) and len(text.stdout) > len(plain.stdout)
    assert "how sure   over joint draws of the 11 input(s) given as ranges" in text.stdout
    as_json = run_cli("evaluate", spec, "--input-draws", "40", "-f", "json")
    whole = json.loads(as_json.stdout)
    doc = whole.pop("input_uncertainty")
    nominal = json.loads(run_cli("evaluate", spec, "-f", "json").stdout)
    drawn_verdict, nominal_verdict = whole.pop("verdict"), nominal.pop("verdict")
    assert nominal.pop("input_uncertainty") is None and whole == nominal
    assert (drawn_verdict["certainty"], nominal_verdict["certainty"]) == ("input-draws", "exact")
    assert drawn_verdict["best"]["label"] == nominal_verdict["best"]["label"]
    u = input_draws(spec, 40, seed=2026)
    assert [v["probability_best"] for v in doc["variants"]] == [
        v.probability_best for v in u.variants
    ]
    assert doc["variants"][0]["apr_low"] == u.variants[0].apr_interval[0]
    markdown = run_cli("evaluate", spec, "--input-draws", "40", "-f", "markdown").stdout
    assert "\n## How sure: 40 joint draws" in markdown and "\n- kitting[CAM2]: APR" in markdown
    as_csv = run_cli("evaluate", spec, "--input-draws", "40", "-f", "csv")
    header, *rows = as_csv.stdout.splitlines()
    assert header.endswith(
        ",input_apr_median,input_apr_low,input_apr_high,input_npv_median,"
        "input_npv_low,input_npv_high,input_p_best,input_parts_median,input_parts_low,"
        "input_parts_high"
    )
    assert len(rows) == 2
    refused = run_cli("evaluate", spec, "--input-draws", "40", "--semantics", "concurrent")
    assert refused.returncode == 2 and "thesis semantics" in refused.stderr
    none = run_cli("evaluate", str(SPECS / "kitting.yaml"), "--input-draws", "40")
    assert none.returncode == 2 and "ranges" in none.stderr


@pytest.mark.slow
def test_the_bundled_example_gives_the_documented_figures() -> None:
    u = input_draws(SPECS / "kitting-ranges.yaml", 2000, seed=2026)
    shown = {
        v.label: [round(3600 * x, 2) for x in (v.apr_median, *v.apr_interval)]
        + [round(x) for x in (v.npv_median or 0, *(v.npv_interval or ()))]
        for v in u.variants
    }
    assert shown == {
        "kitting[CAM2]": [237.51, 220.05, 253.94, 784534, 662565, 922223],
        "kitting[none]": [219.37, 202.67, 236.36, 694211, 579296, 825127],
    }
    assert u.better is not None
    assert (u.better.a, u.better.b, u.better.probability) == (
        "kitting[CAM2]",
        "kitting[none]",
        1.0,
    )
    gain = [round(3600 * x, 2) for x in (u.better.difference_median, *u.better.difference_interval)]
    assert gain == [17.81, 12.92, 23.0]  # CAM2 adds 17.81 products/h [12.92, 23.0]


def test_input_uncertainty_refuses_what_it_cannot_do() -> None:
    spec = from_dict(_spec_data())
    with pytest.raises(AnalysisError, match="ranges"):
        input_uncertainty(spec, 10, rng=np.random.default_rng(0))
    ranged = from_dict(_spec_data(success={"value": 0.9, "low": 0.8, "high": 0.95}))
    with pytest.raises(AnalysisError, match="at least 1"):
        input_uncertainty(ranged, 0, rng=np.random.default_rng(0))
    data = copy.deepcopy(_spec_data(success={"value": 0.9, "low": 0.8, "high": 0.95}))
    with pytest.raises(AnalysisError, match="economics"):
        input_uncertainty(from_dict(data), 10, rng=np.random.default_rng(0), rank_by="npv")


def test_a_range_twin_in_a_change_effect_is_located_at_its_own_key() -> None:
    """Not at the effect's tag: strategies.S.effects[0].success_range."""
    data = _spec_data()
    data["task_plans"]["P"]["factors"] = ["S"]
    effect = {"change": "a", "success": 0.95, "success_range": {"value": 0.95, "low": 0.9,
                                                                "high": 0.99}}  # fmt: skip
    data["strategies"] = {"S": {"effects": [effect]}}
    with pytest.raises(SpecInvalid) as caught:
        from_dict(data)
    [finding] = caught.value.diagnostics
    assert finding.path == ("strategies", "S", "effects", 0, "success_range")
    assert finding.code == "unknown-key" and "with L <= V <= H" in finding.hint


def test_a_range_model_built_in_python_reads_as_the_mapping() -> None:
    from collabassess.taskspec.models import Action, TimeRange

    built = Action(time=TimeRange(value=2.0, low=1.5, high=3.0))
    written = Action.model_validate({"time": {"value": 2.0, "low": 1.5, "high": 3.0}})
    assert built == written and built.time == 2.0
