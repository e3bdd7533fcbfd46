"""The concurrent semantics against independent oracles: the thesis closed form on one lane,
GTH and sparse LU on Q, Storm's LRA, hand-computed maxima, and Monte Carlo."""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import collabassess
from collabassess.engine.check import load_spec
from collabassess.engine.concurrent import EvaluationOptions, concurrent_economics
from collabassess.engine.evaluate import evaluate_spec
from collabassess.exception import ChainError
from collabassess.markov.chain import apr_closed_form, stationary_closed_form
from collabassess.markov.concurrent import (
    StateSpaceTooLarge,
    build_chain,
    count_states,
    network_from_lists,
    renewal_apr,
    solve_chain,
    solve_chain_explicit,
)
from collabassess.markov.montecarlo import TimedNetwork, simulate_attempts
from tests.conftest import ROOT, SPECS, run_cli

CONCURRENT = EvaluationOptions(semantics="concurrent")

#: Thesis Figure 3.4 (specs/rrc-internal.yaml) as an action network.
FIG34 = ["A1", "A2", "A3", "A4", "A5", "A6", "A7", "A8", "A9", "A10"]
FIG34_PREDS = [(), (0,), (1,), (0,), (2, 3), (4,), (5,), (4,), (7,), (6, 8)]
FIG34_TIME = [1.0, 2.0, 1.5, 3.0, 0.8, 1.1, 1.3, 0.7, 1.4, 0.9]
FIG34_R = [1, 1, 0.97, 1, 0.95, 1, 1, 1, 1, 1]
FIG34_DET = [False, False, True, False, True, False, False, False, False, False]


def fig34(cv: float):
    return network_from_lists(
        FIG34, FIG34_PREDS, FIG34_TIME, FIG34_R, FIG34_DET, [cv] * 10, 1.0, 6.0
    )


def _random_lane(rng: np.random.Generator):
    """A random single lane whose last action is not a detection action."""
    n = int(rng.integers(1, 9))
    time = rng.uniform(0.2, 5.0, n)
    time[rng.random(n) < 0.15] = 0.0
    if not np.any(time > 0):
        time[0] = 1.0
    detection = rng.random(n) < 0.5
    detection[-1] = False
    success = np.where(detection, rng.choice([0.0, 0.3, 0.8, 0.95, 1.0], n), 1.0)
    cv = rng.choice([1.0, 0.5, 0.35, 2.0], n)
    return time, success, detection, cv


def test_single_lane_equals_the_thesis_chain_to_1e12() -> None:
    rng = np.random.default_rng(3)
    checked = 0
    for _ in range(300):
        time, success, detection, cv = _random_lane(rng)
        n = len(time)
        t0, t_r = rng.uniform(0.1, 3.0), rng.uniform(0.5, 20.0)
        net = network_from_lists(
            [f"A{i}" for i in range(n)],
            [(i - 1,) if i else () for i in range(n)],
            time,
            success,
            detection,
            cv,
            t0,
            t_r,
        )
        solution = solve_chain(build_chain(net))
        # The thesis reduction of one lane: sub-plans end at each detection action.
        ends = [i for i in range(n) if detection[i]] + [n - 1]
        starts = [0] + [e + 1 for e in ends[:-1]]
        tau = np.array([time[s : e + 1].sum() for s, e in zip(starts, ends, strict=True)])
        r = np.array([np.prod(success[s : e + 1]) for s, e in zip(starts, ends, strict=True)])
        if np.any(tau <= 0):
            continue  # the thesis chain needs every sub-plan to take time
        thesis = float(apr_closed_form(tau, r, t0, t_r))
        assert solution.apr == pytest.approx(thesis, rel=1e-12, abs=1e-300)
        pi = stationary_closed_form(collabassess.markov.chain.ChainParameters.of(tau, r, t0, t_r))
        assert solution.stationary[0] == pytest.approx(pi[0], rel=1e-10, abs=1e-15)
        assert solution.stationary[1] == pytest.approx(pi[-1], rel=1e-10, abs=1e-15)
        checked += 1
    assert checked > 200


