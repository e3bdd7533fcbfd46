"""Result types: plain, frozen data with no behaviour.

Every number a command reports lives in one of these types.  They are made
by the engine, the data path and the analyses, and read by the renderers and
serialisers in :mod:`collabassess.report`; none of them computes anything, so
that what a value means is decided in one place, by its producer.

Units: times in s, rates in 1/s (APR: good products per second), money in
the spec's currency.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

__all__ = [
    "ActionChange",
    "ActionCv",
    "AgentShare",
    "AnovaResult",
    "AnovaTerm",
    "BestVariant",
    "Comparison",
    "DesignCell",
    "Dominance",
    "EpisodeSubPlanTime",
    "ErrorRow",
    "ExperimentResult",
    "FactorCoding",
    "GroupSummary",
    "InputChances",
    "LenthEffect",
    "LenthSummary",
    "MeasuredStudy",
    "MeasuredSubPlan",
    "MoneyFigures",
    "MonteCarloSummary",
    "OeeSplit",
    "PartsInHorizon",
    "PlanSummary",
    "PosthocComparison",
    "RankedVariant",
    "StrategyWhatIf",
    "SubPlanResult",
    "SumOfSquares",
    "TTestResult",
    "TestedRow",
    "TimeShares",
    "VariantDecision",
    "VariantResult",
    "VariantWhatIf",
    "WhatIf",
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
    always given), ``failure_flows`` the failures per second of each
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


@dataclass(frozen=True)
class TTestResult:
    """A t-test of mean_a - mean_b; ``ci`` is the confidence interval of that difference."""

    test: str
    alternative: str
    alpha: float
    n_a: int
    n_b: int
    mean_a: float
    mean_b: float
    sd_a: float
    sd_b: float
    t: float
    df: float
    p: float
    ci: tuple[float, float]
    cohen_d: float
    verdict: str
    significant: bool
    label_a: str = "a"
    label_b: str = "b"


@dataclass(frozen=True)
class AnovaTerm:
    """One model term of a factorial ANOVA (a main effect or an interaction).

    ``effect`` (mean at high - mean at low, by least squares when unbalanced)
    and the means on/off exist for terms of two-level factors only.
    """

    term: str
    df: int
    sum_sq: float
    mean_sq: float
    F: float | None
    p: float | None
    effect: float | None
    percent_contribution: float
    mean_on: float | None
    mean_off: float | None
    percent_change: float | None
    significant: bool | None
    #: F(1 - alpha; df, df_E), the critical value for this term's own df pair.
    f_critical: float | None = None


@dataclass(frozen=True)
class SumOfSquares:
    """Degrees of freedom and sum of squares of one ANOVA row (the total, the pure error)."""

    df: int
    sum_sq: float


@dataclass(frozen=True)
class ErrorRow:
    """The error row of an ANOVA table: MS_E = SS_E / df_E (None when df_E = 0)."""

    df: int
    sum_sq: float
    mean_sq: float | None


@dataclass(frozen=True)
class TestedRow:
    """A row tested by F but not a model term: blocks, curvature, lack of fit."""

    df: int
    sum_sq: float
    F: float | None
    p: float | None


@dataclass(frozen=True)
class LenthEffect:
    """One effect under Lenth's method: its size, t = |effect| / PSE and 2 P(T_d > t)."""

    effect: float
    t: float | None
    p: float | None


@dataclass(frozen=True)
class LenthSummary:
    """Lenth's pseudo standard error, margins of error and per-effect verdicts."""

    pse: float
    margin_of_error: float
    simultaneous_margin_of_error: float
    df: float
    effects: dict[str, LenthEffect]
    method: str


@dataclass(frozen=True)
class FactorCoding:
    """How one factor was read: its levels, low and high, midpoint and half-range.

    ``low`` and ``high`` are None unless the factor has two levels, ``midpoint``
    and ``half_range`` None unless its levels are numbers.
    """

    levels: list[str]
    read_as: str
    kind: str
    low: str | None
    high: str | None
    midpoint: float | None
    half_range: float | None


