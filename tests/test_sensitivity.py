"""Sensitivities of APR and NPV: every derivative against central finite differences.

The oracles are independent of the code under test: the closed form
(:func:`apr_closed_form`), the concurrent chain built and solved again at a
moved parameter, and the evaluation path (sub-plan information, closed form,
cash flow) run on moved action information.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from collabassess.api import from_dict
from collabassess.economics.cashflow import (
    cash_flow_per_second,
    failure_flow_cost,
    present_value,
)
from collabassess.engine.check import load_spec
from collabassess.engine.concurrent import EvaluationOptions
from collabassess.engine.evaluate import evaluate_spec
from collabassess.engine.methods import answer_variant
from collabassess.engine.rework import subplan_rework
from collabassess.engine.sensitivity import (
    critical_share,
    evaluation_sensitivities,
    levers,
    variant_sensitivity,
)
from collabassess.markov.chain import (
    ChainParameters,
    apr_closed_form,
    stationary_closed_form_batch,
)
from collabassess.markov.concurrent import build_chain, network_from_lists, solve_chain
from collabassess.markov.sensitivity import (
    ChainParameter,
    apr_gradient,
    closed_form_derivatives,
    concurrent_derivatives,
)
from collabassess.plan.reduce import Segment, segment_information
from tests.conftest import FIXTURES, SPECS

RTOL = 1e-6


def _close(derivative: float, finite: float, scale: float) -> bool:
    """Agreement to RTOL relative, or to RTOL of the derivative's natural scale near 0."""
    return abs(derivative - finite) <= RTOL * max(abs(finite), scale)


def _central(f, x: float, step: float) -> float:
    return (f(x + step) - f(x - step)) / (2 * step)


def _difference(f, x: float, step: float, upper: float = np.inf):
    """Central difference of f (number or array); one-sided, second order, at an upper bound."""
    if x + step > upper:
        return (
            1.5 * np.asarray(f(x)) - 2 * np.asarray(f(x - step)) + 0.5 * np.asarray(f(x - 2 * step))
        ) / step
    return (np.asarray(f(x + step)) - np.asarray(f(x - step))) / (2 * step)


# --- the closed form -----------------------------------------------------------------------

chains = st.integers(1, 6).flatmap(
    lambda m: st.tuples(
        st.lists(st.floats(0.1, 20.0), min_size=m, max_size=m),
        st.lists(st.floats(0.05, 1.0), min_size=m, max_size=m),
        st.floats(0.1, 10.0),
        st.floats(0.1, 50.0),
    )
)


def _flows(tau, r, t0, t_r):
    pi = stationary_closed_form_batch(tau[None], r[None], t0, t_r)[0]
    return pi[1:-1] * (1 - r) / tau


@settings(max_examples=60, deadline=None)
@given(chains)
def test_closed_form_derivatives_agree_with_central_differences(chain) -> None:
    tau, r, t0, t_r = (np.asarray(v, dtype=float) for v in chain)
    m = len(tau)
    params = ChainParameters.of(tau, r, float(t0), float(t_r))
    eye = np.eye(2 * m + 2)
    out = closed_form_derivatives(params, eye[:, :m], eye[:, m : 2 * m], eye[:, -2], eye[:, -1])
    point = np.concatenate([tau, r, [t0, t_r]])

    def at(x):
        return x[:m], x[m : 2 * m], float(x[-2]), float(x[-1])

    for p in range(2 * m + 2):
        step = 1e-6 * max(abs(point[p]), 1e-3)

        def moved(v, p=p):
            x = point.copy()
            x[p] = v
            return x

        fd_apr = _central(lambda v: float(apr_closed_form(*at(moved(v)))), point[p], step)
        assert _close(out.d_apr[p], fd_apr, out.apr / max(point[p], 1e-3)), p
        fd_flows = (_flows(*at(moved(point[p] + step))) - _flows(*at(moved(point[p] - step)))) / (
            2 * step
        )
        scale = max(out.failure_flows.max(), out.apr) / max(point[p], 1e-3)
        for j in range(m):
            assert _close(out.d_failure_flows[p, j], fd_flows[j], scale), (p, j)


