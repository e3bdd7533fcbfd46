"""Money of the decision: what each strategy costs, cost per part, and break-evens.

A strategy that is on in a variant (as a factor at its "on" level, or always,
through the plan's ``apply``) adds its running cost
c_s = ``cost_per_second`` + ``cost_per_period`` / T (T = ``seconds_per_period``)
to the system cost C_r of that variant and its ``investment`` I_s to the
investment paid at t = 0.

Units: money in the spec's currency, per-second figures in currency/s, APR in
good products/s.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from collabassess.economics.cashflow import (
    EconomicInputs,
    annuity_factor,
    capital_recovery_factor,
)
from collabassess.exception import ParameterError
from collabassess.taskspec.models import Strategy

__all__ = [
    "StrategyMoney",
    "breakeven_investment",
    "breakeven_running_cost",
    "cost_per_part",
    "npv_slope_per_running_cost",
    "strategy_money",
    "strategy_running_cost",
]


def strategy_running_cost(strategy: Strategy, seconds_per_period: float) -> float:
    """c_s = ``cost_per_second`` + ``cost_per_period`` / T, currency/s."""
    return strategy.cost_per_second + strategy.cost_per_period / seconds_per_period


@dataclass(frozen=True)
class StrategyMoney:
    """Per variant row: the running cost (currency/s) and investment of the strategies on."""

    cost_per_second: NDArray[np.float64]
    investment: NDArray[np.float64]


def strategy_money(
    strategies: Mapping[str, Strategy],
    factors: Sequence[str],
    applied: Sequence[str],
    variants: ArrayLike,
    seconds_per_period: float,
) -> StrategyMoney:
    """Sum c_s and I_s over the strategies on in each variant.

    ``variants`` has shape (n, len(factors)): the factor levels of each row;
    the ``applied`` strategies are on in every row.
    """
    levels = np.asarray(variants, dtype=float)
    if levels.ndim != 2 or levels.shape[1] != len(factors):
        raise ParameterError(
            f"variants must have shape (n, {len(factors)}), got {levels.shape}",
            parameter="variants",
        )
    rate = np.array([strategy_running_cost(strategies[f], seconds_per_period) for f in factors])
    invest = np.array([strategies[f].investment for f in factors], dtype=float)
    fixed_rate = sum(strategy_running_cost(strategies[s], seconds_per_period) for s in applied)
    fixed_invest = sum(strategies[s].investment for s in applied)
    return StrategyMoney(
        cost_per_second=fixed_rate + levels @ rate,
        investment=fixed_invest + levels @ invest,
    )


def cost_per_part(
    running_cost_per_second: ArrayLike,
    apr: ArrayLike,
    investment: ArrayLike,
    inputs: EconomicInputs,
) -> NDArray[np.float64]:
    """Currency per good product: running cost / APR + I * CRF(i, N) / (APR * T).

    ``running_cost_per_second`` is C_r + sum c_s + the expected rework cost per
    second (sum_j (1 - r_j) C_j + sum_j phi_j c_j).  The investment I is spread
    over the N periods by the capital recovery factor (the equal payment per
    period whose present value over periods 1..N is I), and each period makes
    APR * T good products.  NaN (null in JSON) when APR = 0, and when N = 0 with
    an investment: there is no period to recover it in.
    """
    cost = np.asarray(running_cost_per_second, dtype=float)
    rate = np.asarray(apr, dtype=float)
    invest = np.broadcast_to(np.asarray(investment, dtype=float), rate.shape)
    out = np.full(np.broadcast(cost, rate).shape, np.nan)
    ok = rate > 0
    out[ok] = (np.broadcast_to(cost, rate.shape)[ok]) / rate[ok]
    paid = ok & (invest > 0)
    if inputs.periods < 1:
        out[paid] = np.nan
        return out
    crf = capital_recovery_factor(inputs.interest_rate, inputs.periods)
    out[paid] += invest[paid] * crf / (rate[paid] * inputs.seconds_per_period)
    return out


def npv_slope_per_running_cost(inputs: EconomicInputs) -> float:
    """dNPV/dc = -T A(i, N): NPV falls by T A per currency/s of running cost (A >= 1)."""
    return -inputs.seconds_per_period * annuity_factor(inputs.interest_rate, inputs.periods)


def breakeven_investment(npv_on: float, npv_off: float, investment_on: float) -> float:
    """The largest investment of a strategy at which NPV with it >= NPV without it.

    NPV with it is I_s-linear with slope -1 (I_s is paid once, at t = 0, and
    nothing else depends on it): NPV_on(I) = NPV_on - (I - I_s), so
    I* = I_s + NPV_on - NPV_off.  Negative: it does not pay even if free.
    """
    return investment_on + (npv_on - npv_off)


def breakeven_running_cost(
    npv_on: float, npv_off: float, running_cost_on: float, inputs: EconomicInputs
) -> float:
    """The largest running cost (currency/s) of a strategy at which it still pays back.

    NPV with it is linear in its running cost c with slope -T A (c lowers every
    period's flow by c T, discounted over t = 0..N): c* = c_s + (NPV_on - NPV_off) / (T A).
    """
    return running_cost_on - (npv_on - npv_off) / npv_slope_per_running_cost(inputs)