def test_parallel_exponentials_take_the_expected_maximum() -> None:
    # A (mean 1) and B (mean 2) in parallel: E[max] = 1 + 2 - 1 / (1 + 1/2) = 7/3.
    net = network_from_lists(
        ["A", "B"], [(), ()], [1.0, 2.0], [1, 1], [False, False], [1.0, 1.0], 1.0, 1.0
    )
    assert solve_chain(build_chain(net)).apr == pytest.approx(3 / 7, rel=1e-13)
    # Erlang-2 and exponential: E[max(X, Y)], X ~ Erlang(2, rate 2), Y ~ Exp(1/2), by
    # E[min] = integral of P(X > t) P(Y > t) = (1 + 2 / 2.5) / 2.5 = 0.72.
    net = network_from_lists(
        ["A", "B"], [(), ()], [1.0, 2.0], [1, 1], [False, False], [math.sqrt(0.5), 1.0], 1.0, 1.0
    )
    assert solve_chain(build_chain(net)).apr == pytest.approx(1 / (3 - 0.72), rel=1e-13)


def _survival(generator: np.ndarray, t: float) -> float:
    from scipy.linalg import expm

    return float(expm(generator * t)[0].sum())


def _series(first: np.ndarray, second: np.ndarray) -> np.ndarray:
    """The sub-generator of X + Y (X then Y), both starting in their phase 0."""
    n, m = len(first), len(second)
    out = np.zeros((n + m, n + m))
    out[:n, :n], out[n:, n:] = first, second
    out[:n, n] = -first.sum(axis=1)  # X's exit rates lead into Y's first phase
    return out


def _expected_max(u: np.ndarray, v: np.ndarray) -> float:
    """E[max(U, V)] = integral of 1 - F_U(t) F_V(t) dt for independent phase-type U, V."""
    from scipy.integrate import quad

    def tail(t: float) -> float:
        return 1.0 - (1.0 - _survival(u, t)) * (1.0 - _survival(v, t))

    return float(quad(tail, 0, np.inf, epsabs=1e-13, epsrel=1e-12, limit=400)[0])


def _expected_max_by_kronecker(u: np.ndarray, v: np.ndarray) -> float:
    """E[max] = E[U] + E[V] - E[min], min(U, V) phase-type with generator U (+) V (Kronecker)."""
    ones_u, ones_v = np.ones(len(u)), np.ones(len(v))
    both = np.kron(u, np.eye(len(v))) + np.kron(np.eye(len(u)), v)
    e_min = np.linalg.solve(-both, np.ones(len(both)))[0]
    return float(np.linalg.solve(-u, ones_u)[0] + np.linalg.solve(-v, ones_v)[0] - e_min)


def fig34_by_integration(
    cv: float, expected_max: Callable[[np.ndarray, np.ndarray], float] = _expected_max
) -> float:
    """Figure 3.4's APR by renewal over attempts, with E[max] integrated from the fits' CDFs.

    A1; then A2 -> A3 (check 0.97) alongside A4; A5 (check 0.95) after both; then
    A6 -> A7 alongside A8 -> A9; A10.  An attempt failing at A3 ends at A1 + A2 + A3.
    """
    t = [fit.subgenerator() for fit in fig34(cv).phase_types]
    mean = FIG34_TIME
    b = _series(t[1], t[2])
    first = expected_max(b, t[3])
    second = expected_max(_series(t[5], t[6]), _series(t[7], t[8]))
    attempt = mean[0] + 0.03 * (mean[1] + mean[2]) + 0.97 * (first + mean[4])
    attempt += 0.97 * 0.95 * (second + mean[9])
    success = 0.97 * 0.95
    return success / (attempt + (1 - success) * (6.0 + 1.0))


def test_figure_3_4_reproduces_the_gap_quoted_for_exponential_and_cv_03() -> None:
    thesis = 0.10365
    exact = solve_chain(build_chain(fig34(1.0))).apr
    assert exact == pytest.approx(0.0862, abs=5e-5)
    assert (exact - thesis) / thesis == pytest.approx(-0.168, abs=0.001)
    # cv 0.3 is fitted exactly (a mixture of Erlang 11 and 12); the renewal oracle with
    # Kronecker maxima gives the gap independently of the chain (and the CDF integration
    # of the slow test below agrees).
    at_03 = solve_chain(build_chain(fig34(0.3))).apr
    assert at_03 == pytest.approx(fig34_by_integration(0.3, _expected_max_by_kronecker), rel=1e-10)
    assert (at_03 - thesis) / thesis == pytest.approx(-0.040, abs=0.001)


@pytest.mark.parametrize("cv", [1.0, 0.5, 0.81, 2.0])
def test_figure_3_4_equals_the_kronecker_oracle(cv: float) -> None:
    exact = solve_chain(build_chain(fig34(cv))).apr
    assert exact == pytest.approx(fig34_by_integration(cv, _expected_max_by_kronecker), rel=1e-10)


