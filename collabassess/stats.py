"""The cross-analyses of a study on arrays and pandas DataFrames.

A flat facade: each function takes plain numbers (numpy arrays, sequences or
a DataFrame) and returns a typed result from :mod:`collabassess.results`.
Reading files is the command line's business (``collabassess ttest``,
``anova``, ``compare``, ``whatif`` read CSVs and call these).

Examples
--------
>>> from collabassess import stats
>>> result = stats.ttest([8.1, 8.3, 8.2, 8.0], [6.8, 6.7, 6.9, 6.8])
>>> result.test, result.verdict
('student', 'differs')
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from collabassess.analysis.anova import factorial_anova, parse_terms, round_half_up
from collabassess.analysis.compare import compare_groups
from collabassess.analysis.ttest import Alternative, from_stats, paired, two_sample
from collabassess.analysis.whatif import whatif as _whatif
from collabassess.exception import AnalysisError
from collabassess.levels import parse_level
from collabassess.results import AnovaResult, Comparison, TTestResult, WhatIf

if TYPE_CHECKING:
    import pandas as pd

    from collabassess.markov.sensitivity import AprGradient

__all__ = ["anova", "apr_sensitivity", "compare", "ttest", "ttest_from_stats", "whatif"]


def ttest(
    a: ArrayLike,
    b: ArrayLike,
    *,
    paired_samples: bool = False,
    welch: bool = False,
    alternative: Alternative = "two-sided",
    alpha: float = 0.05,
    label_a: str = "a",
    label_b: str = "b",
) -> TTestResult:
    r"""t-test of mean(a) - mean(b): Student, Welch, or paired.

    Student: :math:`t = (m_a - m_b) / (s_p \sqrt{1/n_a + 1/n_b})` on
    :math:`n_a + n_b - 2` degrees of freedom, with the pooled variance
    :math:`s_p^2 = ((n_a - 1) s_a^2 + (n_b - 1) s_b^2) / (n_a + n_b - 2)`.
    Welch: :math:`se^2 = s_a^2/n_a + s_b^2/n_b` with the Welch-Satterthwaite
    df.  Paired: :math:`t = \bar d / (s_d / \sqrt n)` on n - 1 df, d = a - b,
    pairs in the order given.  Cohen's d is the difference over the pooled
    (paired: the differences') standard deviation.

    Parameters
    ----------
    a, b : array_like, shape (n_a,) and (n_b,)
        The two samples (same length and order when ``paired_samples``).
    paired_samples : bool, default False
        Test the differences a - b of paired observations.
    welch : bool, default False
        Welch's unequal-variance test (two independent samples only).
    alternative : {"two-sided", "less", "greater"}
        The alternative hypothesis about mean(a) - mean(b).
    alpha : float, default 0.05
        Significance level of the verdict and the (1 - alpha) interval.
    label_a, label_b : str
        Names of the samples in the result and its verdict.

    Returns
    -------
    TTestResult
        t, df, p, the confidence interval of the difference, Cohen's d and the
        verdict (``"differs"`` when p < alpha).

    Raises
    ------
    AnalysisError
        ``welch=True`` with ``paired_samples=True``, or samples too small.

    Examples
    --------
    The same numbers as scipy's ``ttest_ind`` and ``ttest_rel``:

    >>> from scipy import stats as sp
    >>> a, b = [8.1, 8.3, 8.2, 8.0], [6.8, 6.7, 6.9, 6.8]
    >>> r = ttest(a, b)
    >>> r.test, r.df, round(r.t, 6), round(float(sp.ttest_ind(a, b).statistic), 6)
    ('student', 6.0, 17.675649, 17.675649)
    >>> r = ttest([5.0, 6.5, 7.0], [1.0, 2.0, 3.0], paired_samples=True)
    >>> r.test, r.df, round(r.t, 6), round(r.cohen_d, 2)   # d = 4, 4.5, 4
    ('paired', 2.0, 25.0, 14.43)
    >>> round(r.p, 8), round(float(sp.ttest_rel([5.0, 6.5, 7.0], [1.0, 2.0, 3.0]).pvalue), 8)
    (0.00159617, 0.00159617)
    """
    a_values = np.asarray(a, dtype=float)
    b_values = np.asarray(b, dtype=float)
    if paired_samples:
        if welch:
            raise AnalysisError(
                "welch=True is for two independent samples; a paired test has "
                "one sample of differences"
            )
        return paired(
            a_values,
            b_values,
            alternative=alternative,
            alpha=alpha,
            label_a=label_a,
            label_b=label_b,
        )
    return two_sample(
        a_values,
        b_values,
        welch=welch,
        alternative=alternative,
        alpha=alpha,
        label_a=label_a,
        label_b=label_b,
    )


def ttest_from_stats(
    mean_a: float,
    sd_a: float,
    n_a: int,
    mean_b: float,
    sd_b: float,
    n_b: int,
    *,
    welch: bool = False,
    alternative: Alternative = "two-sided",
    alpha: float = 0.05,
) -> TTestResult:
    """Two-sample t-test from published means, standard deviations and sample sizes.

    The statistic of :func:`ttest` computed from the summary figures alone:
    :math:`t = (m_a - m_b) / se`, Student's pooled or Welch's separate
    variances.

    Parameters
    ----------
    mean_a, sd_a, n_a : float, float, int
        Mean, sample standard deviation (n - 1 divisor) and size of sample a.
    mean_b, sd_b, n_b : float, float, int
        The same for sample b.
    welch : bool, default False
        Welch's unequal-variance test with the Welch-Satterthwaite df.
    alternative : {"two-sided", "less", "greater"}
        The alternative hypothesis about mean_a - mean_b.
    alpha : float, default 0.05
        Significance level of the verdict and the (1 - alpha) interval.

    Returns
    -------
    TTestResult
        As :func:`ttest` returns it.

    Examples
    --------
    The thesis Table 4.4 (SP3), and a Welch test matching scipy's
    ``ttest_ind_from_stats(..., equal_var=False)``:

    >>> r = ttest_from_stats(8.211, 0.241, 50, 6.791, 0.202, 50)
    >>> round(r.t, 4), r.df, r.p < 1e-50
    (31.9307, 98.0, True)
    >>> r = ttest_from_stats(10, 2, 10, 8, 3, 12, welch=True)
    >>> round(r.t, 6), round(r.df, 4), round(r.p, 6)
    (1.86501, 19.1905, 0.077546)
    """
    return from_stats(
        mean_a, sd_a, n_a, mean_b, sd_b, n_b, welch=welch, alternative=alternative, alpha=alpha
    )


def _levels(values: Sequence[Any], factor: str) -> np.ndarray:
    out = np.zeros(len(values), dtype=bool)
    for i, value in enumerate(values):
        level = parse_level(value)
        if level is None:
            raise AnalysisError(
                f"row {i}: {value!r} is not a two-level value of factor "
                f"{factor!r}; write 1/0, +/-, true/false, on/off or yes/no"
            )
        out[i] = level
    return out


def _text(value: Any) -> str:
    """A factor value as text: 2.0 -> "2" (numbers read back from a DataFrame)."""
    if isinstance(value, float) and value.is_integer():
        return str(int(value))
    return str(value)


def anova(
    data: pd.DataFrame | Mapping[str, ArrayLike],
    factors: Sequence[str],
    response: str = "apr",
    *,
    terms: str | Sequence[tuple[str, ...]] | None = None,
    alpha: float = 0.05,
    round_digits: int | None = None,
    categorical: Sequence[str] = (),
    continuous: Sequence[str] = (),
    ss_type: int = 3,
    posthoc: str | None = None,
) -> AnovaResult:
    r"""Factorial ANOVA: a balanced 2^k by contrasts, any other design by least squares.

    For a balanced two-level design with n replicates the contrast of a term
    T is :math:`C_T = \sum_i y_i \prod_{f \in T} x_{if}` (x = +1/-1), its
    effect :math:`C_T / (n 2^{k-1})` and its sum of squares
    :math:`SS_T = C_T^2 / (n 2^k)`; terms left out of the model are pooled
    as error, and :math:`F = MS_T / MS_E`.  Other factors (or those named
    ``categorical`` / ``continuous``) are read as the command line reads them
    (:func:`collabassess.analysis.design.code_design`) and fitted by least
    squares (:mod:`collabassess.analysis.linear_anova`).

    Parameters
    ----------
    data : DataFrame or mapping of str to array_like
        One row per run: the response column and one column per factor.
    factors : sequence of str
        The factor columns.
    response : str, default "apr"
        The response column.
    terms : str such as ``"SA,SB,SA:SB"``, sequence of tuples of str, or None
        The model (None: every term); the other terms are pooled as error.
    alpha : float, default 0.05
        Significance level of the F tests.
    round_digits : int or None
        Round the response half-up to this many decimals first (as the thesis
        tables do).
    categorical, continuous : sequence of str
        Factors read as categorical, or as one linear column.
    ss_type : {1, 2, 3}, default 3
        Type of sums of squares (1: in the order of ``factors``).
    posthoc : {"tukey", "dunnett"} or None
        Comparisons between the levels of every factor not read as continuous.

    Returns
    -------
    AnovaResult
        One :class:`~collabassess.results.AnovaTerm` per model term, the error
        and total rows, and the coding of each factor.

    Examples
    --------
    A 2^2 design with one replicate: :math:`C_A = 36 + 31 - 28 - 18 = 21`,
    effect 21 / 2 = 10.5, :math:`SS_A = 21^2 / 4 = 110.25`; the AB term is
    the error, :math:`SS_E = (28 - 36 - 18 + 31)^2 / 4 = 6.25`.

    >>> runs = {"A": [0, 1, 0, 1], "B": [0, 0, 1, 1], "y": [28.0, 36.0, 18.0, 31.0]}
    >>> table = anova(runs, ["A", "B"], "y", terms="A,B")
    >>> [(t.term, t.effect, t.sum_sq) for t in table.terms], table.error.sum_sq
    ([('A', 10.5, 110.25), ('B', -7.5, 56.25)], 6.25)
    >>> runs = {"m": [1, 2, 3] * 2, "y": [4.0, 6.0, 9.0, 5.0, 6.0, 10.0]}
    >>> one_way = anova(runs, ["m"], "y")
    >>> one_way.terms[0].df, one_way.coding["m"].kind
    (2, 'categorical')
    """
    columns = {name: list(np.asarray(data[name]).tolist()) for name in (*factors, response)}
    y = np.asarray(columns[response], dtype=float)
    if round_digits is not None:
        y = np.array([round_half_up(v, round_digits) for v in y])
    model = parse_terms(terms, factors) if isinstance(terms, str) else terms
    general = categorical or continuous or posthoc or ss_type != 3
    if general or any(parse_level(v) is None for f in factors for v in columns[f]):
        from collabassess.analysis.design import code_design
        from collabassess.analysis.linear_anova import analyse_design

        texts = {f: [_text(v) for v in columns[f]] for f in factors}
        design = code_design(texts, factors, categorical=categorical, continuous=continuous)
        return analyse_design(y, design, response=response, terms=model, ss_type=ss_type,
                              alpha=alpha, posthoc=posthoc, rounded_to=round_digits)  # fmt: skip
    levels = (
        np.stack([_levels(columns[f], f) for f in factors], axis=1)
        if factors
        else np.zeros((len(y), 0), dtype=bool)
    )
    return factorial_anova(
        y, levels, factors, response=response, terms=model, alpha=alpha, rounded_to=round_digits
    )


def compare(
    values: ArrayLike,
    groups: Sequence[str],
    *,
    response: str = "apr",
    reference: str | None = None,
    cost_ratio: float | None = None,
) -> Comparison:
    r"""Group means, percent difference to the reference group, best values and their ratio.

    For each group g: :math:`100 (\bar y_g - \bar y_{ref}) / \bar y_{ref}`
    and the ratio of best values :math:`\max y_g / \max y_{ref}`; with a
    ``cost_ratio`` a group is "worth it" when its best ratio exceeds it.

    Parameters
    ----------
    values : array_like, shape (n,)
        The response of each row.
    groups : sequence of str, length n
        The group of each row.
    response : str, default "apr"
        The response's name in the result.
    reference : str or None
        The reference group (None: the first group seen).
    cost_ratio : float or None
        Cost of a group relative to the reference, for the verdicts.

    Returns
    -------
    Comparison
        Group summaries, percent differences, best ratios and verdicts.

    Raises
    ------
    AnalysisError
        ``values`` and ``groups`` differ in length.

    Examples
    --------
    Means 0.035 and 0.0225: +55.56 %; best values 0.04 / 0.025 = 1.6 > 1.5.

    >>> c = compare([0.04, 0.03, 0.02, 0.025], ["RD", "RD", "RS", "RS"], reference="RS",
    ...             cost_ratio=1.5)
    >>> round(c.percent_difference["RD"], 2), round(c.best_ratio["RD"], 3)
    (55.56, 1.6)
    >>> c.verdicts["RD"].split(":")[0]
    'worth it'
    """
    numbers = [float(v) for v in np.asarray(values, dtype=float)]
    rows = [{"group": str(g)} for g in groups]
    if len(rows) != len(numbers):
        raise AnalysisError(
            f"values and groups must have the same length, got {len(numbers)} and {len(rows)}"
        )
    return compare_groups(rows, numbers, "group", response, reference, cost_ratio)


def whatif(
    tau: ArrayLike,
    r: ArrayLike,
    setup_time: float,
    troubleshooting_time: float,
    subplan: int,
    *,
    success: float | None = None,
    max_delta: float | None = None,
) -> WhatIf:
    r"""APR as sub-plan ``subplan`` (0-based) takes dt longer with success ``success``.

    With :math:`R = \prod_i r_i` and the expected attempt time
    :math:`E_0 = \sum_j P_j \tau_j + (1 - P_m)(t_R + t_0)`,
    :math:`P_j = \prod_{i<j} r_i`, the what-if APR is
    :math:`APR(\Delta t) = R(r_{new}) / (E_0(r_{new}) + P_j \Delta t)`; the
    break-even :math:`\Delta t^*` solves :math:`APR(\Delta t^*) = APR_{base}`.

    Parameters
    ----------
    tau, r : array_like, shape (m,)
        Equivalent sub-plan times (s) and success rates.
    setup_time, troubleshooting_time : float
        t0 and tR (s).
    subplan : int
        The sub-plan that changes (0-based).
    success : float or None
        Its new success rate (None: unchanged).
    max_delta : float or None
        The end of the curve's dt axis (None: chosen from the break-even).

    Returns
    -------
    WhatIf
        Base APR, the APR at dt = 0, the break-even dt and the curve.

    Examples
    --------
    Base: R = 0.9, :math:`E_0 = 3 + 0.9 \cdot 2 + 0.1 (5 + 1) = 5.4`, APR =
    0.9 / 5.4 = 1/6; with r_0 = 1, E_0 = 5 and APR = 1/5 at dt = 0, and
    dt* = (1 / (1/6) - 5) / 1 = 1 s.

    >>> w = whatif([3.0, 2.0], [0.9, 1.0], 1.0, 5.0, 0, success=1.0)
    >>> round(w.apr_base, 5), round(w.apr_new_at_zero, 5), round(w.breakeven_delta_t, 4)
    (0.16667, 0.2, 1.0)
    """
    return _whatif(
        np.asarray(tau, dtype=float),
        np.asarray(r, dtype=float),
        setup_time,
        troubleshooting_time,
        subplan,
        success,
        max_delta,
    )


def apr_sensitivity(
    tau: ArrayLike, r: ArrayLike, setup_time: float, troubleshooting_time: float
) -> AprGradient:
    r"""The exact gradient of the thesis APR in each sub-plan's time and success rate.

    APR = R / E (docs/model.md); the derivatives are analytic, e.g.
    :math:`\partial APR / \partial \tau_j = -R P_j / E^2`; an elasticity is
    ``tau * d_tau / apr``.

    Parameters
    ----------
    tau, r : array_like, shape (m,)
        Equivalent sub-plan times (s, > 0) and success rates in [0, 1].
    setup_time, troubleshooting_time : float
        t0 and tR (s, > 0).

    Returns
    -------
    AprGradient
        ``apr``, ``d_tau`` and ``d_r`` (shape (m,)), ``d_setup`` and
        ``d_troubleshooting``.

    Examples
    --------
    The gradient matches a central finite difference:

    >>> g = apr_sensitivity([4.0, 1.0], [0.8, 1.0], 1.0, 10.0)
    >>> round(g.apr, 6), [round(float(v), 6) for v in g.d_tau]
    (0.114286, [-0.016327, -0.013061])
    >>> h = 1e-6
    >>> up = apr_sensitivity([4.0 + h, 1.0], [0.8, 1.0], 1.0, 10.0).apr
    >>> down = apr_sensitivity([4.0 - h, 1.0], [0.8, 1.0], 1.0, 10.0).apr
    >>> round((up - down) / (2 * h), 6)
    -0.016327
    """
    from collabassess.markov.sensitivity import apr_gradient

    return apr_gradient(
        np.asarray(tau, dtype=float), np.asarray(r, dtype=float), setup_time, troubleshooting_time
    )