@dataclass(frozen=True)
class PosthocComparison:
    """One post-hoc comparison of level b with level a of a factor (Tukey or Dunnett)."""

    test: str
    factor: str
    within: dict[str, str]
    a: str
    b: str
    mean_a: float
    mean_b: float
    mean_difference: float
    se: float
    p_adjusted: float
    ci: list[float]
    differs: bool
    ms_error: float
    df_error: int


@dataclass(frozen=True)
class DesignCell:
    """One combination of factor values: its runs, observed mean and fitted mean."""

    levels: dict[str, str]
    n: int
    mean: float
    fitted: float


@dataclass(frozen=True)
class AnovaResult:
    """ANOVA table of one factorial design (one group of ``by``).

    ``method`` says how it was computed: orthogonal contrasts for a balanced,
    complete 2^k design, else least squares (statsmodels ``ols`` and
    ``anova_lm``) with sums of squares of type ``ss_type``.
    """

    response: str
    factors: list[str]
    replicates: int
    runs: int
    terms: list[AnovaTerm]
    error: ErrorRow
    total: SumOfSquares
    alpha: float
    f_critical: float | None
    pooled: list[str]
    error_source: str
    lenth: LenthSummary | None = None
    notes: list[str] = field(default_factory=list)
    rounded_to: int | None = None
    method: str = "contrasts"
    ss_type: int | None = None
    block: TestedRow | None = None
    confounded: list[str] = field(default_factory=list)
    defining_relation: list[str] = field(default_factory=list)
    aliases: list[list[str]] = field(default_factory=list)
    curvature: TestedRow | None = None
    lack_of_fit: TestedRow | None = None
    pure_error: SumOfSquares | None = None
    coefficients: dict[str, float] = field(default_factory=dict)
    natural_coefficients: dict[str, float] | None = None
    coding: dict[str, FactorCoding] = field(default_factory=dict)
    level_means: dict[str, dict[str, float]] = field(default_factory=dict)
    posthoc: list[PosthocComparison] = field(default_factory=list)
    #: Per combination of factor values: runs, observed mean, the model's fitted mean.
    cells: list[DesignCell] = field(default_factory=list)
    centre_points: int = 0
    averaged_by: str | None = None
    #: Per run (for the residual plots): the model's fitted value and the residual.
    fitted: list[float] = field(default_factory=list, repr=False)
    residuals: list[float] = field(default_factory=list, repr=False)
    #: Per two-factor interaction of two-level factors: mean at (low|high, low|high).
    two_way_means: dict[str, dict[str, float]] = field(default_factory=dict, repr=False)


@dataclass(frozen=True)
class GroupSummary:
    """Size, mean and best value of one group of a comparison."""

    group: str
    n: int
    mean: float
    best: float
    best_row: dict[str, str]


@dataclass(frozen=True)
class Comparison:
    """Means per group, each group's mean against the reference's, and the ratio of bests.

    ``percent_difference[g] = 100 (mean_g - mean_ref) / mean_ref``;
    ``best_ratio[g] = best_g / best_ref``.  With a cost ratio X, a group that
    costs X times the reference pays off only if its best ratio exceeds X.
    """

    response: str
    by: str
    reference: str
    groups: list[GroupSummary]
    percent_difference: dict[str, float]
    best_ratio: dict[str, float]
    cost_ratio: float | None = None
    verdicts: dict[str, str] = field(default_factory=dict)
    #: From the APR bootstrap draws: P(each group's best is the best), P(each row is).
    probability_best: dict[str, float] = field(default_factory=dict)
    row_probability_best: dict[str, float] = field(default_factory=dict)
    #: In words: who wins and whether that is clear at ``level``.
    winner: str | None = None
    level: float | None = None


