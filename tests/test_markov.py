"""CTMC: closed form vs explicit solve vs Monte Carlo, and the edge cases."""

from __future__ import annotations

import numpy as np
import pytest

from collabassess.markov.chain import (
    ChainError,
    ChainParameters,
    apr_closed_form,
    apr_from_stationary,
    attempt_time,
    generator,
    stationary_closed_form,
    stationary_explicit,
)


def random_chain(rng: np.random.Generator) -> ChainParameters:
    m = int(rng.integers(1, 40))
    tau = 10 ** rng.uniform(-2, 2, m)
    r = rng.uniform(0.0, 1.0, m)
    if rng.random() < 0.25:
        r[rng.integers(m)] = 0.0
    if rng.random() < 0.25:
        r[:] = 1.0
    return ChainParameters.of(tau, r, rng.uniform(0.05, 20), rng.uniform(0.05, 20))


def test_closed_form_matches_explicit_solve_on_random_chains() -> None:
    rng = np.random.default_rng(20261214)
    for _ in range(500):
        p = random_chain(rng)
        q = generator(p)
        assert np.allclose(q.sum(axis=1), 0.0, atol=1e-12)
        pi = stationary_explicit(q)
        closed = stationary_closed_form(p)
        assert pi.sum() == pytest.approx(1.0, abs=1e-14)
        assert np.allclose(pi @ q, 0.0, atol=1e-12 * np.abs(q).max())
        nonzero = closed > 0
        assert np.all(pi[~nonzero] == 0.0)
        assert np.max(np.abs(pi[nonzero] - closed[nonzero]) / closed[nonzero]) <= 1e-12
        apr_explicit = apr_from_stationary(pi, p)
        apr = float(apr_closed_form(p.tau, p.r, p.setup_time, p.troubleshooting_time))
        if apr == 0.0:
            assert apr_explicit == 0.0
        else:
            assert abs(apr_explicit - apr) / apr <= 1e-12


def test_explicit_solve_agrees_with_plain_least_squares() -> None:
    # A third, textbook route: solve [Q^T; 1] pi = [0; 1] by least squares.
    rng = np.random.default_rng(7)
    for _ in range(100):
        p = ChainParameters.of(rng.uniform(0.5, 10, 6), rng.uniform(0.5, 1, 6), 0.5, 5.0)
        q = generator(p)
        a = np.vstack([q.T, np.ones(len(q))])
        b = np.zeros(len(q) + 1)
        b[-1] = 1.0
        lstsq = np.linalg.lstsq(a, b, rcond=None)[0]
        assert np.allclose(stationary_explicit(q), lstsq, rtol=1e-10, atol=1e-14)


def test_single_subplan_is_r_over_tau() -> None:
    p = ChainParameters.of([4.0], [0.8], 0.5, 5.0)
    assert float(apr_closed_form(p.tau, p.r, 0.5, 5.0)) == pytest.approx(0.2, rel=1e-15)
    pi = stationary_explicit(generator(p))
    assert pi.tolist() == [0.0, 1.0, 0.0]
    assert apr_from_stationary(pi, p) == pytest.approx(0.2, rel=1e-15)


def test_all_success_is_one_over_total_time() -> None:
    tau = np.array([1.5, 2.5, 3.0])
    assert float(apr_closed_form(tau, np.ones(3), 0.5, 5.0)) == pytest.approx(1 / 7.0)


def test_zero_success_gives_zero_apr_and_unreachable_states() -> None:
    p = ChainParameters.of([1.0, 2.0, 3.0], [1.0, 0.0, 1.0], 0.5, 5.0)
    pi = stationary_explicit(generator(p))
    assert pi[3] == 0.0 and apr_from_stationary(pi, p) == 0.0
    assert float(apr_closed_form(p.tau, p.r, 0.5, 5.0)) == 0.0


def test_hand_computed_two_subplans() -> None:
    # E = 2 + 0.5 * 3 + 0.5 * (5 + 0.5) = 6.25; APR = 0.5 * 1 / 6.25
    assert float(apr_closed_form([2.0, 3.0], [0.5, 1.0], 0.5, 5.0)) == pytest.approx(0.08)


