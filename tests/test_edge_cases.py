"""Edge cases of the economics and the what-if estimate, each value worked out by hand."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from collabassess.analysis.whatif import whatif
from collabassess.economics.cashflow import EconomicInputs, irr
from tests.test_economics import _interest_free


def test_irr_just_above_minus_one() -> None:
    """P = 1e-3 against I = 1e9 over two flows: NPV(-1 + 1e-12) = 1e-3 > 0, so the root
    lies in the bracket, within a rounding of its lower end."""
    rate = irr(1e-3, _interest_free(1e9, periods=1))
    assert rate == pytest.approx(-1 + 1e-12, abs=1e-15)


def test_whatif_names_its_plan_and_variant() -> None:
    tau, r = np.array([1.0, 2.0, 1.0]), np.array([0.5, 0.5, 1.0])
    named = whatif(tau, r, 1.0, 3.0, 1, task_plan="P", variant={"SA": True})
    assert (named.task_plan, named.variant) == ("P", {"SA": True})
    plain = whatif(tau, r, 1.0, 3.0, 1)
    assert (plain.task_plan, plain.variant) == ("", {})


def test_lenth_of_no_effects_computes_no_median() -> None:
    """No effects: PSE 0 and undefined margins, with no empty-median warning on the way."""
    import math
    import warnings

    from collabassess.analysis.anova import lenth_summary

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        none = lenth_summary({}, 0.05)
    assert none.pse == 0.0 and none.effects == {}
    assert math.isnan(none.margin_of_error)


def test_integer_money_inputs_give_floats() -> None:
    """Integer APRs, rates, costs and probabilities give the float results of floats."""
    from collabassess.economics.cashflow import (
        cash_flow_per_second,
        failure_flow_cost,
        present_value,
    )

    inputs = EconomicInputs(3, 0, 10, 0.0, 2, 10)
    flow = cash_flow_per_second(1, [1, 0], [2, 3], 0, inputs)
    assert flow.dtype == np.float64 and float(flow) == 3 - 3.0
    assert failure_flow_cost([0, 1, 0, 0], [2, 1], [0, 1], [4, 5]).dtype == np.float64
    assert float(failure_flow_cost([0, 1, 0, 0], [2, 1], [0, 1], [4, 5])) == 2.0
    assert present_value(1, inputs).dtype == np.float64 and float(present_value(1, inputs)) == 30


def test_cash_flow_of_several_variants_at_once() -> None:
    """Two variants (rows): each one's rework is summed over its own sub-plans."""
    from collabassess.economics.cashflow import cash_flow_per_second

    inputs = EconomicInputs(2.0, 0.5, 10.0, 0.0, 2, 10.0)
    r = np.array([[1.0, 0.5], [0.5, 0.5]])
    costs = np.array([1.0, 2.0])
    flows = cash_flow_per_second(np.array([1.0, 2.0]), r, costs, np.array([0.0, 0.25]), inputs)
    # row 1: 2 - (0.5 + 0 + 1) = 0.5; row 2: 4 - (0.5 + 0.5 + 1) - 0.25 = 1.75
    assert flows.tolist() == [0.5, 1.75]


def test_chain_parameters_are_floats_whatever_they_are_given() -> None:
    from collabassess.markov.chain import ChainParameters

    params = ChainParameters.of([1, 2], [1, 0], 1, 2)
    assert params.tau.dtype == np.float64 and params.r.dtype == np.float64
    assert isinstance(params.setup_time, float) and isinstance(params.troubleshooting_time, float)


