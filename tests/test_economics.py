"""Economics against hand-written sums and numpy-financial identities."""

from __future__ import annotations

import dataclasses
import math
from fractions import Fraction

import numpy as np
import numpy_financial as npf
import pytest

from collabassess.economics.cashflow import (
    EconomicInputs,
    annuity_factor,
    capital_recovery_factor,
    cash_flow_per_second,
    discounted_payback,
    failure_flow_cost,
    irr,
    present_value,
)
from collabassess.engine.check import load_spec
from collabassess.engine.evaluate import evaluate_spec
from tests.conftest import SPECS

INPUTS = EconomicInputs(
    profit_per_product=3.5,
    system_cost_per_second=0.004,
    investment=120_000,
    interest_rate=0.005,
    periods=36,
    seconds_per_period=576_000,
    currency="SGD",
)


def test_present_value_is_the_sum_of_n_plus_one_discounted_terms() -> None:
    flow = 0.12
    by_hand = sum(flow * 576_000 / 1.005**t for t in range(37))
    assert float(present_value(flow, INPUTS)) == pytest.approx(by_hand, rel=1e-13)
    assert annuity_factor(0.0, 5) == 6.0


def test_cash_flow_uses_one_minus_product() -> None:
    r = np.array([0.99, 0.9, 1.0])
    costs = np.array([0.1, 0.2, 0.3])
    flow = cash_flow_per_second(0.04, r, costs, 0.0, INPUTS)
    assert float(flow) == pytest.approx(0.04 * 3.5 - (0.004 + 0.01 * 0.1 + 0.1 * 0.2))


def test_failure_flow_cost_charges_each_failure() -> None:
    pi = np.array([0.01, 0.3, 0.6, 0.09])
    tau = np.array([2.0, 4.0])
    r = np.array([0.9, 0.8])
    cost = np.array([1.0, 2.0])
    expected = 0.3 * 0.1 / 2.0 * 1.0 + 0.6 * 0.2 / 4.0 * 2.0
    assert float(failure_flow_cost(pi, tau, r, cost)) == pytest.approx(expected)


def test_irr_zeroes_the_npv() -> None:
    flow = 0.05
    rate = irr(flow, INPUTS)
    flows = np.full(37, flow * 576_000)
    flows[0] -= INPUTS.investment
    assert float(npf.npv(rate, flows)) == pytest.approx(0.0, abs=1e-6 * INPUTS.investment)


def test_capital_recovery_factor_matches_pmt() -> None:
    crf = capital_recovery_factor(0.005, 36)
    assert crf == pytest.approx(-npf.pmt(0.005, 36, 1.0))
    assert capital_recovery_factor(0.0, 4) == 0.25


def test_discounted_payback_against_a_running_sum() -> None:
    for flow in (0.001, 0.01, 0.2):
        per = flow * 576_000
        cum, t = 0.0, 0
        while t <= 36:
            step = per / 1.005**t
            if cum + step >= INPUTS.investment:
                expected = t - 1 + (INPUTS.investment - cum) / step
                break
            cum += step
            t += 1
        else:
            expected = math.nan
        got = float(discounted_payback(flow, INPUTS)[0])
        if math.isnan(expected):
            assert math.isnan(got)
        else:
            assert got == pytest.approx(max(expected, 0.0))


def test_spec_economics_end_to_end() -> None:
    evaluation = evaluate_spec(load_spec(SPECS / "pih.yaml"), ["RD-T1"])
    plan = evaluation.plans[0]
    flow = plan.economics["cash_flow_per_second"]
    assert np.allclose(
        plan.economics["present_value"],
        flow * 576_000 * sum(1.005**-t for t in range(37)),
        rtol=1e-12,
    )
    assert np.allclose(
        plan.economics["net_present_value"], plan.economics["present_value"] - 120_000
    )
    # Payback by a running discounted sum, CRF by its definition, per-period flow.
    for one, payback in zip(flow, plan.economics["discounted_payback_periods"], strict=True):
        per, cum, t = one * 576_000, 0.0, 0
        while cum + per / 1.005**t < 120_000:
            cum, t = cum + per / 1.005**t, t + 1
        assert payback == pytest.approx(
            max(t - 1 + (120_000 - cum) / (per / 1.005**t), 0), rel=1e-12
        )
    assert plan.economics["cash_flow_per_period"] == pytest.approx(flow * 576_000, rel=1e-15)
    growth = 1.005**36
    assert plan.economics["capital_recovery_factor"] == pytest.approx(
        0.005 * growth / (growth - 1), rel=1e-12
    )