@settings(max_examples=60, deadline=None)
@given(chains)
def test_the_closed_form_falls_with_every_time_and_rises_with_every_success(chain) -> None:
    tau, r, t0, t_r = chain
    g = apr_gradient(tau, r, t0, t_r)
    assert np.all(g.d_tau < 0) or g.apr == 0
    assert np.all(g.d_r >= -1e-15)
    assert g.d_setup <= 0 and g.d_troubleshooting <= 0


def test_the_worked_example_of_the_docs() -> None:
    # docs/model.md, "What to improve": tau = (4, 1) s, r = (0.8, 1), t0 = 1 s, tR = 10 s.
    g = apr_gradient([4.0, 1.0], [0.8, 1.0], 1.0, 10.0)
    assert g.apr == pytest.approx(0.8 / 7, rel=1e-14)
    assert g.d_tau == pytest.approx([-0.8 / 49, -0.64 / 49], rel=1e-14)
    assert g.d_r[0] == pytest.approx((1 + 10 * 0.8 / 7) / 7, rel=1e-14)
    assert g.d_setup == pytest.approx(-0.16 / 49, rel=1e-14)
    assert g.d_troubleshooting == pytest.approx(-0.16 / 49, rel=1e-14)


def test_critical_share_decides_ties_for_shortening() -> None:
    # a and b run in parallel, then c: tau = max(t_a, t_b) + t_c.
    segment = Segment(("a", "b", "c"), ((), (), (0, 1)), (2,), False)
    assert critical_share(segment, np.array([2.0, 1.0, 1.0])).tolist() == [1, 0, 1]
    tied = np.array([1.0, 1.0, 2.0])
    assert critical_share(segment, tied).tolist() == [0, 0, 1]
    for k, expected in enumerate([0.0, 0.0, 1.0]):
        shorter = tied.copy()
        shorter[k] -= 1e-3
        drop = (segment.time(tied[None])[0] - segment.time(shorter[None])[0]) / 1e-3
        assert drop == pytest.approx(expected, abs=1e-9)


# --- the concurrent chain (adjoint) --------------------------------------------------------


def _random_network(rng: np.random.Generator, cvs=(0.5, 0.6, 1.0, 1.5)):
    n = int(rng.integers(2, 4))
    preds = [tuple(int(p) for p in range(i) if rng.random() < 0.5) for i in range(n)]
    time = rng.uniform(0.3, 4.0, n)
    detection = rng.random(n) < 0.5
    detection[-1] = False
    success = np.where(detection, rng.uniform(0.5, 1.0, n), 1.0)
    success[detection & (rng.random(n) < 0.2)] = 1.0
    cv = rng.choice(cvs, n)
    return [f"A{i}" for i in range(n)], preds, time, success, detection, cv


def _solved(actions, preds, time, success, detection, cv, t0, t_r) -> np.ndarray:
    """[APR, failure flow of each check] of the chain built and solved at these values."""
    net = network_from_lists(actions, preds, time, success, detection, cv, t0, t_r)
    solution = solve_chain(build_chain(net, 50_000))
    return np.concatenate([[solution.apr], solution.failure_flows])


def _check_network(actions, preds, time, success, detection, cv, t0, t_r) -> None:
    n = len(actions)
    net = network_from_lists(actions, preds, time, success, detection, cv, t0, t_r)
    checks = [int(i) for i in np.flatnonzero(detection)]
    parameters = [ChainParameter("time", i) for i in range(n)]
    parameters += [ChainParameter("success", i) for i in checks]
    parameters += [ChainParameter("setup_time"), ChainParameter("troubleshooting_time")]
    out = concurrent_derivatives(net, parameters, 50_000)
    # The same parameters as one vector: times, the checks' success rates, t0, tR.
    point = np.concatenate([time, np.asarray(success)[checks], [t0, t_r]])

    def at(x: np.ndarray) -> np.ndarray:
        moved_success = np.array(success, dtype=float)
        moved_success[checks] = x[n : n + len(checks)]
        return _solved(actions, preds, x[:n], moved_success, detection, cv, x[-2], x[-1])

    for p, parameter in enumerate(parameters):
        is_rate = parameter.kind == "success"

        def along(v: float, p: int = p) -> np.ndarray:
            x = point.copy()
            x[p] = v
            return at(x)

        step = 1e-5 if is_rate else 1e-5 * point[p]
        fd = _difference(along, point[p], step, 1.0 if is_rate else np.inf)
        scale = out.apr / point[p]
        assert _close(out.d_apr[p], fd[0], scale), parameter
        for d in range(len(fd) - 1):
            assert _close(out.d_failure_flows[p, d], fd[d + 1], scale), (parameter, d)


