"""Cash flow and present value (thesis eq. 3.51-3.52), and investment measures.

Units: APR in products/s, money in the spec's currency, cash flow per second
in currency/s, periods as declared by ``seconds_per_period``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from collabassess.exception import ParameterError

__all__ = [
    "IRR_MAX",
    "EconomicInputs",
    "annuity_factor",
    "capital_recovery_factor",
    "cash_flow_per_second",
    "discounted_payback",
    "failure_flow_cost",
    "irr",
    "present_value",
]


@dataclass(frozen=True)
class EconomicInputs:
    """Money of one task plan: M profit per product, C_r system cost per s, investment."""

    profit_per_product: float
    system_cost_per_second: float
    investment: float
    interest_rate: float
    periods: int
    seconds_per_period: float
    currency: str = ""


def cash_flow_per_second(
    apr: ArrayLike,
    subplan_success: ArrayLike,
    rework_cost_per_second: ArrayLike,
    failure_rate_cost: ArrayLike,
    inputs: EconomicInputs,
) -> NDArray[np.float64]:
    """F = APR * M - (C_r + sum_j (1 - r_j) C_j) - sum_j phi_j c_j  (currency/s).

    ``subplan_success`` r_j and ``rework_cost_per_second`` C_j have shape
    (..., m).  The thesis prints prod_k (1 - r_k); that vanishes as soon as a
    sub-plan holds an action with r = 1, so the failure probability of the
    sub-plan, 1 - prod_k r_k = 1 - r_j, is used.  ``failure_rate_cost`` is the
    per-failure rework charged at the CTMC failure flow phi_j (see
    :func:`failure_flow_cost`).
    """
    r = np.asarray(subplan_success, dtype=float)
    rework = np.sum((1.0 - r) * np.asarray(rework_cost_per_second, dtype=float), axis=-1)
    flow: NDArray[np.float64] = (
        np.asarray(apr, dtype=float) * inputs.profit_per_product
        - (inputs.system_cost_per_second + rework)
        - np.asarray(failure_rate_cost, dtype=float)
    )
    return flow


def failure_flow_cost(
    stationary: ArrayLike, tau: ArrayLike, r: ArrayLike, cost_per_failure: ArrayLike
) -> NDArray[np.float64]:
    """sum_j pi_j (1 - r_j) / tau_j * c_j, the per-failure rework per second (currency/s).

    ``stationary`` has shape (..., m + 2) in state order S0, S1..Sm, S_{m+1}.
    """
    pi = np.asarray(stationary, dtype=float)[..., 1:-1]
    flow = pi * (1.0 - np.asarray(r, dtype=float)) / np.asarray(tau, dtype=float)
    cost: NDArray[np.float64] = np.sum(flow * np.asarray(cost_per_failure, dtype=float), axis=-1)
    return cost


def _discount_log(interest_rate: float) -> float:
    """L = ln(1 + i), exact for tiny i (so that v^t = exp(-t L) keeps its precision)."""
    if not (math.isfinite(interest_rate) and interest_rate > -1):
        raise ParameterError(f"interest_rate={interest_rate!r} must be a finite number > -1")
    return math.log1p(interest_rate)


def _annuities(interest_rate: float, counts: NDArray[np.float64]) -> NDArray[np.float64]:
    """sum_{t=0}^{n-1} v^t for each n in ``counts``, v = 1 / (1 + i).

    = (1 - v^n) / (1 - v) = expm1(-n L) / expm1(-L); n when i = 0.  No power is
    formed, so nothing overflows (v^n underflows to 0 for large n i), and the
    ratio of two expm1 keeps full precision as i -> 0.
    """
    log_growth = _discount_log(interest_rate)
    if log_growth == 0.0:
        return np.asarray(counts, dtype=float)
    with np.errstate(over="ignore"):  # an IRR search near r = -1: A is +inf, as it should be
        ratio: NDArray[np.float64] = np.expm1(-np.asarray(counts, dtype=float) * log_growth) / (
            math.expm1(-log_growth)
        )
    return ratio


def annuity_factor(interest_rate: float, periods: int) -> float:
    """A = sum_{t=0}^{N} (1 + i)^-t = expm1(-(N+1) L) / expm1(-L), L = ln(1 + i); N + 1 if i = 0.

    Equals numpy-financial's ``npv(i, ones(N + 1))`` (a test checks it) without
    forming (1 + i)^t.

    Examples
    --------
    >>> annuity_factor(0.0, 12), round(annuity_factor(0.5, 2), 12)
    (13.0, 1.888888888889)
    """
    return float(_annuities(interest_rate, np.array([periods + 1.0]))[0])


def present_value(cash_flow: ArrayLike, inputs: EconomicInputs) -> NDArray[np.float64]:
    """PV = sum_{t=0}^{N} F_t / (1 + i)^t with F_t = F * seconds_per_period (eq. 3.52)."""
    per_period = np.asarray(cash_flow, dtype=float) * inputs.seconds_per_period
    return per_period * annuity_factor(inputs.interest_rate, inputs.periods)


def capital_recovery_factor(interest_rate: float, periods: int) -> float:
    """CRF = i (1+i)^N / ((1+i)^N - 1) = i / (1 - v^N) = -i / expm1(-N L); 1/N when i = 0.

    Per period, N >= 1 (NaN otherwise).

    Examples
    --------
    >>> capital_recovery_factor(0.0, 4), round(capital_recovery_factor(1e-17, 4), 12)
    (0.25, 0.25)
    """
    if periods <= 0:
        return float("nan")
    log_growth = _discount_log(interest_rate)
    if log_growth == 0.0:
        return 1.0 / periods
    return float(-interest_rate / math.expm1(-periods * log_growth))


def discounted_payback(
    cash_flow: ArrayLike, inputs: EconomicInputs, investment: ArrayLike | None = None
) -> NDArray[np.float64]:
    """Periods until the discounted cash flows repay the investment (interpolated).

    Cash flow F_t * seconds_per_period arrives at t = 0..N; NaN when it never pays back.
    ``investment`` (per cash flow, or one for all) replaces ``inputs.investment``.
    """
    per_period = np.atleast_1d(np.asarray(cash_flow, dtype=float)) * inputs.seconds_per_period
    invest = np.broadcast_to(
        np.asarray(inputs.investment if investment is None else investment, dtype=float),
        per_period.shape,
    )
    counts = np.arange(1, inputs.periods + 2, dtype=float)
    cumulative = _annuities(inputs.interest_rate, counts)  # sum_{s<=t} (1+i)^-s, t = 0..N
    discount = np.diff(cumulative, prepend=0.0)  # (1+i)^-t
    out = np.full(per_period.shape, np.nan)
    free = invest <= 0
    out[free & (per_period >= 0)] = 0.0
    positive = ~free & np.isfinite(per_period) & (per_period > 0)
    need = np.full(per_period.shape, np.inf)
    need[positive] = invest[positive] / per_period[positive]
    index = np.searchsorted(cumulative, need, side="left")
    ok = np.isfinite(need) & (index <= inputs.periods)
    idx = index[ok]
    before = np.where(idx > 0, cumulative[np.maximum(idx - 1, 0)], 0.0)
    step = discount[idx]
    out[ok] = np.where(idx > 0, idx - 1, -1) + (need[ok] - before) / step
    out[ok] = np.maximum(out[ok], 0.0)
    return out


#: IRR is searched for in (-1, IRR_MAX] per period.
IRR_MAX = 1e6


def irr(cash_flow: float, inputs: EconomicInputs) -> float:
    """Internal rate of return of [-I + P, P, ..., P] per period; NaN when there is none.

    With P = F * seconds_per_period, NPV(r) = P A(r, N) - I falls strictly with
    r for P > 0, from P (N + 1) - I at r = 0 towards P - I as r grows, so the
    IRR is its one root: found by Brent's method on a bracket, in O(1) per
    step (A in closed form), not as the roots of a degree-N polynomial.  There
    is none when P <= 0, no investment, or P >= I (it would be infinite).
    """
    from scipy.optimize import brentq

    per_period = float(cash_flow) * inputs.seconds_per_period
    # P >= I covers I <= 0 too (P > 0 there): the first flow repays it all.
    if (
        inputs.periods < 1
        or not math.isfinite(per_period)
        or per_period <= 0
        or per_period >= inputs.investment
    ):
        return float("nan")

    def npv(rate: float) -> float:
        return per_period * annuity_factor(rate, inputs.periods) - inputs.investment

    # brentq returns an end of the bracket exactly when NPV is 0 there (r = 0 included).
    if npv(0.0) < 0:
        low = -1.0 + 1e-12
        if npv(low) < 0:  # the root lies below -1 + 1e-12: no rate to report
            return float("nan")
        return float(brentq(npv, low, 0.0, xtol=1e-15, rtol=4 * np.finfo(float).eps))
    high = 1.0
    while npv(high) > 0:
        if high >= IRR_MAX:
            return float("nan")
        high = min(4 * high, IRR_MAX)
    return float(brentq(npv, 0.0, high, xtol=1e-15, rtol=4 * np.finfo(float).eps))