def test_closed_form_annuity_and_crf_match_numpy_financial_and_the_limits() -> None:
    import numpy_financial as npf

    from collabassess.economics.cashflow import annuity_factor, capital_recovery_factor

    for rate in (0.0, 1e-12, 1e-6, 0.004, 0.05, 0.5, 3.0):
        for periods in (1, 2, 12, 36, 240):
            assert annuity_factor(rate, periods) == pytest.approx(
                float(npf.npv(rate, np.ones(periods + 1))), rel=1e-13
            )
            if rate > 0:  # the exact CRF, in rationals (the float form cancels for small i)
                i = Fraction(rate)
                growth = (1 + i) ** periods
                assert capital_recovery_factor(rate, periods) == pytest.approx(
                    float(i * growth / (growth - 1)), rel=1e-13
                )
    # i -> 0: A -> N + 1 and CRF -> 1/N, where (1 + i)^N rounds to 1 and the old form divided by 0.
    assert annuity_factor(1e-17, 12) == 13.0 and capital_recovery_factor(1e-17, 4) == 0.25
    # i = 9 over 400 periods: v^N underflows to 0 instead of (1 + i)^N overflowing.
    assert annuity_factor(9.0, 400) == pytest.approx(1 / (1 - 1 / 10), rel=1e-15)
    assert capital_recovery_factor(9.0, 400) == pytest.approx(9.0, rel=1e-15)


def test_irr_by_brent_matches_numpy_financial_and_is_fast_for_long_horizons() -> None:
    import time

    import numpy_financial as npf

    from collabassess.economics.cashflow import EconomicInputs, irr

    for flow, periods in ((0.001, 36), (0.01, 36), (0.05, 12), (0.0004, 240)):
        inputs = EconomicInputs(3.5, 0.004, 120_000, 0.005, periods, 576_000.0)
        flows = np.full(periods + 1, flow * 576_000.0)
        flows[0] -= 120_000
        assert irr(flow, inputs) == pytest.approx(float(npf.irr(flows)), rel=1e-10, abs=1e-14)
    inputs = EconomicInputs(3.5, 0.004, 1000.0, 0.005, 100_000, 576_000.0)
    start = time.perf_counter()
    assert np.isnan(irr(0.01, inputs))  # pays the investment back in the first period: no IRR
    small = EconomicInputs(3.5, 0.004, 1e6, 0.005, 100_000, 1.0)
    rate = irr(20.0, small)  # 20 per period, 100,001 periods, against 10^6: small and > 0
    assert 0 < rate < 1e-4 and time.perf_counter() - start < 1.0
    from collabassess.economics.cashflow import annuity_factor

    assert 20.0 * annuity_factor(rate, 100_000) == pytest.approx(1e6, rel=1e-9)
    assert np.isnan(irr(-0.1, inputs)) and np.isnan(irr(float("inf"), inputs))


def test_per_failure_rework_is_subtracted_from_the_cash_flow() -> None:
    """F = APR M - (C_r + sum (1 - r_j) C_j) - phi c, every term by hand."""
    r = np.array([0.5, 0.75])
    costs = np.array([0.25, 1.0])
    flow = float(cash_flow_per_second(0.5, r, costs, 0.125, INPUTS))
    # 0.5 * 3.5 - (0.004 + 0.5 * 0.25 + 0.25 * 1.0) - 0.125
    assert flow == pytest.approx(1.75 - 0.004 - 0.125 - 0.25 - 0.125, rel=1e-15)
    by_cost = cash_flow_per_second(0.5, r, costs, np.array([0.0, 0.125, 1.0]), INPUTS)
    assert np.diff(by_cost) == pytest.approx([-0.125, -0.875], rel=1e-12)


def test_failure_flow_cost_ignores_setup_and_troubleshooting_states() -> None:
    """Only S1..Sm carry failure flow: pi of S0 and S_{m+1} changes nothing."""
    tau, r, cost = np.array([2.0, 4.0]), np.array([0.5, 0.75]), np.array([1.0, 8.0])
    base = float(failure_flow_cost([0.0, 0.5, 0.5, 0.0], tau, r, cost))
    assert base == pytest.approx(0.5 * 0.5 / 2.0 * 1.0 + 0.5 * 0.25 / 4.0 * 8.0, rel=1e-15)
    assert float(failure_flow_cost([0.3, 0.5, 0.5, 0.7], tau, r, cost)) == base


