"""The exact two-moment phase-type fit against independent oracles: the target moments,
the matrix exponential of the sub-generator, the Erlang mixture and hyperexponential CDFs."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from collabassess.exception import ChainError
from collabassess.markov.phasetype import (
    INSTANT,
    Coxian,
    fit_many,
    fit_two_moments,
    phases_needed,
)

means = st.floats(1e-3, 1e3)
cvs = st.floats(0.02, 5.0)


def _cdf_by_expm(fit: Coxian, t: float) -> float:
    """F(t) = 1 - alpha exp(T t) 1 with alpha = e_0 (the oracle for every closed form)."""
    from scipy.linalg import expm

    return float(1.0 - expm(fit.subgenerator() * t)[0].sum())


def _erlang_cdf(k: int, rate: float, t: float) -> float:
    from scipy.stats import gamma

    return float(gamma.cdf(t, a=k, scale=1.0 / rate))


@settings(max_examples=300, deadline=None)
@given(means, cvs)
def test_the_fit_has_exactly_the_target_mean_and_variance(mean: float, cv: float) -> None:
    fit = fit_two_moments(mean, cv)
    assert fit.mean() == pytest.approx(mean, rel=1e-12)
    assert fit.variance() == pytest.approx((cv * mean) ** 2, rel=1e-12)
    assert fit.phase_count == phases_needed(cv)


@settings(max_examples=60, deadline=None)
@given(st.floats(0.1, 10.0), st.floats(0.05, 5.0))
def test_moments_by_recursion_equal_the_matrix_formula(mean: float, cv: float) -> None:
    # E[X^k] = k! alpha (-T)^-k 1: an independent formula for the same numbers.
    fit = fit_two_moments(mean, cv)
    inverse = np.linalg.inv(-fit.subgenerator())
    power = np.eye(fit.phase_count)
    for k, moment in enumerate(fit.moments(3), start=1):
        power = power @ inverse
        assert moment == pytest.approx(math.factorial(k) * power[0].sum(), rel=1e-9)
    first, second = fit.moments(2)
    assert second - first**2 == pytest.approx(fit.variance(), rel=1e-9)


@pytest.mark.parametrize("cv", [0.3, 0.45, 0.81, 0.82, 0.9])
def test_a_cv_below_1_is_the_tijms_mixture_of_two_erlangs(cv: float) -> None:
    mean = 2.5
    fit = fit_two_moments(mean, cv)
    k = math.ceil(1 / cv**2)
    p = (k * cv**2 - math.sqrt(k * (1 + cv**2) - k**2 * cv**2)) / (1 + cv**2)
    mu = (k - p) / mean
    assert 0 < p < 1 and fit.phase_count == k
    np.testing.assert_allclose(fit.rates, mu, rtol=1e-14)
    for t in np.linspace(0.05, 4 * mean, 25):
        mixture = p * _erlang_cdf(k - 1, mu, t) + (1 - p) * _erlang_cdf(k, mu, t)
        assert _cdf_by_expm(fit, t) == pytest.approx(mixture, abs=1e-12)


@pytest.mark.parametrize(("cv", "k"), [(0.5, 4), (1 / math.sqrt(3), 3), (0.2, 25), (1.0, 1)])
def test_an_integer_inverse_square_cv_gives_plain_erlang(cv: float, k: int) -> None:
    fit = fit_two_moments(3.0, cv)
    assert fit.phase_count == k and np.all(fit.continue_probability == 1.0)
    np.testing.assert_allclose(fit.rates, k / 3.0, rtol=1e-14)


@pytest.mark.parametrize("cv", [1.0 + 1e-9, 1.2, 2.0, 5.0])
def test_a_cv_above_1_is_the_balanced_hyperexponential_as_a_coxian(cv: float) -> None:
    mean = 1.7
    fit = fit_two_moments(mean, cv)
    p1 = (1 + math.sqrt((cv**2 - 1) / (cv**2 + 1))) / 2
    p2 = 1 - p1
    rate1, rate2 = 2 * p1 / mean, 2 * p2 / mean
    assert fit.phase_count == 2
    for t in np.geomspace(1e-3, 20 * mean, 40):
        h2 = p1 * (1 - math.exp(-rate1 * t)) + p2 * (1 - math.exp(-rate2 * t))
        assert _cdf_by_expm(fit, t) == pytest.approx(h2, abs=1e-12)


@settings(max_examples=100, deadline=None)
@given(st.floats(0.01, 100.0), st.floats(0.01, 100.0), st.floats(0.0, 1.0))
def test_every_order_2_hyperexponential_has_the_coxian_form(a: float, b: float, p: float) -> None:
    # H2(p, lambda1 >= lambda2) = Coxian(lambda1, lambda2; q = p2 (lambda1 - lambda2) / lambda1).
    rate1, rate2 = max(a, b), min(a, b)
    p1 = p if a >= b else 1 - p
    q = (1 - p1) * (rate1 - rate2) / rate1
    if not 0 < q <= 1:
        return
    fit = Coxian(np.array([rate1, rate2]), np.array([q]))
    for t in (0.01, 0.1, 1.0, 10.0):
        h2 = p1 * (1 - math.exp(-rate1 * t)) + (1 - p1) * (1 - math.exp(-rate2 * t))
        assert _cdf_by_expm(fit, t) == pytest.approx(h2, abs=1e-12)


def test_a_tiny_cv_is_refused_before_any_phase_is_allocated() -> None:
    import warnings

    from collabassess.engine.concurrent import action_network, solve_variant
    from collabassess.markov.concurrent import StateSpaceTooLarge
    from collabassess.markov.montecarlo import TimedNetwork

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert phases_needed(1e-200) > 10**18 and phases_needed(1e-5) == 10**10
    net = TimedNetwork(
        ("A", "B"),
        ((), (0,)),
        np.array([1.0, 2.0]),
        np.array([1e-9, 1.0]),
        np.ones(2),
        np.zeros(2, dtype=bool),
        1.0,
        1.0,
        1.0,
        1.0,
    )
    with pytest.raises(StateSpaceTooLarge, match="'A': cv 1e-09 needs"):
        solve_variant(net)
    with pytest.raises(ChainError, match="more than max_phases=10,000,000"):
        action_network(net)


def test_phases_needed_and_the_cap() -> None:
    assert [phases_needed(cv) for cv in (1.0, 0.5, 0.3, 0.1, 0.03, 2.0)] == [1, 4, 12, 100, 1112, 2]
    assert fit_two_moments(1.0, 0.03).phase_count == 1112
    with pytest.raises(ChainError, match="1,112 phases"):
        fit_two_moments(1.0, 0.03, max_phases=1000)
    assert fit_two_moments(1.0, 0.1, max_phases=100).phase_count == 100


@pytest.mark.parametrize(
    ("mean", "cv"),
    [
        (1.0, 0.0),
        (1.0, -0.5),
        (1.0, math.nan),
        (1.0, math.inf),
        (0.0, 1.0),
        (-1.0, 1.0),
        (math.inf, 1.0),
        (math.nan, 1.0),
    ],
)
def test_bad_means_and_cvs_are_refused(mean: float, cv: float) -> None:
    with pytest.raises(ChainError):
        fit_two_moments(mean, cv)


def test_fit_many_and_the_instant_time() -> None:
    fits = fit_many([2.0, 0.0, 1.0], [0.5, 0.0, 3.0])
    assert [f.phase_count for f in fits] == [4, 1, 2]
    assert fits[1] is INSTANT and INSTANT.mean() == 0.0 and INSTANT.variance() == 0.0
    with pytest.raises(ChainError, match="2 means but 1 cvs"):
        fit_many([1.0, 2.0], [1.0])


@pytest.mark.parametrize(
    ("rates", "going"),
    [
        ([], []),
        ([1.0, 2.0], []),
        ([1.0, -2.0], [0.5]),
        ([1.0, 2.0], [0.0]),
        ([1.0, 2.0], [1.5]),
        ([math.inf, 1.0], [0.5]),
        ([math.nan], []),
    ],
)
def test_bad_coxians_are_refused(rates: list[float], going: list[float]) -> None:
    with pytest.raises(ChainError):
        Coxian(np.array(rates), np.array(going))


def test_a_coxian_is_read_only() -> None:
    fit = fit_two_moments(1.0, 0.5)
    with pytest.raises(ValueError, match="read-only"):
        fit.rates[0] = 3.0


#: The coefficients of variation of the docs table "phase-type, gamma and lognormal".
TABLE_CVS = (0.1, 0.3, 0.5, 0.8, 1.0, 2.0)
TABLE_MARKER = "<!-- table: fit-vs-gamma-lognormal -->"


def _fit_cdf(fit: Coxian, t: np.ndarray) -> np.ndarray:
    """The fit's CDF in closed form: an Erlang mixture (common rate) or a Coxian of 2."""
    from scipy.stats import gamma

    rates = fit.rates
    if np.all(rates == rates[0]):
        ending = fit.reach() * (1 - np.append(fit.continue_probability, 0.0))
        return np.asarray(
            sum(w * gamma.cdf(t, a=j + 1, scale=1 / rates[0]) for j, w in enumerate(ending) if w)
        )
    first, second = rates
    q = fit.continue_probability[0]
    both = 1 - (second * np.exp(-first * t) - first * np.exp(-second * t)) / (second - first)
    return np.asarray((1 - q) * (1 - np.exp(-first * t)) + q * both)