def test_chain_checks_name_zero_times_and_stay_silent_near_the_float_limits() -> None:
    import warnings

    from collabassess.exception import ChainError
    from collabassess.markov.chain import ChainParameters

    with pytest.raises(ChainError, match=r"finite and > 0 s, got min 0\.0"):
        ChainParameters.of([0.0, 1.0], [1.0, 1.0], 1.0, 1.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        # 1/1e-308 = 1e308 is still a float (2/1e-308 would not be): accepted, no warning.
        assert ChainParameters.of([1e-308], [1.0], 1.0, 1.0).tau[0] == 1e-308
        with pytest.raises(ChainError, match="rate 1/t overflows"):
            ChainParameters.of([1e-320], [1.0], 1.0, 1.0)


def test_failure_probability_near_certainty_to_the_last_digits() -> None:
    """r = (1 - 3e-12, 1 - 7e-13, 1 - 1.3e-12, 1/2): 1 - P_3 is about 5e-12.  Formed as
    1 - prod it keeps only 12 digits; the sum of P_k (1 - r_k) keeps all of them, so the
    setup and troubleshooting shares of pi match exact rationals to 1e-14."""
    from fractions import Fraction

    from collabassess.markov.chain import ChainParameters, stationary_closed_form

    r = [1 - 3e-12, 1 - 7e-13, 1 - 1.3e-12, 0.5]
    tau, t0, t_r = [1.0, 2.0, 3.0, 4.0], 0.5, 5.0
    fr, ft = [Fraction(v) for v in r], [Fraction(v) for v in tau]
    reach = [Fraction(1), fr[0], fr[0] * fr[1], fr[0] * fr[1] * fr[2]]
    failure = 1 - reach[-1]
    cycle = sum(p * t for p, t in zip(reach, ft, strict=True)) + failure * Fraction(t_r + t0)
    pi = stationary_closed_form(ChainParameters.of(tau, r, t0, t_r))
    # abs=0: these shares are about 2.5e-13, below pytest.approx's default abs of 1e-12.
    assert pi[0] == pytest.approx(float(failure * Fraction(t0) / cycle), rel=1e-14, abs=0)
    assert pi[-1] == pytest.approx(float(failure * Fraction(t_r) / cycle), rel=1e-14, abs=0)
    # Far from certainty (P_3 = 1/8 <= 1/2) the plain 1 - P_3 = 7/8 is exact.
    half = stationary_closed_form(ChainParameters.of(tau, [0.5, 0.5, 0.5, 0.5], t0, t_r))
    assert half[0] == pytest.approx(7 / 8 * 0.5 / (1 + 1 + 0.75 + 0.5 + 7 / 8 * 5.5), rel=1e-15)


def test_an_empty_last_sub_plan_says_why_and_what_to_do() -> None:
    from collabassess.exception import StructureError
    from collabassess.plan.reduce import reduce_structure
    from collabassess.plan.structure import PlanStructure

    with pytest.raises(StructureError) as info:
        reduce_structure(PlanStructure((("arm", ("A", "C")),), ()), {"C"}.__contains__)
    assert info.value.message == (
        "a detection action ends its lane, so the last sub-plan has no action"
    )
    assert info.value.hint == "the last action of a plan must not be a detection action"


def test_irr_with_npv_just_positive_at_the_lower_end() -> None:
    """I chosen so that NPV(-1 + 1e-12) = 0.5: the root is inside the bracket, at its end."""
    from collabassess.economics.cashflow import annuity_factor

    low = -1.0 + 1e-12
    investment = 1e-3 * annuity_factor(low, 1) - 0.5
    rate = irr(1e-3, _interest_free(investment, periods=1))
    assert rate == pytest.approx(low, abs=1e-15)


def test_payback_of_no_income_divides_nothing_by_zero() -> None:
    import math
    import warnings

    from collabassess.economics.cashflow import discounted_payback

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert math.isnan(float(discounted_payback(0.0, _interest_free(1.0, periods=3))[0]))


def test_unknown_task_plan_names_its_parameter(tmp_path: Path) -> None:
    from collabassess.data.experiments import measure_experiments
    from collabassess.engine.check import load_spec_text
    from collabassess.exception import SelectionError
    from tests.test_data_exact import SERIES_SPEC, THREE_EPISODES, _csv

    path = tmp_path / "runs.csv"
    path.write_text(_csv(THREE_EPISODES))
    with pytest.raises(SelectionError) as info:
        measure_experiments(load_spec_text(SERIES_SPEC, "s.yaml"), path, task_plans=["R"])
    assert (info.value.parameter, info.value.value) == ("task_plan", "R")