@pytest.mark.slow
@pytest.mark.parametrize("cv", [0.3, 2.0])
def test_figure_3_4_equals_the_integration_of_the_cdfs(cv: float) -> None:
    exact = solve_chain(build_chain(fig34(cv))).apr
    assert exact == pytest.approx(fig34_by_integration(cv), rel=1e-9)


def test_apr_is_continuous_across_the_former_rounding_boundary() -> None:
    # k = round(1 / cv^2) jumped from 2 phases to 1 at cv = sqrt(2 / 3) = 0.8165, from
    # Erlang 2 (cv 0.707) to exponential (cv 1), and moved Figure 3.4's APR by 5.6 %; the
    # exact fit changes the APR smoothly there and where the phase count now changes
    # (cv = 1 / sqrt(2), and cv = 1).
    old_below, old_above = (solve_chain(build_chain(fig34(cv))).apr for cv in (0.5**0.5, 1.0))
    assert (old_below - old_above) / old_above == pytest.approx(0.056, abs=0.001)
    grid = np.linspace(0.80, 0.83, 31)
    aprs = np.array([solve_chain(build_chain(fig34(cv))).apr for cv in grid])
    assert np.max(np.abs(np.diff(aprs))) / aprs[0] < 1e-3
    for boundary in (math.sqrt(2 / 3), 1 / math.sqrt(2), 1.0):
        below, above = (
            solve_chain(build_chain(fig34(boundary * (1 + e)))).apr for e in (-1e-9, 1e-9)
        )
        assert below == pytest.approx(above, rel=1e-7)


def test_the_side_by_side_table_of_the_docs_is_current() -> None:
    # docs/model.md, "Side by side": the concurrent columns at cv 1 and cv 0.3.
    expected = {
        ("rrc-internal.yaml", "R2", 0): (0.08619, 0.09953),
        ("hrc-screwing.yaml", "single-arm", 0): (0.02534, 0.02566),
        ("hrc-screwing.yaml", "single-arm", 1): (0.02432, 0.02466),
        ("hrc-screwing.yaml", "dual-arm", 0): (0.03693, 0.04176),
        ("hrc-screwing.yaml", "dual-arm", 1): (0.03308, 0.03690),
    }
    found = {}
    for name in ("rrc-internal.yaml", "hrc-screwing.yaml"):
        spec = load_spec(SPECS / name)
        for column, cv in enumerate((1.0, 0.3)):
            options = EvaluationOptions(semantics="concurrent", cv=cv)
            for plan in evaluate_spec(spec, options=options).plans:
                for row in range(len(plan.apr)):
                    key = (name, plan.plan_id, row)
                    found.setdefault(key, [0.0, 0.0])[column] = round(float(plan.apr[row]), 5)
    assert {k: tuple(v) for k, v in found.items()} == expected
    text = (ROOT / "docs" / "model.md").read_text()
    for cv1, cv03 in expected.values():
        assert f"| {cv1:.5f}" in text and f"| {cv03:.5f}" in text


def test_a_single_action_takes_its_mean_whatever_its_fit() -> None:
    for cv in (0.05, 0.3, 0.81, 1.0, 1.7, 4.0):
        net = network_from_lists(["A"], [()], [2.5], [1], [False], [cv], 1.0, 1.0)
        assert solve_chain(build_chain(net)).apr == pytest.approx(1 / 2.5, rel=1e-12)


def test_a_zero_time_check_at_the_start_is_retried_after_every_product() -> None:
    # S (check, r 0.9, zero time), then A (mean 1) || B (mean 2), exponential: an attempt
    # that passes S takes E[max] = 7/3 and gives a product; each failure costs tR + t0 = 4
    # and a new try of S, so APR = 0.9 / (0.9 * 7/3 + 0.1 * 4) = 0.36.
    net = network_from_lists(
        ["S", "A", "B"],
        [(), (0,), (0,)],
        [0.0, 1.0, 2.0],
        [0.9, 1, 1],
        [True, False, False],
        [1, 1, 1],
        1.0,
        3.0,
    )
    chain = build_chain(net)
    renewal, explicit = solve_chain(chain), solve_chain_explicit(chain)
    assert renewal.apr == pytest.approx(0.36, rel=1e-13)
    assert explicit.apr == pytest.approx(0.36, rel=1e-12)
    assert renewal_apr(net) == pytest.approx(0.36, rel=1e-13)  # no matrices assembled
    # S fails 0.1 / 0.9 times per product: phi = APR / 9.
    assert renewal.failure_flows == pytest.approx([0.04], rel=1e-12)
    assert np.allclose(renewal.stationary, explicit.stationary, rtol=1e-10, atol=1e-15)
    never = network_from_lists(
        ["S", "A"], [(), (0,)], [0.0, 1.0], [0.0, 1], [True, False], [1, 1], 1.0, 3.0
    )
    solved = solve_chain(build_chain(never))
    assert solved.apr == 0.0 and solved.failure_flows == pytest.approx([0.25])