def test_vectorised_matches_scalar() -> None:
    rng = np.random.default_rng(3)
    tau = rng.uniform(0.1, 5, (50, 7))
    r = rng.uniform(0.2, 1, (50, 7))
    batch = apr_closed_form(tau, r, 0.5, 5.0)
    for i in range(50):
        assert batch[i] == float(apr_closed_form(tau[i], r[i], 0.5, 5.0))


@pytest.mark.parametrize(
    ("tau", "r", "t0", "tr", "fragment"),
    [
        ([0.0, 1.0], [1.0, 1.0], 0.5, 5.0, "sub-plan time"),
        ([1.0], [1.5], 0.5, 5.0, "success rate"),
        ([1.0], [1.0], 0.0, 5.0, "setup time"),
        ([1.0], [1.0], 0.5, float("nan"), "troubleshooting time"),
        ([], [], 0.5, 5.0, "at least one"),
    ],
)
def test_bad_parameters_are_named(tau, r, t0, tr, fragment) -> None:
    with pytest.raises(ChainError, match=fragment):
        ChainParameters.of(tau, r, t0, tr)


@pytest.mark.slow
def test_monte_carlo_throughput_matches_apr() -> None:
    """Simulate the chain's jump process directly and count products per second."""
    rng = np.random.default_rng(11)
    tau = np.array([3.1, 5.3, 6.8, 1.8])
    r = np.array([0.97, 0.95, 0.85, 1.0])
    t0, t_r = 0.5, 5.0
    apr = float(apr_closed_form(tau, r, t0, t_r))
    attempts = 400_000
    # One attempt: run sub-plans until the first failure; each sojourn is exponential.
    sojourn = rng.exponential(tau, size=(attempts, len(tau)))
    success = rng.random((attempts, len(tau) - 1)) < r[:-1]
    reached = np.concatenate(
        [np.ones((attempts, 1), bool), np.cumprod(success, axis=1).astype(bool)], axis=1
    )
    finished = reached[:, -1]
    time = (sojourn * reached).sum(axis=1)
    time[~finished] += rng.exponential(t_r, (~finished).sum()) + rng.exponential(
        t0, (~finished).sum()
    )
    products = finished & (rng.random(attempts) < r[-1])
    estimate = products.sum() / time.sum()
    # Ratio estimator standard error by the delta method.
    per = products - estimate * time
    se = per.std(ddof=1) * np.sqrt(attempts) / time.sum()
    assert abs(estimate - apr) < 4 * se


def test_near_certain_success_keeps_relative_precision() -> None:
    """With every r within 1e-13 of 1, the failure branch (1 - P_m ~ 5e-12) is still exact
    to many digits: checked against exact rational arithmetic."""
    from fractions import Fraction

    m = 50
    tau = np.linspace(0.5, 3.0, m)
    r = np.full(m, 1.0 - 1e-13)
    t0, t_r = 0.5, 5.0
    fr = [Fraction(float(v)) for v in r]
    ft = [Fraction(float(v)) for v in tau]
    reach = [Fraction(1)]
    for v in fr[:-1]:
        reach.append(reach[-1] * v)
    failure = 1 - reach[-1]
    attempt = sum(p * t for p, t in zip(reach, ft, strict=True)) + failure * Fraction(t_r + t0)
    exact_apr = reach[-1] * fr[-1] / attempt
    exact_pi0 = failure * Fraction(t0) / attempt
    p = ChainParameters.of(tau, r, t0, t_r)
    assert float(apr_closed_form(tau, r, t0, t_r)) == pytest.approx(float(exact_apr), rel=1e-14)
    # abs=0: pi_0 is about 5e-13, below pytest.approx's default absolute tolerance.
    assert stationary_closed_form(p)[0] == pytest.approx(float(exact_pi0), rel=1e-10, abs=0)
    assert stationary_explicit(generator(p))[0] == pytest.approx(float(exact_pi0), rel=1e-10, abs=0)