@dataclass(frozen=True)
class WhatIf:
    """APR of a variant as one sub-plan takes ``delta_t`` longer and succeeds with a new r."""

    task_plan: str
    variant: dict[str, bool]
    subplan: str
    tau: float
    success_base: float
    success_new: float
    apr_base: float
    apr_new_at_zero: float
    breakeven_delta_t: float
    curve: list[dict[str, float]]
    region: list[dict[str, float]]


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


@dataclass(frozen=True)
class MeasuredSubPlan:
    """An equivalent sub-plan with its measured time (s) and success rate."""

    id: str
    actions: list[str]
    time: float
    success: float


@dataclass(frozen=True)
class ActionCv:
    """The coefficient of variation an experiment's concurrent chain used for one action.

    ``source`` is "measured" (sample sd / mean of its ``observations`` times in
    the experiment), "spec" (fewer than 2 observations, or a mean of 0: the
    spec's cv) or "override" (``--cv``).
    """

    cv: float
    source: str
    observations: int


@dataclass(frozen=True)
class ExperimentResult:
    """The measured information and APR of one experiment.

    ``throughput`` is good products per second of observed (wall-clock)
    time: the Monte Carlo estimate of the APR.
    """

    experiment: str
    metadata: dict[str, str]
    task_plan: str
    variant: dict[str, bool]
    episodes: int
    subplans: list[MeasuredSubPlan]
    setup_time: float
    troubleshooting_time: float
    action_times: dict[str, float]
    action_success: dict[str, float]
    attempts: dict[str, int]
    apr: float
    states: list[str]
    state_meanings: list[str]
    stationary: list[float]
    unmeasured: list[str]
    good_products: int
    observed_time: float
    success: float
    total_time: float
    apr_per_hour: float
    throughput: float
    episode_good: list[int] = field(default_factory=list, repr=False)
    episode_time: list[float] = field(default_factory=list, repr=False)
    #: Percentile interval of the bootstrap APR draws at ``ci_level`` (1/s).
    apr_ci: tuple[float, float] | None = None
    ci_level: float | None = None
    #: The bootstrap draws themselves (joint with other experiments' draw k only by index).
    apr_draws: Any = field(default=None, repr=False, compare=False)
    #: Per action and episode, what the episodes observed (an engine ``EpisodeTally``;
    #: typed loosely because results sit below the engine): what ``trials`` extends.
    episode_tally: Any = field(default=None, repr=False, compare=False)
    semantics: str = "thesis"
    #: Under the concurrent semantics, the cv each action's time had (empty under the thesis).
    action_cv: dict[str, ActionCv] = field(default_factory=dict)


@dataclass(frozen=True)
class EpisodeSubPlanTime:
    """The wall-clock time (s) of one completed sub-plan in one episode."""

    experiment: str
    replicate: str
    subplan: str
    time: float


@dataclass(frozen=True)
class MeasuredStudy:
    """Every experiment of a CSV with its measured information and APR."""

    file: str
    metadata_columns: list[str]
    experiments: list[ExperimentResult]
    subplan_times: list[EpisodeSubPlanTime]


@dataclass(frozen=True)
class InputChances:
    """How sure a nominal evaluation is over ``draws`` joint draws of its ranged inputs.

    ``variants`` maps a variant (:meth:`key`) to its APR interval (1/s, at ``level``)
    and its P(best) by ``best_by`` over the draws; ``inputs`` counts the ranged inputs.
    """

    draws: int
    inputs: int
    level: float
    best_by: str
    variants: dict[tuple[str, tuple[tuple[str, bool], ...]], tuple[tuple[float, float], float]]

    @staticmethod
    def key(plan_id: str, variant: dict[str, bool]) -> tuple[str, tuple[tuple[str, bool], ...]]:
        """A variant's key: its task plan and its strategies' levels, sorted by name."""
        return plan_id, tuple(sorted(variant.items()))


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