def test_states_are_in_topological_order_for_mixed_fits() -> None:
    # Coxian fits complete from several phases, so breadth-first order alone is not
    # topological; the chain sorts by phases passed, which every transition raises.
    net = network_from_lists(
        FIG34,
        FIG34_PREDS,
        FIG34_TIME,
        FIG34_R,
        FIG34_DET,
        [0.45, 2.0, 0.8, 3.0, 1.0, 0.6, 1.5, 0.35, 0.9, 0.7],
        1.0,
        6.0,
    )
    chain = build_chain(net)
    rows, cols = chain.forward.nonzero()
    assert rows.size and np.all(cols > rows)
    renewal, explicit = solve_chain(chain), solve_chain_explicit(chain)
    assert renewal.apr == pytest.approx(explicit.apr, rel=1e-11)
    assert renewal_apr(net) == pytest.approx(explicit.apr, rel=1e-11)  # levels rise unevenly
    assert np.allclose(renewal.failure_flows, explicit.failure_flows, rtol=1e-9, atol=1e-15)


@pytest.mark.parametrize("cv", [1.0, 0.5, 0.3, 0.12, 2.0])
def test_renewal_solve_equals_solving_pi_q_from_the_generator(cv: float) -> None:
    chain = build_chain(fig34(cv))
    renewal, explicit = solve_chain(chain), solve_chain_explicit(chain)
    assert renewal.apr == pytest.approx(explicit.apr, rel=1e-11)
    assert np.allclose(renewal.stationary, explicit.stationary, rtol=1e-9, atol=1e-15)
    assert np.allclose(renewal.failure_flows, explicit.failure_flows, rtol=1e-9, atol=1e-15)
    assert explicit.method.startswith("GTH" if chain.state_count <= 300 else "sparse LU")


def test_state_count_is_exact_and_the_limit_refuses_before_building() -> None:
    for cv in (1.0, 0.3, 0.1):
        assert count_states(fig34(cv)) == build_chain(fig34(cv)).state_count
    with pytest.raises(StateSpaceTooLarge, match="Monte Carlo"):
        build_chain(fig34(0.03))
    with pytest.raises(StateSpaceTooLarge):
        build_chain(fig34(1.0), max_states=10)


def test_networks_refuse_a_non_positive_cv_and_count_the_phases_of_the_fit() -> None:
    net = network_from_lists(
        list("ABCDE"), [()] * 5, [1.0] * 5, [1] * 5, [False] * 5, [1.0, 0.5, 0.3, 0.01, 3.0], 1, 1
    )
    assert net.phases.tolist() == [1, 4, 12, 10000, 2]  # ceil(1 / cv^2) below 1, 2 above
    for bad in (0.0, -1.0, math.nan, math.inf):
        with pytest.raises(ChainError):
            network_from_lists(["A"], [()], [1.0], [1], [False], [bad], 1.0, 1.0)


def test_zero_time_actions_complete_at_once() -> None:
    # A zero-time check between two actions equals a single lane without it, times its r.
    with_check = network_from_lists(
        ["A", "C", "B"],
        [(), (0,), (1,)],
        [2.0, 0.0, 3.0],
        [1, 0.8, 1],
        [False, True, False],
        [1, 1, 1],
        1.0,
        4.0,
    )
    apr = solve_chain(build_chain(with_check)).apr
    assert apr == pytest.approx(float(apr_closed_form([2.0, 3.0], [0.8, 1.0], 1.0, 4.0)), rel=1e-13)
    with pytest.raises(ChainError, match="zero-time"):
        network_from_lists(["A"], [()], [0.0], [1], [False], [1], 1.0, 1.0)


@pytest.mark.parametrize("cv", [1.0, 0.5])
def test_monte_carlo_interval_contains_the_exact_apr(cv: float) -> None:
    net = TimedNetwork(
        tuple(FIG34),
        tuple(FIG34_PREDS),
        np.array(FIG34_TIME),
        np.full(10, cv),
        np.array(FIG34_R, float),
        np.array(FIG34_DET),
        1.0,
        6.0,
    )
    exact = solve_chain(build_chain(fig34(cv))).apr  # cv 0.5 is Erlang with 4 phases
    simulated = simulate_attempts(net, 300_000, seed=11)
    assert simulated.ci_low <= exact <= simulated.ci_high
    assert simulated.ci_high - simulated.ci_low < 0.01 * exact


