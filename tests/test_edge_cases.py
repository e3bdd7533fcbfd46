"""Edge cases of the economics and the what-if estimate, each value worked out by hand."""

from __future__ import annotations

import numpy as np
import pytest

from collabassess.analysis.whatif import whatif
from collabassess.economics.cashflow import EconomicInputs, irr


def _interest_free(investment: float, periods: int) -> EconomicInputs:
    return EconomicInputs(1.0, 0.0, investment, 0.0, periods, 1.0)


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
    assert none["pse"] == 0.0 and none["effects"] == {}
    assert math.isnan(none["margin_of_error"])