def _distances(cv: float) -> tuple[int, float, float, float, float]:
    """Phases, fit's skewness, sup |F_fit - F_gamma|, sup |F_fit - F_lognormal| (mean 1)."""
    from scipy import stats

    fit = fit_two_moments(1.0, cv)
    m1, m2, m3 = fit.moments(3)
    var = m2 - m1**2
    skew = (m3 - 3 * m1 * var - m1**3) / var**1.5
    gamma = stats.gamma(a=1 / cv**2, scale=cv**2)
    s2 = math.log(1 + cv**2)
    lognormal = stats.lognorm(s=math.sqrt(s2), scale=math.exp(-s2 / 2))
    high = max(gamma.ppf(1 - 1e-9), lognormal.ppf(1 - 1e-9))
    t = np.concatenate([np.linspace(0, high, 200_001)[1:], np.geomspace(1e-6, high, 20_000)])
    f = _fit_cdf(fit, t)
    return (
        fit.phase_count,
        float(skew),
        float(np.max(np.abs(f - gamma.cdf(t)))),
        float(np.max(np.abs(f - lognormal.cdf(t)))),
        float(2 * cv),
    )


def _sup(x: float) -> str:
    return "0" if x < 1e-12 else f"{x:.2g}"


def fit_table_rows() -> list[str]:
    """The rows of the docs table, recomputed (exact chain; Monte Carlo of 10^6 attempts)."""
    from collabassess.engine.check import load_spec
    from collabassess.engine.concurrent import EvaluationOptions
    from collabassess.engine.evaluate import evaluate_spec
    from tests.conftest import SPECS

    spec = load_spec(SPECS / "rrc-internal.yaml")
    rows = []
    for cv in TABLE_CVS:
        phases, skew, to_gamma, to_lognormal, gamma_skew = _distances(cv)
        options = EvaluationOptions(semantics="concurrent", cv=cv)
        exact = float(evaluate_spec(spec, options=options).plans[0].apr[0])
        cells = [f"{cv:g}", str(phases), f"{skew:.3f} / {gamma_skew:.3f} / {3 * cv + cv**3:.3f}"]
        cells += [_sup(to_gamma), _sup(to_lognormal), f"{exact:.5f}"]
        for distribution in ("gamma", "lognormal"):
            simulated = EvaluationOptions(
                semantics="concurrent",
                cv=cv,
                monte_carlo=1_000_000,
                seed=2026,
                distribution=distribution,
            )
            results = evaluate_spec(spec, options=simulated).plans[0].monte_carlo
            assert results is not None
            mc = results[0]
            assert (mc.ci_high - mc.ci_low) / 2 < 2e-3 * mc.apr  # the docs: half-width <= 0.2 %
            cells.append(f"{mc.apr:.5f} ({100 * (mc.apr - exact) / exact:+.2f} %)")
        rows.append("| " + " | ".join(cells) + " |")
    return rows


@pytest.mark.slow
def test_the_docs_table_of_phase_type_gamma_and_lognormal_is_current() -> None:
    from tests.conftest import ROOT

    text = (ROOT / "docs" / "model.md").read_text()
    lines = text[text.index(TABLE_MARKER) :].splitlines()
    documented = [line for line in lines[1:12] if line[:3] in ("| 0", "| 1", "| 2")]
    assert documented == fit_table_rows()


if __name__ == "__main__":  # print the docs table: python -m tests.test_phasetype
    print("\n".join(fit_table_rows()))