def test_monte_carlo_is_reproducible_and_deterministic_times_match_by_hand() -> None:
    net = TimedNetwork(
        ("A", "B"),
        ((), (0,)),
        np.array([2.0, 3.0]),
        np.array([0.0, 0.0]),
        np.array([0.9, 1.0]),
        np.array([True, False]),
        1.0,
        4.0,
    )
    first = simulate_attempts(net, 100_000, seed=5, distribution="deterministic")
    assert first == simulate_attempts(net, 100_000, seed=5, distribution="deterministic")
    # Attempts of 5 s (good, 0.9) or 2 s + 4 + 1 s recovery (0.1): APR = 0.9 / 5.2.
    assert first.ci_low <= 0.9 / 5.2 <= first.ci_high


def _storm_lra(text: str, tmp: Path) -> float:
    pytest.importorskip("stormpy")
    import stormpy
    import stormpy.environments

    path = tmp / "model.prism"
    path.write_text(text)
    program = stormpy.parse_prism_program(str(path), prism_compatibility=True)
    properties = stormpy.parse_properties('R{"products"}=? [ LRA ]', program)
    model = stormpy.build_model(program, properties)
    env = stormpy.environments.Environment()
    env.solver().native().precision = stormpy.Rational("1/1000000000000000")
    result = stormpy.model_checking(model, properties[0], environment=env)
    return float(result.get_value(model.initial_states[0]))


def test_storm_equals_the_concurrent_apr_on_every_bundled_plan(tmp_path: Path) -> None:
    options = EvaluationOptions(semantics="concurrent", cv=1.0)
    checked = 0
    for path in sorted(SPECS.glob("*.yaml")):
        spec = load_spec(path)
        for plan in evaluate_spec(spec, options=options).plans:
            row = 0
            variant = plan.variant_dict(row)
            text = collabassess.export_variant(
                spec, "prism", task_plan=plan.plan_id, variant=variant, options=options
            )
            assert _storm_lra(text, tmp_path) == pytest.approx(float(plan.apr[row]), rel=1e-9)
            checked += 1
    assert checked >= 10


def _random_multilane_spec(rng: np.random.Generator) -> dict:
    """Two or three arms with joint actions and coordination products."""
    lanes_n = int(rng.integers(2, 4))
    arms = [f"m{i}" for i in range(lanes_n)]
    actions = {
        "setup": {"kind": "setup", "time": float(rng.uniform(0.2, 2))},
        "fix": {"kind": "troubleshooting", "time": float(rng.uniform(1, 9))},
    }
    lanes: dict[str, list[str]] = {a: [] for a in arms}
    joint = "J0"
    actions[joint] = {"time": float(rng.uniform(0.2, 2))}
    for arm in arms:
        lanes[arm].append(joint)
    coordination = []
    for arm in arms:
        for k in range(int(rng.integers(1, 4))):
            name = f"{arm}_{k}"
            info: dict = {"time": float(rng.uniform(0.1, 3)), "cv": float(rng.choice([1, 0.6]))}
            if rng.random() < 0.4:
                info |= {"success": float(rng.uniform(0.6, 1)), "detection": True}
            actions[name] = info
            lanes[arm].append(name)
    for arm in arms:  # every lane ends with a joint, non-detection action
        lanes[arm].append("J1")
    actions["J1"] = {"time": float(rng.uniform(0.1, 1))}
    if lanes_n >= 2 and len(lanes[arms[0]]) > 2 and len(lanes[arms[1]]) > 2:
        coordination.append([lanes[arms[0]][1], lanes[arms[1]][1]])
    return {
        "version": 1,
        "task": {"name": "random"},
        "agents": {"R": {"type": "robot", "manipulators": arms}},
        "actions": actions,
        "task_plans": {"P": {"agent": "R", "lanes": lanes, "coordination": coordination}},
    }


def test_storm_equals_the_concurrent_apr_on_40_random_multilane_plans(tmp_path: Path) -> None:
    rng = np.random.default_rng(2027)
    done = 0
    while done < 40:
        data = _random_multilane_spec(rng)
        spec = collabassess.from_dict(data)
        plan = evaluate_spec(spec, options=CONCURRENT).plans[0]
        text = collabassess.export_variant(spec, "prism", options=CONCURRENT)
        assert _storm_lra(text, tmp_path) == pytest.approx(float(plan.apr[0]), rel=1e-9)
        done += 1


