"""A sub-plan with several checks charges each check its own cost, once per failure of its own.

Under the thesis semantics a failure of sub-plan j is a failure of the first
of its checks to fail (in the sub-plan's order).  Summing the checks' costs
instead charged every failure of a two-check sub-plan both costs: on the
hand-guided cell below that understated the camera check's worth by about
60,000 EUR of NPV.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from collabassess.engine.rework import first_failure_chances, first_failure_derivative
from tests.conftest import FIXTURES, run_cli

GUIDED = FIXTURES / "specs" / "guided-cover.yaml"


def _by_hand(apr: float, strategy_cost: float, vis: bool) -> float:
    """F = APR M - C_r - c_s - sum_j e_j^sec - sum_j rho_j e_j^fail, written out for the cell.

    SP1 ends at R_GripCheck (r 0.94, 0.05 a failure); SP2 holds R_Vis (r 0.95,
    0.2 a failure) before Inspect (r 0.9, or 0.96 with VIS: 0.8 a failure and
    0.02 per second); SP3 has no check.  rho_j = P_j / E, the attempts that
    reach j per second, P_j = prod_{i<j} r_i, and 1 / E = APR / (P_3 r_3).
    """
    inspect = 0.96 if vis else 0.9
    first = [0.05, 0.95 * (1 - inspect)] if vis else [1 - inspect]  # who fails first in SP2
    costs = [0.2, 0.8] if vis else [0.8]
    e_fail = [0.06 * 0.05, sum(p * c for p, c in zip(first, costs, strict=True)), 0.0]
    e_second = first[-1] * 0.02
    reach = [1.0, 0.94, 0.94 * (0.95 * inspect if vis else inspect)]
    per_attempt = apr / reach[2]
    failures = sum(p * per_attempt * e for p, e in zip(reach, e_fail, strict=True))
    return apr * 1.5 - 0.012 - strategy_cost - e_second - failures


def test_each_check_of_a_sub_plan_is_charged_its_own_cost() -> None:
    done = run_cli("evaluate", str(GUIDED), "-f", "json")
    assert done.returncode == 0, done.stderr
    results = json.loads(done.stdout)["results"]
    assert len(results) == 4
    for result in results:
        money = result["economics"]
        vis = result["variant"]["VIS"]
        expected = _by_hand(result["apr"], money["strategy_cost_per_second"], vis)
        assert money["cash_flow_per_second"] == pytest.approx(expected, rel=1e-12), result
        sp2 = result["subplans"][1]
        if vis:  # the cost of one failure of SP2: (0.05 * 0.2 + 0.038 * 0.8) / 0.088
            assert sp2["rework_cost_per_failure"] == pytest.approx(0.0404 / 0.088, rel=1e-13)
            assert sp2["rework_cost_per_second"] == pytest.approx(0.00076 / 0.088, rel=1e-13)
        else:  # one check: its own costs, exactly
            assert (sp2["rework_cost_per_failure"], sp2["rework_cost_per_second"]) == (0.8, 0.02)


rates = st.lists(st.floats(0.0, 1.0), min_size=1, max_size=6)


@settings(max_examples=200, deadline=None)
@given(rates, st.data())
def test_first_failure_chances_by_loops(values: list[float], data: st.DataObject) -> None:
    r = np.array(values)
    chances = first_failure_chances(r)
    for k in range(len(r)):
        expected = (1 - r[k]) * float(np.prod(r[:k]))
        assert chances[k] == pytest.approx(expected, rel=1e-12, abs=1e-15)
    assert chances.sum() == pytest.approx(1 - float(np.prod(r)), rel=1e-12, abs=1e-15)
    a = data.draw(st.integers(0, len(r) - 1))
    step = 1e-6
    high, low = r.copy(), r.copy()
    high[a] += step
    low[a] -= step
    secant = (first_failure_chances(high) - first_failure_chances(low)) / (2 * step)
    assert np.allclose(first_failure_derivative(r, a), secant, rtol=1e-6, atol=1e-9)
