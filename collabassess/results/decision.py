"""The decision figures: parts in a horizon, where the time goes, OEE and each agent's share."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = [
    "AgentShare",
    "OeeSplit",
    "PartsInHorizon",
    "TimeShares",
    "VariantDecision",
]


@dataclass(frozen=True)
class PartsInHorizon:
    """N(T), the good products in a horizon of ``seconds`` (s), from a ``start``.

    ``start`` is ``cold`` (in S0, setup first) or ``steady`` (the stationary
    distribution).  ``expected`` and ``sd`` are E[N(T)] and its standard deviation
    (products); ``p_at_least`` P(N(T) >= target) (None without a target);
    ``first_product_time`` E[time to the first good product] (s, inf when none can
    come).  ``method`` says how it was computed; ``steps`` the uniformisation steps
    (0 for the renewal limit) and ``neglected`` the probability mass the exact method
    left out (NaN for the renewal limit).  ``renewal_expected`` and ``renewal_sd`` are
    the large-T limits T / mu + c and sqrt(T sigma^2 / mu^3), for comparison.
    """

    seconds: float
    start: str
    expected: float
    sd: float
    target: int | None
    p_at_least: float | None
    first_product_time: float
    method: str
    steps: int
    neglected: float
    renewal_expected: float
    renewal_sd: float


@dataclass(frozen=True)
class TimeShares:
    """Long-run shares of time (sum 1): setup, troubleshooting, and work on attempts.

    ``productive`` is work on attempts that end in a good product, ``wasted`` work on
    attempts that fail (or end in a bad product).
    """

    setup: float
    troubleshooting: float
    productive: float
    wasted: float


@dataclass(frozen=True)
class OeeSplit:
    """APR against the ideal rate 1 / sum(tau): availability x performance x quality.

    ``ideal_rate`` in products per s; ``oee`` = APR / ideal_rate.
    """

    availability: float
    performance: float
    quality: float
    oee: float
    ideal_rate: float


@dataclass(frozen=True)
class AgentShare:
    """Long-run share of time an agent (or one manipulator) is busy, and idle = 1 - busy."""

    busy: float
    idle: float


@dataclass(frozen=True)
class VariantDecision:
    """What a variant means for a shift: parts in a horizon, where the time goes, who waits.

    ``agents`` is keyed by lane executor (``agent.manipulator`` or ``agent``) and by the
    people that robot actions are bonded to.
    """

    task_plan: str
    variant: dict[str, bool]
    label: str
    horizon: PartsInHorizon | None = None
    time_shares: TimeShares | None = None
    oee: OeeSplit | None = None
    agents: dict[str, AgentShare] | None = None