def _interest_free(investment: float, periods: int = 4) -> EconomicInputs:
    return EconomicInputs(1.0, 0.0, investment, 0.0, periods, 1.0)


def test_payback_when_the_last_period_repays_exactly() -> None:
    """i = 0, F = 1 per period over t = 0..4: I = 5 is repaid exactly by the last flow."""
    assert float(discounted_payback(1.0, _interest_free(5.0))[0]) == 4.0
    assert math.isnan(float(discounted_payback(1.0, _interest_free(5.0 + 1e-9))[0]))
    # Exact hits inside the horizon: I = 3 is repaid by the flow of t = 2.
    assert float(discounted_payback(1.0, _interest_free(3.0))[0]) == 2.0
    assert float(discounted_payback(1.0, _interest_free(2.5))[0]) == 1.5


def test_payback_is_never_negative() -> None:
    """A first flow larger than the investment pays back at once: 0, not -0.5."""
    assert float(discounted_payback(2.0, _interest_free(1.0))[0]) == 0.0
    assert float(discounted_payback(4.0, _interest_free(1.0))[0]) == 0.0
    assert float(discounted_payback(1.0, _interest_free(1.0))[0]) == 0.0
    assert float(discounted_payback(0.5, _interest_free(1.0))[0]) == 1.0


def test_payback_without_investment_or_without_income() -> None:
    free = _interest_free(0.0)
    assert float(discounted_payback(0.0, free)[0]) == 0.0
    assert math.isnan(float(discounted_payback(-1.0, free)[0]))
    assert math.isnan(float(discounted_payback(0.0, _interest_free(1.0))[0]))
    assert math.isnan(float(discounted_payback(-1.0, _interest_free(1.0))[0]))


def test_irr_at_zero_below_zero_and_where_there_is_none() -> None:
    """[-I + P, P, P, P, P]: I = 5 P gives 0; I = 6 P a negative rate; P >= I none."""
    assert irr(1.0, _interest_free(5.0)) == 0.0
    negative = irr(1.0, _interest_free(6.0))
    flows = [-5.0, 1.0, 1.0, 1.0, 1.0]
    assert negative < 0
    assert negative == pytest.approx(float(npf.irr(flows)), rel=1e-12)
    assert float(npf.npv(negative, flows)) == pytest.approx(0.0, abs=1e-12)
    positive = irr(1.0, _interest_free(4.0))
    assert positive == pytest.approx(float(npf.irr([-3.0, 1.0, 1.0, 1.0, 1.0])), rel=1e-12)
    for flow, inputs in (
        (1.0, _interest_free(1.0)),  # the first flow repays it all: infinite
        (2.0, _interest_free(1.0)),
        (0.0, _interest_free(4.0)),
        (-1.0, _interest_free(4.0)),
        (1.0, _interest_free(0.0)),
        (1.0, _interest_free(4.0, periods=0)),
        (float("nan"), _interest_free(4.0)),
    ):
        assert math.isnan(irr(flow, inputs)), (flow, inputs)


def test_irr_far_above_one_and_its_ceiling() -> None:
    """P = 0.9999 I over t = 0..4: NPV(r) = 0 near r = 1e4 (found by widening the bracket);
    closer to P = I the root passes IRR_MAX = 1e6 and there is no IRR."""
    from collabassess.economics.cashflow import IRR_MAX

    assert IRR_MAX == 1e6
    rate = irr(0.9999, _interest_free(1.0))
    assert 1e3 < rate < 1e5
    assert 0.9999 * annuity_factor(rate, 4) == pytest.approx(1.0, rel=1e-12)
    assert math.isnan(irr(1 - 1e-8, _interest_free(1.0)))


def test_discounting_arguments_are_checked() -> None:
    with pytest.raises(ValueError, match=r"interest_rate=-1\.0 must be a finite number > -1"):
        annuity_factor(-1.0, 4)
    with pytest.raises(ValueError, match="interest_rate=nan"):
        capital_recovery_factor(float("nan"), 4)
    assert math.isnan(capital_recovery_factor(0.05, 0))
    assert math.isnan(capital_recovery_factor(0.05, -1))
    assert capital_recovery_factor(0.05, 1) == pytest.approx(1.05, rel=1e-15)
    assert annuity_factor(0.25, 1) == pytest.approx(1.8, rel=1e-15)
    assert annuity_factor(-0.5, 2) == pytest.approx(1 + 2 + 4, rel=1e-15)