@settings(max_examples=12, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_adjoint_derivatives_agree_with_central_differences(seed: int) -> None:
    rng = np.random.default_rng(seed)
    _check_network(
        *_random_network(rng), float(rng.uniform(0.2, 3.0)), float(rng.uniform(1.0, 20.0))
    )


def test_adjoint_on_a_multi_lane_plan_with_erlang_mixtures() -> None:
    # Two lanes meet at a joint check: cv 0.6 and 0.45 are mixtures of Erlang 2/3 and 4/5.
    actions = ["L1", "L2", "R1", "R2", "Join", "Out"]
    preds = [(), (0,), (), (2,), (1, 3), (4,)]
    time = [1.2, 0.7, 0.9, 1.5, 0.4, 0.6]
    success = [1.0, 0.93, 1.0, 0.88, 0.97, 1.0]
    detection = [False, True, False, True, True, False]
    cv = [0.6, 0.45, 0.6, 0.45, 1.0, 0.6]
    _check_network(actions, preds, time, success, detection, cv, 1.5, 8.0)


# --- levers of a spec's variants -----------------------------------------------------------


def _thesis_oracle(model, plan, row, action, kind, value):
    """APR and NPV of the variant with one action's information moved, by the evaluation path.

    The moved variant's checks are priced again (a sub-plan's cost per failure
    moves with its checks' rates where it holds several of different costs).
    """
    group, k = plan.group_of(row)
    times = {a: v[k : k + 1].copy() for a, v in group.action_times.items()}
    succ = {a: v[k : k + 1].copy() for a, v in group.action_success.items()}
    (times if kind == "time" else succ)[action][0] = value
    tau, r = segment_information(group.reduction, times, succ)
    t0, t_r = times[plan.resolved.setup], times[plan.resolved.troubleshooting]
    apr = apr_closed_form(tau, r, t0, t_r)
    inputs = plan.economic_inputs
    if inputs is None:
        return float(apr[0]), None
    pi = stationary_closed_form_batch(tau, r, t0, t_r)
    per_second, per_failure = (
        subplan_rework(model, group.reduction, succ, cost, 1)
        for cost in ("rework_cost_per_second", "rework_cost_per_failure")
    )
    cost = failure_flow_cost(pi, tau, r, per_failure)
    flow = cash_flow_per_second(apr, r, per_second, cost, inputs)
    return float(apr[0]), float(present_value(flow, inputs)[0])


@pytest.mark.parametrize(
    "path",
    [
        SPECS / "kitting.yaml",
        SPECS / "hrc-direct.yaml",
        SPECS / "rrc-internal.yaml",
        # Two checks of different costs in one sub-plan: its cost per failure moves with r.
        FIXTURES / "specs" / "guided-cover.yaml",
    ],
    ids=lambda p: p.name,
)
def test_thesis_levers_agree_with_the_evaluation_moved(path: Path) -> None:
    spec = load_spec(path)
    evaluation = evaluate_spec(spec)
    for plan in evaluation.plans:
        for row in range(len(plan.variants)):
            found = variant_sensitivity(evaluation, plan, row)
            assert found.method == "closed-form" and found.levers
            for lever in found.levers:
                x = lever.value
                step = 1e-6 * x if lever.parameter == "time" else 1e-7
                high = _thesis_oracle(
                    spec.model, plan, row, lever.action, lever.parameter, x + step
                )
                low = _thesis_oracle(spec.model, plan, row, lever.action, lever.parameter, x - step)
                fd = (high[0] - low[0]) / (2 * step)
                assert _close(lever.d_apr, fd, found.apr / x), lever
                if lever.d_npv is not None:
                    fd_npv = (high[1] - low[1]) / (2 * step)
                    scale = abs(high[1]) / x
                    assert abs(lever.d_npv - fd_npv) <= 1e-5 * max(abs(fd_npv), scale), lever


def _concurrent_oracle(plan, row, found, lever, options) -> float:
    from collabassess.engine.sensitivity import _moved_network, _network  # the same network

    evaluation = found
    net = _network(evaluation, plan, row)
    key = (lever.action, lever.parameter)
    setup, trouble = plan.resolved.setup, plan.resolved.troubleshooting
    x = lever.value
    step = 1e-5 * x if lever.parameter == "time" else 1e-5
    if lever.parameter == "success" and x + step > 1:
        values = [x, x - step, x - 2 * step]
        aprs = [
            answer_variant(_moved_network(net, key, v, setup, trouble), options).apr for v in values
        ]
        return (1.5 * aprs[0] - 2 * aprs[1] + 0.5 * aprs[2]) / step
    high = answer_variant(_moved_network(net, key, x + step, setup, trouble), options).apr
    low = answer_variant(_moved_network(net, key, x - step, setup, trouble), options).apr
    return (high - low) / (2 * step)


def test_concurrent_levers_of_a_multi_lane_spec_agree_with_the_answer_moved() -> None:
    options = EvaluationOptions(semantics="concurrent", cv=0.5)
    evaluation = evaluate_spec(load_spec(SPECS / "hrc-direct.yaml"), options=options)
    plan = evaluation.plans[0]
    for row in range(len(plan.variants)):
        found = variant_sensitivity(evaluation, plan, row)
        assert found.method == "adjoint"
        for lever in found.levers:
            fd = _concurrent_oracle(plan, row, evaluation, lever, options)
            assert _close(lever.d_apr, fd, found.apr / lever.value), lever


def test_a_monte_carlo_answer_has_no_levers_and_says_why() -> None:
    options = EvaluationOptions(semantics="concurrent", method="monte-carlo", precision=0.05)
    evaluation = evaluate_spec(
        load_spec(SPECS / "hrc-direct.yaml"), options=options, unnamed_off=True
    )
    found = variant_sensitivity(evaluation, evaluation.plans[0], 0)
    assert found.method == "unavailable" and not found.levers
    assert "Monte Carlo" in found.detail
    assert levers(evaluation, evaluation.plans[0].plan_id) == []


def test_finite_differences_of_an_answer_by_parts() -> None:
    # Figure 3.4 at cv 0.2 (25 phases) is solved by parts; its levers come from central
    # differences of that exact answer, held here to differences of a ten times smaller step.
    options = EvaluationOptions(semantics="concurrent", cv=0.2)
    evaluation = evaluate_spec(
        load_spec(SPECS / "rrc-internal.yaml"), options=options, unnamed_off=True
    )
    plan = evaluation.plans[0]
    assert plan.concurrent is not None and plan.concurrent[0].solver == "segmented"
    found = variant_sensitivity(evaluation, plan, 0)
    assert found.method == "finite-differences"
    exact = dataclasses.replace(options, method="exact")
    for lever in found.levers[:3]:
        fd = _concurrent_oracle(plan, 0, evaluation, lever, exact)
        assert abs(lever.d_apr - fd) <= 1e-5 * max(abs(fd), found.apr / lever.value), lever


def test_finite_differences_agree_with_the_adjoint_where_both_apply() -> None:
    from collabassess.engine.sensitivity import (
        _adjoint,
        _finite_differences,
        _network,
        _network_parameters,
        _value_of,
    )

    options = EvaluationOptions(semantics="concurrent", cv=0.5)
    evaluation = evaluate_spec(
        load_spec(SPECS / "hrc-direct.yaml"), options=options, unnamed_off=True
    )
    plan = evaluation.plans[0]
    net = _network(evaluation, plan, 0)
    keys, _ = _network_parameters(net, plan.resolved.setup, plan.resolved.troubleshooting)
    adjoint = _adjoint(evaluation, plan, net, keys)
    differences = _finite_differences(evaluation, plan, net, keys)
    assert adjoint.d_flow is not None and differences.d_flow is not None
    setup, trouble = plan.resolved.setup, plan.resolved.troubleshooting
    scale = adjoint.apr / np.array([_value_of(net, key, setup, trouble) for key in keys])
    gap = np.abs(adjoint.d_apr - differences.d_apr)
    assert np.all(gap <= 1e-7 * np.maximum(np.abs(adjoint.d_apr), scale))
    flow_gap = np.abs(adjoint.d_flow - differences.d_flow)
    assert np.all(flow_gap <= 1e-7 * np.maximum(np.abs(adjoint.d_flow), scale))


def test_levers_are_ranked_best_first_and_a_perfect_check_gains_nothing() -> None:
    evaluation = evaluate_spec(load_spec(SPECS / "kitting.yaml"))
    for found in evaluation_sensitivities(evaluation):
        gains = [lever.gain for lever in found.levers]
        assert gains == sorted(gains, reverse=True)
        for lever in found.levers:
            if lever.parameter == "time":
                assert lever.d_apr < 0 or lever.d_apr == 0  # off the critical path: 0
                assert lever.gain == pytest.approx(-lever.elasticity)
            else:
                assert lever.d_apr > 0
                if lever.value == 1.0:
                    assert lever.gain == 0
        by_npv = variant_sensitivity(evaluation, evaluation.plans[0], 0, rank_by="npv")
        npv_gains = [lever.npv_gain for lever in by_npv.levers]
        assert npv_gains == sorted(npv_gains, reverse=True)  # type: ignore[type-var]


def test_the_top_lever_really_is_the_best_one_percent_improvement() -> None:
    # Improve each lever by 1 % in the evaluation path; the first lever must gain the most.
    spec = load_spec(SPECS / "kitting.yaml")
    evaluation = evaluate_spec(spec)
    plan = evaluation.plans[0]
    found = variant_sensitivity(evaluation, plan, 0)
    gains = []
    for lever in found.levers:
        better = lever.value * 0.99 if lever.parameter == "time" else 1 - 0.99 * (1 - lever.value)
        apr, _ = _thesis_oracle(spec.model, plan, 0, lever.action, lever.parameter, better)
        gains.append(apr / found.apr - 1)
    assert int(np.argmax(gains)) == 0
    assert 100 * gains[0] == pytest.approx(found.levers[0].gain, rel=0.02)


# --- the docs' worked example, the outputs -------------------------------------------------


def test_the_worked_example_by_action_and_its_npv() -> None:
    from collabassess.api import from_dict
    from tests.test_plan_forms import TAIL_AFTER_BARRIER

    data = dict(TAIL_AFTER_BARRIER)
    data["economics"] = {
        "profit_per_product": 2.0,
        "interest_rate": 0.0,
        "periods": 1,
        "seconds_per_period": 3600,
    }
    evaluation = evaluate_spec(from_dict(data))
    found = variant_sensitivity(evaluation, evaluation.plans[0], 0)
    by_key = {(lever.action, lever.parameter): lever for lever in found.levers}
    expected = {  # elasticities: -t / E on the critical path of SP1, -r1 t / E in SP2, E = 7 s
        ("b1", "time"): -3 / 7,
        ("b2", "time"): -1 / 7,
        ("a1", "time"): 0.0,
        ("b3", "time"): -0.8 / 7,
        ("setup", "time"): -0.2 / 7,
        ("fix", "time"): -2 / 7,
        ("b2", "success"): 15 / 7,
    }
    for key, elasticity in expected.items():
        assert by_key[key].elasticity == pytest.approx(elasticity, rel=1e-12, abs=1e-15), key
    assert by_key[("b2", "success")].gain == pytest.approx(0.2 * 15 / 49 * 7 / 0.8, rel=1e-12)
    assert [lever.action for lever in found.levers[:3]] == ["b2", "b1", "fix"]
    # NPV = T A F with A = N + 1 = 2 periods at i = 0: dNPV/dt_b1 = 3600 * 2 * 2 * (-0.8 / 49).
    assert by_key[("b1", "time")].d_npv == pytest.approx(-14400 * 0.8 / 49, rel=1e-12)


def test_evaluate_sensitivity_outputs(tmp_path) -> None:
    import json

    from tests.conftest import run_cli

    spec = str(SPECS / "hrc-direct.yaml")
    text = run_cli("evaluate", spec, "-q", "--sensitivity", "--plot", str(tmp_path))
    assert text.returncode == 0, text.stderr
    assert "Improvement levers of" in text.stdout and "APR gain %" in text.stdout
    assert list(tmp_path.glob("levers_*.png"))
    doc = json.loads(run_cli("evaluate", spec, "-q", "-f", "json", "--sensitivity").stdout)
    for result in doc["results"]:
        levers_found = result["sensitivity"]["levers"]
        assert result["sensitivity"]["method"] == "closed-form" and levers_found
        assert set(levers_found[0]) == {
            "action", "parameter", "value", "d_apr", "elasticity", "gain", "d_npv", "npv_gain",
        }  # fmt: skip
    evaluation = evaluate_spec(load_spec(SPECS / "hrc-direct.yaml"))
    top = levers(evaluation, evaluation.plans[0], 0)[0]
    assert doc["results"][0]["sensitivity"]["levers"][0]["d_apr"] == top.d_apr
    lines = run_cli("evaluate", spec, "-q", "-f", "csv", "--sensitivity").stdout.splitlines()
    header = lines[0].split(",")
    assert header[-6:] == [
        "top_lever", "top_lever_parameter", "top_lever_value", "top_lever_gain",
        "top_lever_d_apr", "top_lever_npv_gain",
    ]  # fmt: skip
    combined = run_cli("evaluate", spec, "-q", "-f", "json", "--sensitivity", "--shares")
    result = json.loads(combined.stdout)["results"][0]
    assert result["time_shares"] is not None and result["sensitivity"]["levers"]


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (["--plot", "x"], "--plot draws the levers: add --sensitivity"),
        (["--sensitivity", "-f", "parquet", "-o", "x.parquet"], "not written to Parquet"),
        (["--sensitivity", "--data", "runs.csv"], "it has no effect with --data"),
    ],
)
def test_evaluate_sensitivity_refusals(flags, message) -> None:
    from tests.conftest import run_cli

    result = run_cli("evaluate", str(SPECS / "hrc-direct.yaml"), "-q", *flags)
    assert result.returncode == 2 and message in result.stderr


