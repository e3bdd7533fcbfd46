"""The money and chain functions read their array arguments as float64 where they enter.

``tests/test_mutation_claims.py`` holds float32 input to the float64 result of
the same values; two inputs it did not reach are pinned here (each was a
mutant that dropped a ``dtype=float`` and survived):

* success rates below 1/2: ``1 - r`` of a float32 r in [1/2, 1] is exact
  (Sterbenz), so only a smaller r tells a float32 subtraction from a float64 one;
* ``decimal.Decimal`` amounts (money often comes as Decimal): numpy reads them
  as float64 through ``dtype=float``, while an object array of Decimals cannot
  be multiplied by a float64 one.

The oracle is the function on the float64 copy of the same values.
"""

from __future__ import annotations

from collections.abc import Callable
from decimal import Decimal
from typing import Any

import numpy as np
import pytest

from collabassess.economics import cashflow
from collabassess.economics.cashflow import EconomicInputs
from collabassess.markov import chain
from collabassess.plan.reduce import reduce_structure, segment_information
from collabassess.plan.structure import PlanStructure

RNG = np.random.default_rng(31)
TAU = RNG.uniform(0.5, 3.0, size=(3, 4))
LOW_R = RNG.uniform(0.05, 0.45, size=(3, 4))  # below 1/2: 1 - r is inexact in float32
PI = np.full((3, 6), 1 / 6)
COSTS = RNG.uniform(0.001, 0.02, size=(3, 4))
INPUTS = EconomicInputs(3.25, 0.004, 12000.0, 0.005, 40, 28800.0)
#: Cash flows that repay 12,000 within the 40 periods (about 3 to 5 periods).
PAYING = np.array([0.09, 0.11, 0.14])


def _float32(value: Any) -> Any:
    return value.astype(np.float32) if isinstance(value, np.ndarray) else value


def _decimal(value: Any) -> Any:
    """Arrays of Decimals with the same values (repr round-trips a float64)."""
    if isinstance(value, np.ndarray):
        return np.array([_decimal(v) for v in value.ravel()], dtype=object).reshape(value.shape)
    if isinstance(value, float | np.floating):
        return Decimal(repr(float(value)))
    return value


def _as_float64(value: Any) -> Any:
    """What float32 or Decimal input holds, as float64 (the oracle's input)."""
    if isinstance(value, np.ndarray):
        return value.astype(np.float64)
    return value


HIGH_R = RNG.uniform(0.6, 0.99, size=(3, 4))  # P_m > 1/2 in some rows: the precise 1 - P_m

#: Two lanes that meet at J (a checkpoint) and one action after it: two sub-plans.
REDUCTION = reduce_structure(
    PlanStructure((("l", ("A", "X", "J", "E")), ("r", ("B", "J"))), ()), {"J"}.__contains__
)
ACTIONS = ("A", "X", "J", "E", "B")


def _per_action(values: np.ndarray) -> dict[str, Any]:
    return {a: values[:, k] for k, a in enumerate(ACTIONS)}


def _segment_information(times: Any, successes: Any) -> Any:
    return segment_information(REDUCTION, _per_action(times), _per_action(successes))


CASES: dict[str, tuple[Callable[..., Any], tuple[Any, ...]]] = {
    "apr_closed_form": (chain.apr_closed_form, (TAU, LOW_R, np.float64(0.7), np.float64(2.3))),
    "apr_closed_form_near_certain": (
        chain.apr_closed_form,
        (TAU, HIGH_R**0.1, np.float64(0.7), np.float64(2.3)),
    ),
    "segment_information": (
        _segment_information,
        (RNG.uniform(0.5, 3.0, size=(6, 5)), RNG.uniform(0.05, 0.99, size=(6, 5))),
    ),
    "cash_flow_per_second": (
        cashflow.cash_flow_per_second,
        (LOW_R[:, 0] / 7, LOW_R, COSTS, LOW_R[:, 1] / 50, INPUTS),
    ),
    "failure_flow_cost": (cashflow.failure_flow_cost, (PI, TAU, LOW_R, COSTS)),
    "discounted_payback": (cashflow.discounted_payback, (PAYING, INPUTS)),
    "discounted_payback_investment": (
        cashflow.discounted_payback,
        (PAYING, INPUTS, np.array([9000.0, 12000.0, 15000.0])),
    ),
    "stationary_closed_form_batch": (
        chain.stationary_closed_form_batch,
        (TAU, LOW_R, np.float64(0.7), np.float64(2.3)),
    ),
}


@pytest.mark.parametrize("name", sorted(CASES))
@pytest.mark.parametrize("kind", ["float32", "decimal"])
def test_input_is_read_as_float64_where_it_enters(name: str, kind: str) -> None:
    function, args = CASES[name]
    narrow = tuple(_float32(a) for a in args)  # the values both runs share
    given = narrow if kind == "float32" else tuple(_decimal(_as_float64(a)) for a in narrow)
    want = function(*(_as_float64(a) for a in narrow))
    got = function(*given)
    assert np.asarray(got).dtype == np.float64
    np.testing.assert_array_equal(got, want)
    assert np.all(np.isfinite(want)), "the oracle must be a number (no payback NaN)"