def test_concurrent_cash_flow_charges_each_check_at_its_failure_flow() -> None:
    spec = load_spec(SPECS / "hrc-screwing.yaml")
    plan = evaluate_spec(spec, ["single-arm"], {"RG": False}, CONCURRENT).plans[0]
    solved = plan.concurrent[0]
    inputs = plan.economic_inputs
    flows = dict(zip(solved.detection_actions, solved.failure_flows, strict=True))
    # F = APR M - C_r - sum_d phi_d c_d (no per-second rework in this spec).
    by_hand = (
        solved.apr * 2.4
        - inputs.system_cost_per_second
        - sum(0.4 * flows[f"Check_S{i}"] for i in range(1, 5))
    )
    assert concurrent_economics(spec.model, solved, inputs) == pytest.approx(by_hand, rel=1e-12)
    assert plan.economics["cash_flow_per_second"][0] == pytest.approx(by_hand, rel=1e-12)
    # Failure flows: each check fails at (its attempts per second) x 0.05; the flows of
    # later checks are smaller, as fewer attempts reach them.
    assert flows["Check_S1"] > flows["Check_S2"] > flows["Check_S3"] > flows["Check_S4"] > 0


def test_hrc_example_ranks_the_regrasp_strategy_differently() -> None:
    spec = load_spec(SPECS / "hrc-screwing.yaml")
    for semantics, regrasp_wins in (("thesis", False), ("concurrent", True)):
        for plan in evaluate_spec(spec, options=EvaluationOptions(semantics=semantics)).plans:
            on, off = (float(plan.apr[i]) for i in range(2))  # RG on first
            assert (on > off) is regrasp_wins, (semantics, plan.plan_id, on, off)


def test_hrc_example_warns_why() -> None:
    spec = load_spec(SPECS / "hrc-screwing.yaml")
    codes = [w.code for w in spec.warnings]
    assert codes.count("detection-absorbed") == 8  # four checks in each of two plans
    assert codes.count("single-subplan") == 2 and "semantics-gap" in codes
    absorbed = next(w for w in spec.warnings if w.code == "detection-absorbed")
    assert "Check_S1" in absorbed.message and "never leads to troubleshooting" in absorbed.message
    assert "--semantics concurrent" in absorbed.hint and absorbed.line == 57


def test_json_contract_of_the_concurrent_semantics() -> None:
    result = run_cli(
        "evaluate",
        str(SPECS / "rrc-internal.yaml"),
        "--semantics",
        "concurrent",
        "--monte-carlo",
        "20000",
        "--seed",
        "3",
        "-f",
        "json",
        "--cv",
        "0.5",
    )
    assert result.returncode == 0, result.stderr
    doc = json.loads(result.stdout)
    first = doc["results"][0]
    assert doc["semantics"] == first["semantics"] == "concurrent"
    assert first["state_count"] == len(first["states"]) == 138
    assert first["states"][:3] == ["setup", "troubleshooting", "done{} running{A1 1/4}"]
    assert sum(first["stationary"]) == pytest.approx(1.0, abs=1e-12)
    assert set(first["monte_carlo"]) >= {"distribution", "episodes", "apr", "ci_low", "ci_high"}
    assert first["monte_carlo"]["episodes"] == 20000
    assert set(first["failure_flows"]) == {"A3", "A5"}
    thesis = json.loads(run_cli("evaluate", str(SPECS / "rrc-internal.yaml"), "-f", "json").stdout)[
        "results"
    ][0]
    assert thesis["semantics"] == "thesis" and thesis["state_count"] == 4
    assert "warning[detection-absorbed]" in result.stderr


@pytest.mark.parametrize(
    ("args", "fragment"),
    [
        (["--cv", "0"], "--cv 0.0: must lie in [0.001, 100] (a robot repeating a path about"),
        (["--cv", "0"], "a fixed time is --distribution deterministic)"),
        (["--cv", "nan"], "--cv nan: must lie in [0.001, 100]"),
        (["--monte-carlo", "0"], "--monte-carlo 0: takes 2 to 1,000,000,000 episodes"),
        (["--monte-carlo", "1"], "--monte-carlo 1: takes 2 to 1,000,000,000 episodes"),
        (["--semantics", "quantum"], "quantum"),
        (["--semantics", "concurrent", "--max-states", "2"], "--max-states 2: must be at least 3"),
        (
            ["--semantics", "concurrent", "--method", "exact", "--distribution", "gamma"],
            "use --method monte-carlo",
        ),
        (["--method", "exact"], "--method is for --semantics concurrent"),
        (["--semantics", "concurrent", "--precision", "0"], "--precision 0.0: must lie in (0, 1)"),
        (["--semantics", "concurrent", "--budget", "-1"], "--budget -1.0: must be a finite"),
    ],
)
def test_bad_semantics_options_are_refused(tmp_path: Path, args: list[str], fragment: str) -> None:
    target = tmp_path / "out.json"
    result = run_cli("evaluate", str(SPECS / "rrc-internal.yaml"), *args, "-o", str(target))
    assert result.returncode == 2, result.stderr
    assert fragment in result.stderr and "Traceback" not in result.stderr
    assert not target.exists()