def test_report_has_a_levers_section_file_and_plot(tmp_path) -> None:
    from tests.conftest import run_cli

    out = tmp_path / "report"
    result = run_cli("report", str(SPECS / "kitting.yaml"), "-o", str(out), "-q")
    assert result.returncode == 0, result.stderr
    markdown = (out / "report.md").read_text()
    assert "## What to improve (levers)" in markdown and "| 1 | Inspect | time |" in markdown
    rows = (out / "levers.csv").read_text().splitlines()
    assert rows[0].startswith("task_plan,variant,rank,action,parameter")
    assert rows[1].startswith("kitting,kitting[CAM2],1,Inspect,time,")
    assert (out / "plots" / "levers_kitting.png").exists()
    assert "`plots/levers_*.png` draws them" in markdown


def test_a_report_without_plots_does_not_point_to_lever_plots(tmp_path) -> None:
    from tests.conftest import run_cli

    out = tmp_path / "report"
    result = run_cli("report", str(SPECS / "kitting.yaml"), "-o", str(out), "-q", "--no-plots")
    assert result.returncode == 0, result.stderr
    markdown = (out / "report.md").read_text()
    assert "## What to improve (levers)" in markdown and "`levers.csv` lists all)" in markdown
    assert "png" not in markdown and not (out / "plots").exists()


