"""Statistics on arrays: t-tests, factorial ANOVA, group comparison and the break-even what-if."""

from __future__ import annotations

from dataclasses import dataclass, field

__all__ = [
    "AnovaResult",
    "AnovaTerm",
    "Comparison",
    "DesignCell",
    "ErrorRow",
    "FactorCoding",
    "GroupSummary",
    "LenthEffect",
    "LenthSummary",
    "PosthocComparison",
    "SumOfSquares",
    "TTestResult",
    "TestedRow",
    "WhatIf",
]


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

    ``percent_difference[g] = 100 (mean_g - mean_ref) / |mean_ref|`` (NaN
    against a reference mean of 0); ``best_ratio[g] = best_g / best_ref``
    (the inverse when lower is better; infinite against a best of 0, NaN
    where a best is negative).  With a cost ratio X, a group that costs X
    times the reference pays off only if its best ratio exceeds X.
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
    #: A group's value in a draw: its best row's ("best") or its rows' mean ("mean").
    group_value: str | None = None
    #: How the data was read (levels spelled several ways taken as one, e.g.).
    notes: list[str] = field(default_factory=list)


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
