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
    """Money of one task plan: M profit per product, C_r system cost per s, investment.

    Attributes
    ----------
    profit_per_product : float
        M, the profit of one good product (currency).
    system_cost_per_second : float
        C_r, the running cost of the system (currency/s).
    investment : float
        I, paid at t = 0 (currency).
    interest_rate : float
        i per period (> -1).
    periods : int
        N: cash flows arrive at t = 0..N.
    seconds_per_period : float
        Seconds of production in one period.
    currency : str
        The currency's name, for the reports.

    Examples
    --------
    >>> inputs = EconomicInputs(1.2, 0.004, 90000.0, 0.004, 24, 3600.0, "USD")
    >>> inputs.periods + 1   # flows at t = 0..24
    25
    """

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
    r"""Cash flow per second of a task plan (thesis eq. 3.51, corrected).

    .. math:: F = APR \cdot M - \Big(C_r + \sum_j (1 - r_j) C_j\Big) - \sum_j \phi_j c_j

    in currency/s.  The thesis prints :math:`\prod_k (1 - r_k)`; that vanishes
    as soon as a sub-plan holds an action with r = 1, so the failure
    probability of the sub-plan, :math:`1 - \prod_k r_k = 1 - r_j`, is used.
    ``failure_rate_cost`` is the per-failure rework charged at the CTMC
    failure flow :math:`\phi_j` (see :func:`failure_flow_cost`).

    Parameters
    ----------
    apr : array_like, shape (...)
        APR (products/s).
    subplan_success : array_like, shape (..., m)
        r_j of each sub-plan.
    rework_cost_per_second : array_like, shape (..., m)
        C_j, the rework cost per second of a sub-plan's failures.
    failure_rate_cost : array_like, shape (...)
        :math:`\sum_j \phi_j c_j` (currency/s).
    inputs : EconomicInputs
        M and C_r.

    Returns
    -------
    ndarray, shape (...)
        F (currency/s).

    Examples
    --------
    0.1 * 2 - (0.05 + 0.1 * 0.01) - 0 = 0.149:

    >>> inputs = EconomicInputs(2.0, 0.05, 0.0, 0.0, 1, 1.0)
    >>> round(float(cash_flow_per_second(0.1, [0.9, 1.0], [0.01, 0.0], 0.0, inputs)), 12)
    0.149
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
    r"""Per-failure rework per second: :math:`\sum_j \pi_j (1 - r_j) / \tau_j \, c_j` (currency/s).

    :math:`\phi_j = \pi_j (1 - r_j) / \tau_j` is the rate of failures of
    sub-plan j in the stationary chain.

    Parameters
    ----------
    stationary : array_like, shape (..., m + 2)
        :math:`\pi` in state order S0, S1..Sm, S_{m+1}.
    tau, r : array_like, shape (..., m)
        Sub-plan times (s) and success rates.
    cost_per_failure : array_like, shape (..., m)
        c_j, the rework cost of one failure of sub-plan j.

    Returns
    -------
    ndarray, shape (...)
        The rework cost per second.

    Examples
    --------
    Only SP1 fails: 0.5 * 0.2 / 4 * 3 = 0.075.

    >>> cost = failure_flow_cost([0.1, 0.5, 0.3, 0.1], [4.0, 1.0], [0.8, 1.0], [3.0, 0.0])
    >>> round(float(cost), 12)
    0.075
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
    r"""The annuity factor of flows at t = 0..N.

    .. math::

        A = \sum_{t=0}^{N} (1 + i)^{-t}
          = \frac{\operatorname{expm1}(-(N+1) L)}{\operatorname{expm1}(-L)},
        \quad L = \ln(1 + i)

    and A = N + 1 when i = 0.  Equals numpy-financial's
    ``npv(i, ones(N + 1))`` without forming :math:`(1 + i)^t`, so nothing
    overflows and the ratio keeps full precision as i -> 0.

    Parameters
    ----------
    interest_rate : float
        i per period, finite and > -1.
    periods : int
        N.

    Returns
    -------
    float
        A.

    Raises
    ------
    ValueError
        ``interest_rate`` is not finite or is <= -1.

    Examples
    --------
    1 + 1/1.5 + 1/1.5^2 = 2.111... (numpy-financial's ``npv(0.5, [1, 1, 1])`` too):

    >>> annuity_factor(0.0, 12), round(annuity_factor(0.5, 2), 12)
    (13.0, 2.111111111111)
    >>> round(sum(1.5**-t for t in range(3)), 12)
    2.111111111111
    """
    return float(_annuities(interest_rate, np.array([periods + 1.0]))[0])