# --- kinks: deterministic lanes that tie -----------------------------------------------------


def _tied_lanes(l_pick: float = 3.0) -> dict[str, Any]:
    """Two arms, deterministic times, checks at a coordination point; at l_pick = 3 the left
    arm reaches it (3 + 2 + 0.5 s) together with the right (2.2 + 1.5 + 1.1 + 0.7 s)."""
    plain = {"L_Move": 2.0, "L_Insert": 2.5, "R_Pick": 2.2, "R_Move": 1.5, "R_Hold": 1.1,
             "R_Screw": 3.0}  # fmt: skip
    actions: dict[str, Any] = {name: {"time": t, "time_sd": 0} for name, t in plain.items()}
    actions |= {
        "setup": {"kind": "setup", "time": 1.5, "time_sd": 0},
        "recover": {"kind": "troubleshooting", "time": 8.0, "time_sd": 0},
        "L_Pick": {"time": l_pick, "time_sd": 0},
        "L_Check": {"time": 0.5, "time_sd": 0, "success": 0.95, "detection": True},
        "R_Check": {"time": 0.7, "time_sd": 0, "success": 0.9, "detection": True},
    }
    return {
        "version": 1,
        "task": {"name": "tie"},
        "agents": {"Y": {"type": "robot", "manipulators": ["left", "right"]}},
        "actions": actions,
        "task_plans": {
            "DA": {
                "agent": "Y",
                "lanes": {
                    "left": ["L_Pick", "L_Move", "L_Check", "L_Insert"],
                    "right": ["R_Pick", "R_Move", "R_Hold", "R_Check", "R_Screw"],
                },
                "coordination": [["L_Check", "R_Check"], ["L_Insert", "R_Screw"]],
            }
        },
    }


