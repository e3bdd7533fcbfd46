"""Evaluated variants and plans: sub-plans, one variant's figures, rankings and summaries."""

from __future__ import annotations

from dataclasses import dataclass, field

__all__ = [
    "BestVariant",
    "Dominance",
    "MonteCarloSummary",
    "PlanSummary",
    "RankedVariant",
    "SubPlanResult",
    "VariantResult",
]


@dataclass(frozen=True)
class SubPlanResult:
    """An equivalent sub-plan: its actions, time t (s) and success rate r."""

    id: str
    actions: list[str]
    time: float
    success: float
    rework_cost_per_second: float = 0.0
    rework_cost_per_failure: float = 0.0


@dataclass(frozen=True)
class MonteCarloSummary:
    """APR (1/s) of simulated attempts with its 95 % confidence interval."""

    distribution: str
    episodes: int
    apr: float
    ci_low: float
    ci_high: float
    seed: int


@dataclass(frozen=True)
class VariantResult:
    """One task plan under one strategy variant: chain, stationary distribution, APR, money.

    ``success`` is the product of the sub-plans' r (the chance that an
    attempt yields a good product); ``total_time`` is the thesis's sum of
    the sub-plan times plus setup and troubleshooting, s; ``label`` reads
    like ``RD-T1[SA,SC]``.  Under the concurrent semantics ``states`` are the
    reachable states by name (listed up to 2,000 of them; ``state_count`` is
    given whenever one product chain was solved, and 0 for an answer by parts
    or by Monte Carlo, which solves none), ``failure_flows`` the failures per second of each
    detection action, and ``phase_notes`` say which phase-type fit holds an
    action's mean and cv where it is not plain Erlang (the fits are exact).
    ``method`` is how the APR was found, "exact" or "monte-carlo" (in words:
    ``method_detail``); a Monte Carlo APR has its 95 % interval ``apr_ci``.
    """

    task_plan: str
    variant: dict[str, bool]
    applied: list[str]
    pattern: str
    systems: dict[str, str]
    subplans: list[SubPlanResult]
    setup_time: float
    troubleshooting_time: float
    states: list[str]
    state_meanings: list[str]
    stationary: list[float]
    stationary_method: str
    apr: float
    apr_per_hour: float
    success: float
    total_time: float
    label: str
    economics: dict[str, float] | None = None
    generator: list[list[float]] | None = field(default=None, repr=False)
    semantics: str = "thesis"
    state_count: int = 0
    phase_notes: list[str] = field(default_factory=list)
    failure_flows: dict[str, float] | None = None
    monte_carlo: MonteCarloSummary | None = None
    method: str = "exact"
    method_detail: str = ""
    apr_ci: tuple[float, float] | None = None


@dataclass(frozen=True)
class RankedVariant:
    """A place in the ranking of every variant of every plan (1 = best).

    Ranked by APR unless ``evaluate --rank-by`` says otherwise; the money
    figures are None when the spec has no economics (``payback_periods`` is
    NaN when it never pays back, ``cost_per_part`` when APR = 0).
    """

    rank: int
    task_plan: str
    variant: dict[str, bool]
    apr: float
    npv: float | None = None
    cost_per_part: float | None = None
    payback_periods: float | None = None


@dataclass(frozen=True)
class BestVariant:
    """The best variant of one configuration (task plan), its APR (1/s) and NPV."""

    apr: float
    variant: dict[str, bool]
    npv: float | None = None


@dataclass(frozen=True)
class PlanSummary:
    """What a sweep saw of one task plan's variants, whether or not each is shown.

    ``quartiles`` are (Q1, median, Q3) of the APR (1/s): exact (numpy's linear
    interpolation) when ``quartiles_exact``, else within a relative
    ``quartiles_relative_error`` of the nearest-rank value.
    """

    task_plan: str
    variants: int
    shown: int
    best: BestVariant
    worst: BestVariant
    quartiles: tuple[float, float, float]
    quartiles_exact: bool
    quartiles_relative_error: float = 0.0


@dataclass(frozen=True)
class Dominance:
    """Best variant of each configuration (by ``rank_by``) and the leader's APR over each one's.

    ``ratio_to_best`` is always a ratio of APRs (products), whatever ranks.
    """

    best: dict[str, BestVariant]
    leader: str | None
    ratio_to_best: dict[str, float]
    rank_by: str = "apr"