def present_value(cash_flow: ArrayLike, inputs: EconomicInputs) -> NDArray[np.float64]:
    r"""Present value of a constant cash flow (thesis eq. 3.52).

    .. math:: PV = \sum_{t=0}^{N} \frac{F_t}{(1 + i)^t} = F_t A(i, N), \quad F_t = F \cdot T

    with T = ``seconds_per_period`` and A the :func:`annuity_factor`.

    Parameters
    ----------
    cash_flow : array_like
        F (currency/s).
    inputs : EconomicInputs
        i, N and T.

    Returns
    -------
    ndarray
        PV (currency), the shape of ``cash_flow``.

    Examples
    --------
    0.05 currency/s over 25 hourly periods at 0.4 %: the discounted sum
    written out (numpy-financial's ``npv(0.004, [180] * 25)`` gives it too):

    >>> inputs = EconomicInputs(1.2, 0.004, 90000.0, 0.004, 24, 3600.0)
    >>> round(float(present_value(0.05, inputs)), 6)
    4291.290267
    >>> round(sum(0.05 * 3600 / 1.004**t for t in range(25)), 6)
    4291.290267
    """
    per_period = np.asarray(cash_flow, dtype=float) * inputs.seconds_per_period
    return per_period * annuity_factor(inputs.interest_rate, inputs.periods)


def capital_recovery_factor(interest_rate: float, periods: int) -> float:
    r"""Capital recovery factor: the per-period payment that repays 1 over N periods.

    .. math::

        CRF = \frac{i (1+i)^N}{(1+i)^N - 1} = \frac{i}{1 - v^N}
            = \frac{-i}{\operatorname{expm1}(-N L)}

    with v = 1 / (1 + i), L = ln(1 + i); 1/N when i = 0, NaN unless N >= 1.

    Parameters
    ----------
    interest_rate : float
        i per period, finite and > -1.
    periods : int
        N.

    Returns
    -------
    float
        CRF per period.

    Examples
    --------
    The payment whose N discounted instalments (t = 1..N) repay 1, as
    numpy-financial's ``-pmt(0.05, 10, 1)`` gives it; it stays exact as i -> 0:

    >>> crf = capital_recovery_factor(0.05, 10)
    >>> round(crf, 12), round(sum(crf / 1.05**t for t in range(1, 11)), 12)
    (0.129504574965, 1.0)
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
    r"""Periods until the discounted cash flows repay the investment (interpolated).

    Cash flow :math:`P = F \cdot T` arrives at t = 0..N; the payback is the t
    where :math:`P \sum_{s \le t} (1 + i)^{-s}` reaches I, linear between
    the periods; 0 when there is nothing to repay, NaN when it never pays
    back within N.

    Parameters
    ----------
    cash_flow : array_like
        F (currency/s).
    inputs : EconomicInputs
        I, i, N and T.
    investment : array_like or None
        Replaces ``inputs.investment`` (per cash flow, or one for all).

    Returns
    -------
    ndarray
        The payback in periods, shape of ``cash_flow`` (at least 1-d).

    Examples
    --------
    10 per period against 55 at i = 0: 50 by t = 4, 60 by t = 5, so 4.5.
    At 10 %: 47.908 by t = 5 and 53.553 by t = 6 (numpy-financial's ``npv``
    of 6 and 7 flows), so 5 + (50 - 47.908) / (53.553 - 47.908) = 5.3706:

    >>> discounted_payback(10 / 3600, EconomicInputs(1.0, 0.0, 55.0, 0.0, 24, 3600.0))
    array([4.5])
    >>> low, high = (sum(10 / 1.1**t for t in range(n)) for n in (6, 7))
    >>> round(5 + (50 - low) / (high - low), 4)
    5.3706
    >>> inputs = EconomicInputs(1.0, 0.0, 50.0, 0.1, 24, 3600.0)
    >>> round(float(discounted_payback(10 / 3600, inputs)[0]), 4)
    5.3706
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

    With P = F * seconds_per_period,
    :math:`NPV(r) = P A(r, N) - I` falls strictly with r for P > 0, from
    P (N + 1) - I at r = 0 towards P - I as r grows, so the IRR is its one
    root: found by Brent's method on a bracket, in O(1) per step (A in closed
    form), not as the roots of a degree-N polynomial.  There is none when
    P <= 0, no investment, or P >= I (it would be infinite).

    Parameters
    ----------
    cash_flow : float
        F (currency/s).
    inputs : EconomicInputs
        I, N and T.

    Returns
    -------
    float
        The IRR per period in (-1, IRR_MAX], or NaN.

    Examples
    --------
    The flows -90, 10, ..., 10 (t = 0..24) discounted at the IRR sum to 0;
    numpy-financial's ``irr`` finds the same root:

    >>> inputs = EconomicInputs(1.0, 0.0, 100.0, 0.01, 24, 3600.0)
    >>> rate = irr(10 / 3600, inputs)
    >>> round(rate, 10)
    0.0997749597
    >>> flows = [-100 + 10] + [10] * 24
    >>> abs(sum(f / (1 + rate) ** t for t, f in enumerate(flows))) < 1e-9
    True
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
