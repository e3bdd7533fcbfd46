"""Parts in a horizon and where the time goes under the concurrent semantics.

Oracles: Storm's cumulative reward ``R{"products"}=? [C<=T]`` on the concurrent PRISM
export, a Monte Carlo of the timed network (each action's Coxian time drawn by
:func:`collabassess.markov.montecarlo.draw_times`), and the thesis chain where the two
semantics coincide (one lane).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from collabassess.markov.chain import ChainParameters
from collabassess.markov.concurrent import (
    ActionNetwork,
    attempt_statistics,
    build_chain,
    network_from_lists,
    solve_chain,
)
from collabassess.markov.montecarlo import TimedNetwork, draw_times
from collabassess.markov.shares import (
    concurrent_busy_shares,
    concurrent_oee_split,
    concurrent_time_shares,
)
from collabassess.markov.transient import (
    chain_parts_in_horizon,
    chain_renewal_moments,
    concurrent_counting_chain,
    parts_in_horizon,
    renewal_moments,
)
from tests.conftest import SPECS, run_cli
from tests.test_horizon import _storm_check
from tests.test_prism_concurrent import random_network

#: Two lanes that meet at a check, with a fallible check on each lane (cv below, at, above 1).
TWO_LANES = network_from_lists(
    ["a", "b", "c", "d", "e"],
    [(), (0,), (), (2,), (1, 3)],
    [2.0, 1.0, 3.0, 0.5, 1.5],
    [1.0, 0.9, 1.0, 0.85, 0.95],
    [False, True, False, True, True],
    [0.8, 1.0, 1.5, 1.0, 0.6],
    1.2,
    5.0,
)


def _solved(net: ActionNetwork):  # type: ignore[no-untyped-def]
    chain = build_chain(net)
    return chain, solve_chain(chain)


def _storm_agrees(nets: list[ActionNetwork], horizons: tuple[float, ...], tmp: Path) -> None:
    from collabassess.export.prism import concurrent_prism_model

    for net in nets:
        chain, solution = _solved(net)
        counting = concurrent_counting_chain(chain)
        text = concurrent_prism_model(net)
        for seconds in horizons:
            # Exact even where "auto" would take the renewal limit for the work it saves:
            # the uniformisation is what Storm's transient answer checks.
            ours = chain_parts_in_horizon(
                counting, solution.stationary, seconds, "cold", method="exact"
            )
            assert ours.method.startswith("uniformisation")
            storm = _storm_check(text, f'R{{"products"}}=? [ C<={seconds!r} ]', tmp)
            assert ours.expected == pytest.approx(storm, rel=1e-6, abs=1e-9), (net, seconds)


def test_expected_products_equal_storm_on_two_lanes(tmp_path: Path) -> None:
    _storm_agrees([TWO_LANES], (7.5,), tmp_path)


@pytest.mark.slow
def test_expected_products_equal_storm_on_random_networks(tmp_path: Path) -> None:
    rng = np.random.default_rng(19)
    _storm_agrees([TWO_LANES] + [random_network(rng) for _ in range(3)], (7.5, 120.0), tmp_path)


def test_one_lane_equals_the_thesis_chain() -> None:
    """One lane of exponential actions, each a check, the last certain: the thesis chain."""
    tau, r = [2.0, 5.0, 3.0], [0.9, 0.8, 1.0]
    net = network_from_lists(
        ["a", "b", "c"], [(), (0,), (1,)], tau, r, [True] * 3, [1.0] * 3, 1.5, 6.0
    )
    chain, solution = _solved(net)
    counting = concurrent_counting_chain(chain)
    thesis = ChainParameters.of(tau, r, 1.5, 6.0)
    for start in ("cold", "steady"):
        for method in ("exact", "renewal"):
            ours = chain_parts_in_horizon(
                counting, solution.stationary, 400.0, start, 60, method=method
            )
            theirs = parts_in_horizon(thesis, 400.0, start, 60, method=method)
            assert ours.expected == pytest.approx(theirs.expected, rel=1e-10)
            assert ours.sd == pytest.approx(theirs.sd, rel=1e-9)
            assert ours.p_at_least == pytest.approx(theirs.p_at_least, rel=1e-8, abs=1e-12)
            assert ours.first_product_time == pytest.approx(theirs.first_product_time, rel=1e-10)
    closed = renewal_moments(thesis)
    generic = chain_renewal_moments(counting, solution.stationary)
    assert generic.mean == pytest.approx(closed.mean, rel=1e-12)
    assert generic.variance == pytest.approx(closed.variance, rel=1e-10)


def test_renewal_moments_agree_with_the_stationary_solution() -> None:
    chain, solution = _solved(TWO_LANES)
    m = chain_renewal_moments(concurrent_counting_chain(chain), solution.stationary)
    assert m.mean * solution.apr == pytest.approx(1.0, rel=1e-12)
    # Started in steady state, the wait is the stationary renewal's forward time.
    assert m.first_steady == pytest.approx((m.variance + m.mean**2) / (2 * m.mean), rel=1e-10)
    steady = chain_parts_in_horizon(
        concurrent_counting_chain(chain), solution.stationary, 300.0, "steady", method="exact"
    )
    assert steady.expected == pytest.approx(300.0 * solution.apr, rel=1e-10)
    # The exact law approaches the renewal limit at a long horizon.
    far = chain_parts_in_horizon(
        concurrent_counting_chain(chain), solution.stationary, 3000.0, "cold", method="exact"
    )
    assert far.expected == pytest.approx(far.renewal_expected, rel=1e-9)
    assert far.sd == pytest.approx(far.renewal_sd, rel=2e-2)


def _attempts(net: ActionNetwork, size: int, rng: np.random.Generator):  # type: ignore[no-untyped-def]
    """Start and finish of every action, the end of each attempt, and whether it made a product."""
    n = len(net.actions)
    start, finish = np.zeros((n, size)), np.zeros((n, size))
    for i, preds in enumerate(net.predecessors):
        if preds:
            start[i] = finish[list(preds)].max(axis=0)
        cv = net.phase_types[i].cv() if net.time[i] > 0 else 0.0
        finish[i] = start[i] + draw_times(rng, float(net.time[i]), cv, size, "phase-type")
    fails = net.detection[:, None] & (rng.random((n, size)) >= net.success[:, None])
    abort = np.where(fails, finish, np.inf).min(axis=0)
    good = ~np.isfinite(abort)
    end = np.where(good, finish.max(axis=0), abort)
    return start, finish, end, good


def simulate_counts(net: ActionNetwork, seconds: float, runs: int, seed: int) -> np.ndarray:
    """N(T) of ``runs`` simulated shifts from a cold start (setup first)."""
    rng = np.random.default_rng(seed)
    clock = rng.exponential(net.setup_time, runs)
    count = np.zeros(runs, dtype=int)
    alive = clock < seconds
    while alive.any():
        idx = np.flatnonzero(alive)
        _, _, end, good = _attempts(net, len(idx), rng)
        clock[idx] += end
        count[idx] += good & (clock[idx] <= seconds)
        recover = rng.exponential(net.troubleshooting_time, len(idx)) + rng.exponential(
            net.setup_time, len(idx)
        )
        clock[idx] += np.where(good, 0.0, recover)
        alive[idx] = clock[idx] < seconds
    return count


def test_monte_carlo_of_the_timed_network_contains_the_mean() -> None:
    chain, solution = _solved(TWO_LANES)
    counting = concurrent_counting_chain(chain)
    runs = 20_000
    for seconds in (20.0, 200.0):
        counts = simulate_counts(TWO_LANES, seconds, runs, seed=int(seconds))
        h = chain_parts_in_horizon(counting, solution.stationary, seconds, "cold", 5)
        se = counts.std() / math.sqrt(runs)
        assert abs(counts.mean() - h.expected) < 4 * se
        assert h.p_at_least is not None
        share = float(np.mean(counts >= 5))
        assert abs(share - h.p_at_least) < 4 * math.sqrt(h.p_at_least * (1 - h.p_at_least) / runs)


def test_time_shares_and_busy_shares_match_monte_carlo() -> None:
    chain, solution = _solved(TWO_LANES)
    pi = solution.stationary
    shares = concurrent_time_shares(chain, pi)
    total_share = shares.setup + shares.troubleshooting + shares.productive + shares.wasted
    assert total_share == pytest.approx(1.0, abs=1e-12)
    owners = [[0, 1], [2, 3], [4], [1, 3]]  # two lanes, the joining check, two checks at once
    busy = concurrent_busy_shares(chain, pi, owners)
    rng = np.random.default_rng(2026)
    size = 400_000
    start, finish, end, good = _attempts(TWO_LANES, size, rng)
    recover = ~good
    setup = np.where(recover, rng.exponential(TWO_LANES.setup_time, size), 0.0)
    trouble = np.where(recover, rng.exponential(TWO_LANES.troubleshooting_time, size), 0.0)
    total = end.sum() + setup.sum() + trouble.sum()
    ran_from, ran_to = np.minimum(start, end), np.minimum(finish, end)
    simulated = {
        "setup": setup.sum() / total,
        "troubleshooting": trouble.sum() / total,
        "productive": end[good].sum() / total,
        "wasted": end[~good].sum() / total,
    }
    for key, value in simulated.items():
        assert getattr(shares, key) == pytest.approx(value, abs=4e-3), key
    for owned, share in zip(owners, busy, strict=True):
        a, b = owned if len(owned) == 2 else (owned[0], owned[0])
        union = (ran_to[a] - ran_from[a]) + (ran_to[b] - ran_from[b])
        overlap = np.clip(
            np.minimum(ran_to[a], ran_to[b]) - np.maximum(ran_from[a], ran_from[b]), 0, None
        )
        union = union - overlap if a != b else ran_to[a] - ran_from[a]
        assert share.busy == pytest.approx(union.sum() / total, abs=4e-3), owned
        assert share.busy + share.idle == 1.0


def test_oee_ideal_cycle_is_the_mean_makespan_of_a_passing_attempt() -> None:
    chain, solution = _solved(TWO_LANES)
    shares = concurrent_time_shares(chain, solution.stationary)
    oee = concurrent_oee_split(solution.apr, shares)
    certain = network_from_lists(
        TWO_LANES.actions, TWO_LANES.predecessors, TWO_LANES.time, np.ones(5),
        TWO_LANES.detection, [f.cv() for f in TWO_LANES.phase_types], 1.2, 5.0,
    )  # fmt: skip
    makespan = attempt_statistics(build_chain(certain)).attempt_time
    assert 1 / oee.ideal_rate == pytest.approx(makespan, rel=1e-10)
    assert oee.performance == 1.0
    product = oee.availability * oee.performance * oee.quality
    assert product == pytest.approx(oee.oee, rel=1e-12)
    assert oee.oee == pytest.approx(solution.apr / oee.ideal_rate, rel=1e-10)


def test_cli_gives_horizon_and_shares_under_concurrent() -> None:
    spec = str(SPECS / "hrc-direct.yaml")
    done = run_cli(
        "evaluate", spec, "-q", "--semantics", "concurrent", "--horizon", "1h", "--target", "300",
        "--shares", "-f", "json",
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout)["results"][0]
    # The worked example of docs/model.md (concurrent section).
    h, shares, agents = result["horizon"], result["time_shares"], result["agents"]
    assert result["apr"] == pytest.approx(0.0865859, rel=1e-6)
    assert (h["expected"], h["sd"]) == (
        pytest.approx(311.177, abs=1e-3),
        pytest.approx(7.79378, abs=1e-5),
    )
    assert h["renewal"]["sd"] == pytest.approx(7.79340, abs=1e-5)
    assert h["steps"] == 9166 and h["p_at_least"]["p"] == pytest.approx(0.932083, abs=1e-6)
    assert h["first_product_time"] == pytest.approx(13.0492, abs=1e-4)
    shown = [shares[k] for k in ("setup", "troubleshooting", "productive", "wasted")]
    assert shown == pytest.approx([0.00678, 0.02711, 0.94835, 0.01776], abs=1e-5)
    assert agents["R1.arm"]["busy"] == pytest.approx(0.6837, abs=1e-4)
    assert agents["H1"]["busy"] == pytest.approx(0.7388, abs=1e-4)
    assert result["oee"]["performance"] == 1.0
    thesis_run = run_cli("evaluate", spec, "-q", "--horizon", "1h", "-f", "json")
    assert thesis_run.returncode == 0
    thesis = json.loads(thesis_run.stdout)["results"][0]["horizon"]
    assert thesis["expected"] != result["horizon"]["expected"]


def test_a_chain_too_large_is_refused_with_what_to_do() -> None:
    done = run_cli(
        "evaluate", str(SPECS / "hrc-direct.yaml"), "-q", "--semantics", "concurrent",
        "--max-states", "10", "--shares",
    )  # fmt: skip
    assert done.returncode != 0 and "Traceback" not in done.stderr
    assert "exact chain" in done.stderr and "--semantics thesis" in done.stderr


def test_a_shift_of_a_two_lane_plan_takes_the_renewal_limit_by_work() -> None:
    from collabassess.engine.check import load_spec
    from collabassess.engine.concurrent import EvaluationOptions
    from collabassess.engine.decision import DecisionRequest, variant_decision
    from collabassess.engine.evaluate import evaluate_spec

    spec = load_spec(SPECS / "hrc-direct.yaml")
    evaluation = evaluate_spec(spec, options=EvaluationOptions(semantics="concurrent"))
    shift = variant_decision(spec.model, evaluation.plans[0], 0, DecisionRequest(horizon=28800.0))
    assert shift.horizon is not None
    assert shift.horizon.method.startswith("renewal limit (CLT): uniformisation would take about")
    assert shift.horizon.expected == pytest.approx(28800 * evaluation.plans[0].apr[0], rel=1e-3)


def test_a_chain_too_large_simulates_the_shift_and_agrees_with_the_exact_one() -> None:
    """hrc-direct, 1 h from cold, its chain refused at 10 states: the simulated shifts
    against the exact figures of the worked example (test above) within 4 standard errors."""
    done = run_cli(
        "evaluate", str(SPECS / "hrc-direct.yaml"), "-q", "--semantics", "concurrent",
        "--max-states", "10", "--horizon", "1h", "--target", "300", "-f", "json",
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    h = json.loads(done.stdout)["results"][0]["horizon"]
    shifts = 4000
    assert h["method"].startswith(f"Monte Carlo: {shifts:,} simulated shifts")
    exact_mean, exact_sd, exact_p = 311.177, 7.79378, 0.932083
    assert abs(h["expected"] - exact_mean) < 4 * exact_sd / math.sqrt(shifts)
    # The sd of a sample sd is about sd / sqrt(2 n).
    assert abs(h["sd"] - exact_sd) < 4 * exact_sd / math.sqrt(2 * shifts)
    assert abs(h["p_at_least"]["p"] - exact_p) < 4 * math.sqrt(exact_p * (1 - exact_p) / shifts)
    # About 1.2 million simulated cycles: their mean is known to well under 1 %.
    assert h["first_product_time"] == pytest.approx(13.0492, rel=0.01)
    assert h["renewal"]["sd"] == pytest.approx(7.79340, rel=0.02)
    assert h["renewal"]["expected"] == pytest.approx(exact_mean, rel=0.01)
    assert h["steps"] == 0


def test_simulated_cycles_have_the_exact_chains_mean() -> None:
    """The mean product cycle of the simulation is 1 / APR of the exact chain (TWO_LANES)."""
    from collabassess.markov.montecarlo import simulate_cycles

    _, solution = _solved(TWO_LANES)
    timed = TimedNetwork(
        TWO_LANES.actions,
        TWO_LANES.predecessors,
        np.asarray(TWO_LANES.time),
        np.array(
            [
                p.cv() if t > 0 else 0.0
                for p, t in zip(TWO_LANES.phase_types, TWO_LANES.time, strict=True)
            ]
        ),
        np.asarray(TWO_LANES.success),
        np.asarray(TWO_LANES.detection),
        TWO_LANES.setup_time,
        TWO_LANES.troubleshooting_time,
    )
    cycles = simulate_cycles(timed, 200_000, np.random.default_rng(7))
    se = cycles.std() / math.sqrt(cycles.size)
    assert abs(cycles.mean() - 1 / solution.apr) < 4 * se


def test_a_steady_start_on_a_chain_too_large_is_refused_with_what_to_do() -> None:
    done = run_cli(
        "evaluate", str(SPECS / "hrc-direct.yaml"), "-q", "--semantics", "concurrent",
        "--max-states", "10", "--horizon", "1h", "--from", "steady",
    )  # fmt: skip
    assert done.returncode != 0 and "Traceback" not in done.stderr
    assert "steady start" in done.stderr and "from a cold start it is simulated" in done.stderr


def test_deterministic_times_simulate_the_shift_and_refuse_shares_with_the_reason(
    tmp_path: Path,
) -> None:
    """Fixed times have no phase-type fit: the APR is exact by parts, the shift is
    simulated (its mean near T x APR), and time shares are refused naming the cv 0,
    not with advice to estimate the APR by Monte Carlo."""
    import yaml

    from tests.test_sensitivity import _tied_lanes

    path = tmp_path / "fixed.yaml"
    path.write_text(yaml.safe_dump(_tied_lanes(3.0)))
    common = ("evaluate", str(path), "-q", "--semantics", "concurrent", "--horizon", "1h")
    shift = run_cli(*common, "-f", "json")
    assert shift.returncode == 0, shift.stderr
    result = json.loads(shift.stdout)["results"][0]
    h = result["horizon"]
    assert "'L_Pick' has a deterministic time, which the chain cannot hold" in h["method"]
    assert h["expected"] == pytest.approx(3600 * result["apr"], rel=1e-2)
    refused = run_cli(*common, "--shares")
    assert refused.returncode == 2 and "Traceback" not in refused.stderr
    assert "cannot hold the cv 0 (a deterministic time) of 'L_Pick'" in refused.stderr
    assert "--semantics thesis" in refused.stderr and "estimate the APR" not in refused.stderr


@settings(max_examples=12, deadline=None)
@given(seed=st.integers(0, 10_000), seconds=st.sampled_from([3.0, 12.0, 40.0]))
def test_sparse_steps_give_the_dense_powering_s_count_distribution(
    seed: int, seconds: float
) -> None:
    """The same P(N(T) = n) two ways: one sparse step at a time (the concurrent chains of
    many states) and binary powering of dense matrix polynomials."""
    from collabassess.markov.transient import (
        _count_guess,
        _count_probabilities,
        _poisson_window,
        _stepped_probabilities,
    )

    chain, solution = _solved(random_network(np.random.default_rng(seed)))
    counting = concurrent_counting_chain(chain)
    assume(counting.state_count <= 80)  # the dense powering's s^3 products stay quick
    step = counting.uniformised()
    _, right, _, _ = _poisson_window(step.rate * seconds, 1e-12)
    guess = _count_guess(chain_renewal_moments(counting, solution.stationary), seconds, right + 1)
    begin = np.eye(counting.state_count)[counting.cold]
    sparse = _stepped_probabilities(step, begin, seconds, 1e-12, guess, right + 1)
    dense = _count_probabilities(step, begin, seconds, 1e-12, guess, right + 1)
    assert len(sparse.probabilities) == len(dense.probabilities)
    np.testing.assert_allclose(sparse.probabilities, dense.probabilities, rtol=0, atol=1e-12)
    assert sparse.probabilities.sum() == pytest.approx(1.0, abs=1e-9)


TWO_ROBOTS_JOINT_CHECK: dict[str, Any] = {
    "version": 1,
    "task": {"name": "two-robot-joint-check"},
    "agents": {"R1": {"type": "robot", "manipulators": ["arm"]},
               "R2": {"type": "robot", "manipulators": ["arm"]}},
    "actions": {
        "setup": {"kind": "setup", "time": 2.0}, "fix": {"kind": "troubleshooting", "time": 9.0},
        "P1": {"time": 3.0, "cv": 0.5},
        "C1": {"time": 1.0, "success": 0.9, "detection": True, "cv": 1.0},
        "P2": {"time": 2.5, "cv": 0.7},
        "J": {"time": 1.5, "success": 0.85, "detection": True, "cv": 0.3},
        "Q1": {"time": 2.0, "cv": 1.5}, "Q2": {"time": 1.2, "cv": 0.4},
        "C2": {"time": 0.8, "success": 0.93, "detection": True, "cv": 0.8},
        "Z2": {"time": 0.7, "cv": 0.6},
    },
    "task_plans": {"cell": {"agents": ["R1", "R2"], "lanes": {
        "R1": ["P1", "C1", "J", "Q1"], "R2": ["P2", "J", "Q2", "C2", "Z2"]}}},
}  # fmt: skip


def test_a_two_lane_chain_of_tens_of_states_is_exact_for_an_hour() -> None:
    """75 states, 230 nonzero entries a step (two robots, a joint check): stepped
    sparsely, 10 minutes and an hour are uniformised, not left to the renewal limit,
    whose sd is 0.86 % off at 10 minutes (the figures docs/model.md quotes)."""
    from collabassess.api import from_dict
    from collabassess.engine.concurrent import EvaluationOptions, solve_variant
    from collabassess.engine.evaluate import evaluate_spec, variant_network
    from collabassess.markov.transient import chain_transitions, stepped

    spec = from_dict(TWO_ROBOTS_JOINT_CHECK)
    plan = evaluate_spec(spec, options=EvaluationOptions(semantics="concurrent")).plans[0]
    group, k = plan.group_of(0)
    solved = solve_variant(variant_network(plan, group, k, spec.model))
    counting = concurrent_counting_chain(solved.chain)
    assert (counting.state_count, chain_transitions(counting)) == (75, 230)
    pi = solved.solution.stationary
    moments = chain_renewal_moments(counting, pi)
    for seconds in (600.0, 3600.0):
        assert stepped(counting, seconds, moments, 1e-12)
        h = chain_parts_in_horizon(counting, pi, seconds, "cold", 35)
        assert h.method.startswith("uniformisation"), h.method
    exact = chain_parts_in_horizon(counting, pi, 600.0, "cold", 35)
    renewal = chain_parts_in_horizon(counting, pi, 600.0, "cold", 35, method="renewal")
    assert round(100 * (renewal.sd / exact.sd - 1), 2) == 0.86
    assert renewal.expected == pytest.approx(exact.expected, rel=1e-9)
    shift = chain_parts_in_horizon(counting, pi, 28800.0, "cold", 35)
    assert shift.method.startswith(
        "renewal limit (CLT; P(N >= n) its normal tail, the count's skewness left out)"
    )
    untargeted = chain_parts_in_horizon(counting, pi, 28800.0, "cold")
    assert untargeted.method.startswith("renewal limit (CLT):")


def test_a_sparse_chain_whose_dense_powering_is_cheaper_is_powered() -> None:
    """20 states in a cycle, 19 fast phases (200/s) and one slow state (0.02/s): the
    uniformisation rate makes R huge, where the dense window costs less than R sparse
    steps, so the chain is powered densely and stays exact."""
    from scipy import sparse

    from collabassess.markov.transient import CountingChain, stepped

    n = 20
    rates = np.full(n, 200.0)
    rates[0] = 0.02
    others = sparse.lil_matrix((n, n))
    products = sparse.lil_matrix((n, n))
    for i in range(n - 1):
        others[i, i + 1] = rates[i]
    products[n - 1, 0] = rates[n - 1]  # the product completes the cycle
    counting = CountingChain(sparse.csr_matrix(others), sparse.csr_matrix(products), 0)
    pi = (1 / rates) / (1 / rates).sum()
    moments = chain_renewal_moments(counting, pi)
    assert not stepped(counting, 600.0, moments, 1e-12)
    h = chain_parts_in_horizon(counting, pi, 600.0, "cold", 10)
    assert h.method.startswith("uniformisation"), h.method
    assert h.expected == pytest.approx(600 / (1 / rates).sum(), rel=0.05)


def test_gamma_times_simulate_the_shift_and_refuse_shares_of_another_distribution() -> None:
    """The APR of --distribution gamma follows gamma times: the shift is simulated with
    them (its mean near T x APR), and no phase-type chain answers the time shares."""
    common = ("evaluate", str(SPECS / "hrc-direct.yaml"), "-q", "--semantics", "concurrent",
              "--distribution", "gamma")  # fmt: skip
    shift = run_cli(*common, "--horizon", "1h", "-f", "json")
    assert shift.returncode == 0, shift.stderr
    result = json.loads(shift.stdout)["results"][0]
    assert "gamma times, which the chain cannot hold" in result["horizon"]["method"]
    assert result["horizon"]["expected"] == pytest.approx(3600 * result["apr"], rel=0.02)
    refused = run_cli(*common, "--shares")
    assert refused.returncode == 2 and "Traceback" not in refused.stderr
    assert "not the gamma ones the APR used" in refused.stderr


SPREAD_SETUP = {
    "version": 1,
    "task": {"name": "shift"},
    "agents": {"R": {"type": "robot", "manipulators": ["a", "b"]}},
    "actions": {
        "setup": {"kind": "setup", "time": 10, "cv": 0.5},
        "fix": {"kind": "troubleshooting", "time": 60, "cv": 0.5},
        "a1": {"time": 2, "cv": 0.5},
        "b1": {"time": 1.5, "success": 0.7, "detection": True, "cv": 0.5},
        "c": {"time": 1, "cv": 0.5},
    },
    "task_plans": {"p": {"agent": "R", "lanes": {"a": ["a1", "c"], "b": ["b1", "c"]}}},
}


def test_the_horizon_holds_setup_and_troubleshooting_at_their_own_cv() -> None:
    """Against 20,000 simulated shifts whose setup and troubleshooting times have cv 0.5.

    The chain held both in one exponential state each, right for the APR and the
    shares but not for the count: sd 20.90 against the shifts' 18.07, E[N] 107.42
    against 106.98 (five standard errors off).  With their two-moment Coxian fits
    in place of those states the exact answer agrees.
    """
    from collabassess.api import from_dict
    from collabassess.engine.concurrent import EvaluationOptions
    from collabassess.engine.decision import DecisionRequest, variant_decision
    from collabassess.engine.evaluate import evaluate_spec, variant_network
    from collabassess.markov.montecarlo import simulate_shifts

    spec = from_dict(SPREAD_SETUP)
    plan = evaluate_spec(spec, options=EvaluationOptions(semantics="concurrent")).plans[0]
    decision = variant_decision(spec.model, plan, 0, DecisionRequest(horizon=3600.0, target=105))
    h = decision.horizon
    assert h is not None and h.method.startswith("uniformisation")
    group, k = plan.group_of(0)
    net = variant_network(plan, group, k, spec.model)
    assert (net.setup_cv, net.troubleshooting_cv) == (0.5, 0.5)
    counts, _ = simulate_shifts(net, 3600.0, 20_000, np.random.default_rng(5), "phase-type")
    se = counts.std(ddof=1) / np.sqrt(len(counts))
    assert abs(h.expected - counts.mean()) < 4 * se
    assert h.sd == pytest.approx(counts.std(ddof=1), rel=0.03)
    share = float(np.mean(counts >= 105))
    assert h.p_at_least is not None
    assert abs(h.p_at_least - share) < 4 * np.sqrt(share * (1 - share) / len(counts))
    # From the steady state (the setup state's mass split over its phases by their
    # occupancy) the expected count is exactly T times the APR.
    steady = variant_decision(
        spec.model, plan, 0, DecisionRequest(horizon=3600.0, start="steady")
    ).horizon
    assert steady is not None
    assert steady.expected / 3600.0 == pytest.approx(float(plan.apr[0]), rel=1e-10)


def test_a_setup_too_narrow_for_the_chain_is_simulated(tmp_path: Path) -> None:
    """cv 0.01 needs 10,000 phases, more than --max-states 500 allows: the shifts are simulated."""
    import copy

    import yaml

    data = copy.deepcopy(SPREAD_SETUP)
    data["actions"]["setup"]["cv"] = 0.01
    spec = tmp_path / "narrow.yaml"
    spec.write_text(yaml.safe_dump(data))
    args = ["evaluate", str(spec), "--semantics", "concurrent", "--horizon", "1h"]
    done = run_cli(*args, "--max-states", "500", "-f", "json", "-q")
    assert done.returncode == 0, done.stderr
    method = json.loads(done.stdout)["results"][0]["horizon"]["method"]
    assert method.startswith("Monte Carlo") and "too narrow for the chain" in method


def test_a_zero_time_check_at_the_start_wastes_no_time_by_hand() -> None:
    """Lanes [z, a, c, d] and [b], z a zero-time check (0.9), c a check (0.8), cv 1.

    Per attempt: z fails at once (0.1, no time); else a and b run, c fails
    after a + c (0.9 x 0.2 x 3 s = 0.54 s wasted); else the attempt lasts
    E[max(a + c + d, b)] = 3.5 + 3 (0.6 x 0.75 x 6/7) s, productive
    0.72 x that.  Each of the 0.28 failures costs tR 20 + t0 10.  The failure
    at the start of the attempt after a product was counted as the producing
    attempt's: wasted 7.12 % and shares summing to 1.027.
    """
    from fractions import Fraction as F

    net = network_from_lists(
        ["z", "a", "c", "b", "d"], [(), (0,), (1,), (), (2,)],
        [0.0, 2.0, 1.0, 3.0, 0.5], [0.9, 1.0, 0.8, 1.0, 1.0], [True, False, True, False, False],
        [1.0] * 5, 10.0, 20.0,
    )  # fmt: skip
    chain = build_chain(net)
    solution = solve_chain(chain)
    shares = concurrent_time_shares(chain, solution.stationary)
    makespan = F(7, 2) + 3 * F(3, 5) * F(3, 4) * F(6, 7)
    productive, wasted = F(72, 100) * makespan, F(9, 10) * F(2, 10) * 3
    failures = 1 - F(72, 100)
    cycle = productive + wasted + failures * 30
    expected = {
        "setup": failures * 10 / cycle,
        "troubleshooting": failures * 20 / cycle,
        "productive": productive / cycle,
        "wasted": wasted / cycle,
    }
    for key, value in expected.items():
        assert getattr(shares, key) == pytest.approx(float(value), rel=1e-10), key
    assert solution.apr == pytest.approx(float(F(72, 100) / cycle), rel=1e-10)


def test_time_shares_sum_to_one_on_random_networks() -> None:
    """Zero-time checks at the start of an attempt among them (the case that broke it)."""
    rng = np.random.default_rng(2027)
    starting_checks = 0
    for _ in range(150):
        net = random_network(rng)
        columns = (net.predecessors, net.time, net.detection, net.success)
        starting_checks += any(
            not p and t == 0 and d and r < 1 for p, t, d, r in zip(*columns, strict=True)
        )
        chain = build_chain(net)
        shares = concurrent_time_shares(chain, solve_chain(chain).stationary)
        total = shares.setup + shares.troubleshooting + shares.productive + shares.wasted
        assert total == pytest.approx(1.0, abs=1e-9)
        assert min(shares.productive, shares.wasted) >= -1e-12
    assert starting_checks >= 10
