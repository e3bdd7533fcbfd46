"""What a new action or strategy must achieve, with the money it moves."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = [
    "ActionChange",
    "MoneyFigures",
    "StrategyWhatIf",
    "VariantWhatIf",
]


@dataclass(frozen=True)
class MoneyFigures:
    """APR (1/s) and the money of one variant: NPV, payback (periods), cost per part.

    The money figures are None without economics; ``payback_periods`` is NaN
    when it never pays back, ``cost_per_part`` when APR = 0.
    """

    apr: float
    npv: float | None = None
    payback_periods: float | None = None
    cost_per_part: float | None = None
    cash_flow_per_second: float | None = None
    investment: float | None = None


def _npv_change(before: MoneyFigures, after: MoneyFigures) -> float | None:
    """NPV after minus NPV before (None without economics)."""
    if before.npv is None or after.npv is None:
        return None
    return after.npv - before.npv


@dataclass(frozen=True)
class ActionChange:
    """An action's base information changed for a what-if (``field`` is time or success)."""

    action: str
    field: str
    before: float
    after: float


@dataclass(frozen=True)
class StrategyWhatIf:
    """A strategy as a whole, off against on, in one variant of a task plan.

    ``variant`` holds the other factors' levels.  NPV is linear in the
    strategy's investment (slope -1) and in its running cost per second (slope
    ``npv_per_running_cost`` = -T A), so the break-evens are exact: the largest
    investment (at the strategy's running cost) and the largest running cost
    per second (at its investment) with NPV with it >= NPV without; negative
    when it does not pay even for nothing.  ``changed`` is an action what-if
    applied to both sides first.  ``payback_periods`` is how fast the strategy
    repays its own investment.
    """

    task_plan: str
    strategy: str
    name: str
    variant: dict[str, bool]
    semantics: str
    currency: str
    off: MoneyFigures
    on: MoneyFigures
    investment: float
    running_cost_per_second: float
    breakeven_investment: float | None
    breakeven_running_cost_per_second: float | None
    npv_per_running_cost: float | None
    seconds_per_period: float | None
    changed: ActionChange | None = None
    #: Discounted payback (periods) of the strategy's own investment from the extra
    #: cash flow it brings; NaN when it never pays back.
    payback_periods: float | None = None

    @property
    def apr_change(self) -> float:
        """APR with the strategy minus APR without (1/s)."""
        return self.on.apr - self.off.apr

    @property
    def npv_change(self) -> float | None:
        """NPV with the strategy minus NPV without (None without economics)."""
        return _npv_change(self.off, self.on)

    @property
    def running_cost_per_period(self) -> float:
        """The strategy's running cost over one period (0 without economics)."""
        return self.running_cost_per_second * (self.seconds_per_period or 0.0)

    @property
    def breakeven_running_cost_per_period(self) -> float | None:
        """The break-even running cost over one period (None without economics)."""
        if self.breakeven_running_cost_per_second is None:
            return None
        return self.breakeven_running_cost_per_second * (self.seconds_per_period or 0.0)


@dataclass(frozen=True)
class VariantWhatIf:
    """One variant of a task plan before and after an action's information changes."""

    task_plan: str
    variant: dict[str, bool]
    semantics: str
    currency: str
    changed: ActionChange
    before: MoneyFigures
    after: MoneyFigures

    @property
    def apr_change(self) -> float:
        """APR after minus APR before (1/s)."""
        return self.after.apr - self.before.apr

    @property
    def npv_change(self) -> float | None:
        """NPV after minus NPV before (None without economics)."""
        return _npv_change(self.before, self.after)