def test_strict_makes_warnings_exit_1_and_ignore_silences_them(tmp_path: Path) -> None:
    spec = str(SPECS / "rrc-internal.yaml")
    assert run_cli("validate", spec).returncode == 0
    assert run_cli("validate", spec, "--strict").returncode == 1
    assert (
        run_cli(
            "validate",
            spec,
            "--strict",
            "--ignore",
            "semantics-gap",
            "--ignore",
            "detection-absorbed",
        ).returncode
        == 0
    )
    target = tmp_path / "r.csv"
    strict = run_cli("evaluate", spec, "--strict", "-f", "csv", "-o", str(target))
    assert strict.returncode == 1 and not target.exists()
    github = run_cli("validate", spec, "-f", "github").stdout.splitlines()
    assert sorted(line.split(" ")[0] for line in github) == ["::notice", "::warning", "::warning"]
    assert "title=collabassess cv-assumed" in next(x for x in github if x.startswith("::notice"))


def test_spec_cv_findings_are_located() -> None:
    text = (SPECS / "non-collaboration.yaml").read_text()
    bad = text.replace("A1:  {time: 1.2", "A1:  {cv: 0, time: 1.2", 1)
    assert bad != text
    with pytest.raises(collabassess.SpecInvalid) as info:
        collabassess.engine.check.load_spec_text(bad, "bad.yaml")
    (finding,) = info.value.diagnostics
    assert finding.code == "out-of-range" and finding.path[-1] == "cv" and finding.line > 0
    both = text.replace("A1:  {time: 1.2", "A1:  {cv: 0.5, time_sd: 0.4, time: 1.2", 1)
    with pytest.raises(collabassess.SpecInvalid, match="cv-and-time-sd"):
        collabassess.engine.check.load_spec_text(both, "both.yaml")


def test_whatif_concurrent_equals_the_closed_form_on_one_lane() -> None:
    spec = load_spec(SPECS / "non-collaboration.yaml")
    thesis = collabassess.whatif_for_spec(spec, "P1", 0, success=1.0)
    concurrent = collabassess.whatif_for_spec(spec, "P1", 0, success=1.0, options=CONCURRENT)
    assert concurrent.breakeven_delta_t == pytest.approx(thesis.breakeven_delta_t, rel=1e-9)
    assert [p["apr"] for p in concurrent.curve] == pytest.approx(
        [p["apr"] for p in thesis.curve], rel=1e-12
    )
    assert [p["breakeven_delta_t"] for p in concurrent.region] == pytest.approx(
        [p["breakeven_delta_t"] for p in thesis.region], rel=1e-9, abs=1e-12
    )


def test_a_strategy_that_changes_a_time_keeps_its_cv_not_its_sd() -> None:
    """A: 2 s with time_sd 1 (cv 0.5); halved by a strategy it is 1 s of cv 0.5, the
    same as written so, and not 1 s of sd 1 (cv 1), in two parallel lanes."""

    def spec(a: dict[str, float], strategy: bool) -> dict[str, object]:
        data: dict[str, object] = {
            "version": 1,
            "task": {"name": "t"},
            "agents": {"Y": {"type": "robot", "manipulators": ["l", "r"]}},
            "actions": {"s": {"kind": "setup", "time": 1.0},
                        "f": {"kind": "troubleshooting", "time": 4.0},
                        "A": a, "B": {"time": 1.5, "cv": 0.8},
                        "C": {"time": 0.5, "success": 0.9, "detection": True, "cv": 0.7},
                        "D": {"time": 0.4, "cv": 0.6}},
            "task_plans": {"P": {"agent": "Y",
                                 "lanes": {"l": ["A", "C", "D"], "r": ["B", "C"]}}},
        }  # fmt: skip
        if strategy:
            data["strategies"] = {"H": {"effects": [{"change": "A", "time_scale": 0.5}]}}
            data["task_plans"]["P"]["apply"] = ["H"]  # type: ignore[index]
        return data

    def apr(data: dict[str, object]) -> float:
        options = EvaluationOptions(semantics="concurrent")
        return float(
            collabassess.evaluate(collabassess.from_dict(data), options=options).plans[0].apr[0]
        )

    halved = apr(spec({"time": 2.0, "time_sd": 1.0}, strategy=True))
    assert halved == pytest.approx(apr(spec({"time": 1.0, "cv": 0.5}, False)), rel=1e-13)
    assert abs(halved / apr(spec({"time": 1.0, "time_sd": 1.0}, False)) - 1) > 1e-3