CONCURRENT = EvaluationOptions(semantics="concurrent")


def _concurrent_apr(l_pick: float) -> float:
    """The APR by the whole pipeline from a spec written with that time (the oracle)."""
    evaluation = evaluate_spec(from_dict(_tied_lanes(l_pick)), options=CONCURRENT)
    answer = evaluation.plans[0].concurrent
    assert answer is not None and answer[0].method == "exact"
    return float(answer[0].apr)


def _lever_of(l_pick: float, action: str = "L_Pick") -> tuple[Any, str]:
    evaluation = evaluate_spec(from_dict(_tied_lanes(l_pick)), options=CONCURRENT)
    found = variant_sensitivity(evaluation, evaluation.plans[0], 0)
    assert found.method == "finite-differences"
    return next(
        x for x in found.levers if (x.action, x.parameter) == (action, "time")
    ), found.detail


def test_a_time_at_a_tie_of_deterministic_lanes_gets_the_slope_for_shortening() -> None:
    """At the tie, lengthening L_Pick delays the coordination point and shortening it
    hardly does: the lever is the slope below (an independent re-evaluation), not the
    average of the two sides, and its gain is what 1 % less time really gives."""
    x, h = 3.0, 3e-6
    base = _concurrent_apr(x)
    below = (base - _concurrent_apr(x - h)) / h
    above = (_concurrent_apr(x + h) - base) / h
    assert abs(above - below) > 0.5 * abs(above)  # a real kink
    lever, detail = _lever_of(x)
    assert lever.d_apr == pytest.approx(below, rel=1e-3)
    one_percent = 100 * (_concurrent_apr(0.99 * x) / base - 1)
    assert lever.gain == pytest.approx(one_percent, rel=1e-2)
    assert "one-sided, for shortening" in detail