def test_present_value_by_hand_and_per_period_scaling() -> None:
    """F = 2 per s, 10 s a period, i = 1/4 over t = 0..2: 20 (1 + 4/5 + 16/25) = 48.8."""
    inputs = EconomicInputs(1.0, 0.0, 10.0, 0.25, 2, 10.0)
    assert float(present_value(2.0, inputs)) == pytest.approx(48.8, rel=1e-15)
    assert present_value(np.array([2.0, -1.0]), inputs) == pytest.approx([48.8, -24.4])
    # Payback: 20 at t = 0 repays I = 10 at once; I = 30 needs 10/16 of the t = 1 flow.
    assert float(discounted_payback(2.0, inputs)[0]) == 0.0
    more = EconomicInputs(1.0, 0.0, 30.0, 0.25, 2, 10.0)
    assert float(discounted_payback(2.0, more)[0]) == pytest.approx(10 / 16, rel=1e-15)
    shape = discounted_payback(np.array([[2.0, 0.0], [-1.0, 2.0]]), more)
    assert shape.shape == (2, 2) and math.isnan(shape[0, 1]) and shape[1, 1] == shape[0, 0]


def test_irr_over_one_period_and_just_above_zero() -> None:
    """[-I + P, P]: P + P / (1 + r) = I, so r = P / (I - P) - 1 (I = 3, P = 1: -1/2);
    I = 4.5 over five flows: NPV(0) = 0.5 > 0, a small positive root."""
    assert irr(1.0, _interest_free(3.0, periods=1)) == pytest.approx(-0.5, rel=1e-14)
    assert irr(1.0, _interest_free(1.5, periods=1)) == pytest.approx(1.0, rel=1e-14)
    rate = irr(1.0, _interest_free(4.5))
    assert rate == pytest.approx(float(npf.irr([-3.5, 1.0, 1.0, 1.0, 1.0])), rel=1e-12)
    assert 0 < rate < 0.1


def test_irr_up_to_its_ceiling() -> None:
    """Over t = 0..1 with P close to I: r = P / (I - P) - 1.  A root of 5e5 per period
    is found (it lies past the last power of 4 below 1e6); one of 2e6 is past IRR_MAX."""
    for root in (5e5, 9.9e5):
        investment = (root + 2) / (root + 1)  # P = 1
        got = irr(1.0, _interest_free(investment, periods=1))
        assert got == pytest.approx(1 / (investment - 1) - 1, rel=1e-9)
    assert math.isnan(irr(1.0, _interest_free((2e6 + 2) / (2e6 + 1), periods=1)))


def test_irr_below_minus_one_plus_a_trillionth_is_none() -> None:
    """P = 1e-3 against I = 1e15 over two flows: the root is below -1 + 1e-12."""
    assert math.isnan(irr(1e-3, _interest_free(1e15, periods=1)))


def test_an_irr_at_an_end_of_the_search_bracket_is_found_exactly() -> None:
    """P = 1 per period for N periods against I = 2 - 2^-N returns at exactly 100 %:
    NPV(1) = sum_{t <= N} 2^-t - I = 0 at the first upper end tried (a wider bracket
    finds 1 -+ 1 ulp).  And with P = 1 and I set to A(-1 + 1e-12, 1), NPV is 0 at the
    lower end of the search, -1 + 1e-12, itself."""
    for periods in (1, 2, 3, 20):
        inputs = EconomicInputs(1.0, 0.0, 2 - 2.0**-periods, 0.01, periods, 1.0)
        assert irr(1.0, inputs) == 1.0
    low = -1.0 + 1e-12
    at_low = EconomicInputs(1.0, 0.0, annuity_factor(low, 1), 0.01, 1, 1.0)
    assert irr(1.0, at_low) == low
    # Just inside the bracket there is a rate; just outside there is none.
    inside = dataclasses.replace(at_low, investment=at_low.investment / 2)
    assert low < irr(1.0, inside) < -0.999
    outside = dataclasses.replace(at_low, investment=at_low.investment * 2)
    assert math.isnan(irr(1.0, outside))