@st.composite
def _timed_networks(draw: st.DrawFn) -> TimedNetwork:
    """Small random DAGs (topological order) with zero times, checks of success 0 and cvs."""
    n = draw(st.integers(2, 6))
    preds = tuple(
        tuple(sorted(draw(st.sets(st.integers(0, i - 1), max_size=2)))) if i else ()
        for i in range(n)
    )
    time = np.array([draw(st.sampled_from([0.0, 0.5, 1.0, 2.5])) for _ in range(n)])
    time[draw(st.integers(0, n - 1))] = 1.0  # a plan of zero times only is refused
    detection = np.array([draw(st.booleans()) for _ in range(n)])
    success = np.where(detection, [draw(st.sampled_from([0.0, 0.6, 1.0])) for _ in range(n)], 1.0)
    cv = np.array([draw(st.sampled_from([0.5, 0.6, 1.0, 1.5])) for _ in range(n)])
    names = tuple(f"A{i}" for i in range(n))
    return TimedNetwork(names, preds, time, cv, success, detection, 1.0, 3.0)


@settings(max_examples=300, deadline=None)
@given(_timed_networks(), st.integers(3, 80))
def test_the_state_count_before_any_fit_is_the_built_chains(
    net: TimedNetwork, max_states: int
) -> None:
    """Counted from the DAG and each cv's phase count, the states are those the builder finds.

    So the refusal before fitting (``_bounded_network``) refuses exactly the
    chains the builder would refuse, a check of success 0 (only ever failing)
    included; the count used to walk on past such a check.
    """
    from collabassess.engine.concurrent import _bounded_network, action_network
    from collabassess.markov.concurrent import count_dag_states
    from collabassess.markov.phasetype import phases_needed

    fitted = action_network(net)
    built = build_chain(fitted, 10**6).state_count
    phases = [
        phases_needed(float(cv)) if t > 0 else 1 for cv, t in zip(net.cv, net.time, strict=True)
    ]
    passable = [not d or r > 0 for d, r in zip(net.detection, net.success, strict=True)]  # own
    assert count_dag_states(net.predecessors, net.time, phases, passable, 10**6) == built
    assert count_states(fitted, 10**6) == built
    if built > max_states:
        with pytest.raises(StateSpaceTooLarge):
            _bounded_network(net, max_states)
    else:
        assert _bounded_network(net, max_states).phases.tolist() == fitted.phases.tolist()


def test_a_check_that_never_passes_ends_the_count() -> None:
    """A before B in one lane, A a check of success 0: B never runs (2 + A's 4 phases)."""
    net = network_from_lists(
        ["A", "B"], [(), (0,)], [1.0, 1.0], [0.0, 1.0], [True, False], [0.5, 0.5], 1.0, 2.0
    )
    assert count_states(net) == build_chain(net).state_count == 2 + 4


@settings(max_examples=100, deadline=None)
@given(st.lists(_timed_networks(), min_size=1, max_size=4), st.integers(3, 80))
def test_the_aprs_of_many_networks_are_each_networks_own(
    nets: list[TimedNetwork], max_states: int
) -> None:
    """``exact_concurrent_aprs``: each network's ``exact_concurrent_apr``, None where refused.

    Networks of one structure (the same DAG with other times) are drawn too,
    so the shared enumeration is exercised beside networks of their own.
    """
    from dataclasses import replace

    from collabassess.engine.concurrent import exact_concurrent_apr, exact_concurrent_aprs

    nets = [*nets, replace(nets[0], time=nets[0].time * 1.7, setup_time=2.0)]
    expected: list[float | None] = []
    for net in nets:
        try:
            expected.append(exact_concurrent_apr(net, max_states))
        except ChainError:
            expected.append(None)
    together = exact_concurrent_aprs(nets, max_states)
    assert [a is None for a in together] == [e is None for e in expected]
    assert [a for a in together if a is not None] == pytest.approx(
        [e for e in expected if e is not None], rel=1e-12, abs=1e-300
    )