@settings(max_examples=8, deadline=None)
@given(l_pick=st.sampled_from([3.0, 2.6, 3.4, 3.00015, 2.99985]) | st.floats(2.5, 3.5))
def test_time_levers_of_deterministic_lanes_are_the_slope_for_shortening(l_pick: float) -> None:
    """Off the tie the answer is smooth there and either side gives the slope; at it, the
    side below: in both cases the backward difference of an independent re-evaluation.
    3.00015 and 2.99985 lie closer to the tie than one step (3e-4): the step must not
    straddle it."""
    h = 1e-7 * l_pick
    below = (_concurrent_apr(l_pick) - _concurrent_apr(l_pick - h)) / h
    lever, _ = _lever_of(l_pick)
    scale = abs(_concurrent_apr(l_pick)) / l_pick
    assert abs(lever.d_apr - below) <= 2e-3 * max(abs(below), scale)


def test_a_lever_with_nothing_to_gain_reads_zero_not_minus_zero() -> None:
    evaluation = evaluate_spec(from_dict(_tied_lanes(2.6)), options=CONCURRENT)
    found = variant_sensitivity(evaluation, evaluation.plans[0], 0)
    idle = [x for x in found.levers if x.d_apr == 0]
    assert idle and all(math.copysign(1.0, x.gain) == 1.0 for x in idle)