def test_generator_of_three_sub_plans_by_hand() -> None:
    """tau = (2, 4, 5), r = (1/2, 3/4, 1/5), t0 = 1, tR = 8 (rates in 1/s)."""
    params = ChainParameters.of([2.0, 4.0, 5.0], [0.5, 0.75, 0.2], 1.0, 8.0)
    expected = np.array(
        [
            # S0     S1     S2      S3      S4 (troubleshooting)
            [-1.0, 1.0, 0.0, 0.0, 0.0],
            [0.0, -0.5, 0.25, 0.0, 0.25],
            [0.0, 0.0, -0.25, 0.1875, 0.0625],
            [0.0, 0.2, 0.0, -0.2, 0.0],  # S3 -> S1 whatever r_3 (the product leaves)
            [0.125, 0.0, 0.0, 0.0, -0.125],
        ]
    )
    assert generator(params).tolist() == expected.tolist()
    assert params.states == ["S0", "S1", "S2", "S3", "S4"]
    # Renewal cycle: E = 2 + (1/2) 4 + (3/8) 5 + (5/8)(8 + 1) = 11.5; APR = (3/8)(1/5) / E.
    pi = stationary_explicit(generator(params))
    occupancy = np.array([5 / 8 * 1, 2, 0.5 * 4, 3 / 8 * 5, 5 / 8 * 8]) / 11.5
    assert pi == pytest.approx(occupancy, rel=1e-14)
    assert stationary_closed_form(params) == pytest.approx(occupancy, rel=1e-14)
    assert float(apr_closed_form(params.tau, params.r, 1.0, 8.0)) == pytest.approx(
        3 / 40 / 11.5, rel=1e-15
    )
    assert apr_from_stationary(pi, params) == pytest.approx(3 / 40 / 11.5, rel=1e-14)
    assert float(attempt_time(params.tau, params.r, 1.0, 8.0)) == pytest.approx(11.5, rel=1e-15)


def test_one_sub_plan_is_absorbing_in_q() -> None:
    """m = 1: S1 -> S1 is a self-loop, so S0 and S2 are transient and pi = (0, 1, 0)."""
    params = ChainParameters.of([4.0], [0.5], 1.0, 8.0)
    assert generator(params).tolist() == [[-1.0, 1.0, 0.0], [0.0, 0.0, 0.0], [0.125, 0.0, -0.125]]
    assert stationary_explicit(generator(params)).tolist() == [0.0, 1.0, 0.0]
    assert stationary_closed_form(params).tolist() == [0.0, 1.0, 0.0]


def test_failure_probability_far_from_certainty() -> None:
    """r = (1/2, 1/2, x): 3/4 of the attempts fail before SP3 (the digits near
    certainty are pinned against rationals in tests/test_edge_cases.py)."""
    # Far from certainty the plain 1 - P_m is used: r = (1/2, 1/2, x): 3/4 fail before SP3.
    assert float(attempt_time(np.ones(3), np.array([0.5, 0.5, 0.9]), 1.0, 3.0)) == 1.75 + 3.0


@pytest.mark.parametrize(
    ("tau", "r", "t0", "tr", "fragment"),
    [
        ([1.0, 2.0], [1.0], 0.5, 5.0, "same shape, got \\(2,\\) and \\(1,\\)"),
        ([1.0, float("inf")], [1.0, 1.0], 0.5, 5.0, "finite and > 0 s"),
        ([1.0, -1.0], [1.0, 1.0], 0.5, 5.0, "got min -1.0"),
        ([1e-320], [1.0], 0.5, 5.0, "rate 1/t overflows"),
        ([1.0], [-0.1], 0.5, 5.0, "success rate must lie in \\[0, 1\\]"),
        ([1.0], [1.0], -1.0, 5.0, "setup time t0 must be finite and > 0 s, got -1.0"),
        ([1.0], [1.0], float("inf"), 5.0, "setup time t0"),
        ([1.0], [1.0], 0.5, 0.0, "troubleshooting time tR must be finite and > 0 s, got 0.0"),
    ],
)
def test_every_bad_parameter_is_named(tau, r, t0, tr, fragment) -> None:
    with pytest.raises(ChainError, match=fragment):
        ChainParameters.of(tau, r, t0, tr)


def test_boundary_parameters_are_accepted() -> None:
    params = ChainParameters.of([1e-300, 1.0], [0.0, 1.0], 1e-9, 1e9)
    assert params.r.tolist() == [0.0, 1.0] and params.setup_time == 1e-9
    assert params.tau.dtype == np.float64 and params.r.dtype == np.float64
    integers = ChainParameters.of([1, 2], [1, 1], 1, 2)
    assert integers.tau.dtype == np.float64 and isinstance(integers.setup_time, float)


def test_explicit_solve_refuses_what_is_not_a_unichain_generator() -> None:
    from collabassess.markov.chain import EXPLICIT_SOLVE_MAX_STATES

    with pytest.raises(ChainError, match="must be square"):
        stationary_explicit(np.zeros((2, 3)))
    with pytest.raises(ChainError, match="off-diagonal rates of Q must be >= 0"):
        stationary_explicit(np.array([[1.0, -1.0], [1.0, -1.0]]))
    with pytest.raises(ChainError, match="has 2 closed classes"):
        stationary_explicit(np.zeros((2, 2)))
    n = EXPLICIT_SOLVE_MAX_STATES
    assert n == 2000
    with pytest.raises(ChainError, match="limited to 2000 states \\(got 2001\\)"):
        stationary_explicit(np.zeros((n + 1, n + 1)))
    # Exactly at the limit: 2000 states, of which 1998 drain into a two-state recurrent class
    # (GTH on the whole 2000-state class costs n^3/3 updates: 18 s, for no more coverage).
    drain = np.zeros((n, n))
    drain[2:, 0] = 1.0
    drain[0, 1], drain[1, 0] = 2.0, 3.0
    expected = np.zeros(n)
    expected[:2] = [0.6, 0.4]
    assert stationary_explicit(drain) == pytest.approx(expected, rel=1e-15, abs=0)
    ring = np.roll(np.eye(300), 1, axis=1) - np.eye(300)  # 300 states in a cycle, equal rates
    assert stationary_explicit(ring) == pytest.approx(np.full(300, 1 / 300), rel=1e-12)


def test_state_meanings() -> None:
    from collabassess.markov.chain import state_meanings

    assert state_meanings(["SP1", "SP2"]) == [
        "setup",
        "executing SP1",
        "executing SP2",
        "troubleshooting",
    ]


def test_closed_forms_broadcast_over_variants() -> None:
    from collabassess.markov.chain import stationary_closed_form_batch

    tau = np.array([[2.0, 4.0, 5.0], [1.0, 1.0, 1.0]])
    r = np.array([[0.5, 0.75, 0.2], [1.0, 1.0, 1.0]])
    pi = stationary_closed_form_batch(tau, r, np.array([1.0, 2.0]), 8.0)
    assert pi.shape == (2, 5)
    assert pi[0] == pytest.approx(np.array([5 / 8, 2, 2, 15 / 8, 5]) / 11.5, rel=1e-14)
    assert pi[1].tolist() == [0.0, 1 / 3, 1 / 3, 1 / 3, 0.0]
    aprs = apr_closed_form(tau, r, np.array([1.0, 2.0]), np.array([8.0, 8.0]))
    assert aprs == pytest.approx([3 / 40 / 11.5, 1 / 3], rel=1e-15)


def test_a_scalar_is_not_a_list_of_sub_plan_times() -> None:
    with pytest.raises(ChainError, match=r"at least one sub-plan time, got shape \(\)"):
        ChainParameters.of(1.0, 1.0, 0.5, 5.0)
    with pytest.raises(ChainError, match=r"got shape \(0,\)"):
        ChainParameters.of([], [], 0.5, 5.0)


def test_transient_states_get_exactly_zero() -> None:
    """S0 -> S1 <-> S2, S3 -> S0: only {S1, S2} is recurrent; pi = (0, 2/3, 1/3, 0)."""
    q = np.array(
        [
            [-1.0, 1.0, 0.0, 0.0],
            [0.0, -1.0, 1.0, 0.0],
            [0.0, 2.0, -2.0, 0.0],
            [0.5, 0.0, 0.0, -0.5],
        ]
    )
    pi = stationary_explicit(q)
    assert pi[0] == 0.0 and pi[3] == 0.0
    assert pi[1:3] == pytest.approx([2 / 3, 1 / 3], rel=1e-15)


@pytest.mark.parametrize("dtype", [np.float32, np.int64, np.longdouble])
def test_attempt_time_is_float64_whatever_the_times_dtype(dtype: type) -> None:
    # Times given as float32, integers or long doubles are read as float64: the same figure.
    tau, r = np.array([4, 1, 3]), np.array([0.8, 0.5, 1.0])
    expected = attempt_time(tau.astype(np.float64), r, 1.0, 10.0)
    got = attempt_time(tau.astype(dtype), r, 1.0, 10.0)
    assert got.dtype == np.float64 and got == expected
