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
    """t-test of mean(a) - mean(b): Student, Welch, or paired.

    Student: t = (m_a - m_b) / (s_p sqrt(1/n_a + 1/n_b)) on n_a + n_b - 2
    degrees of freedom; Welch: se^2 = s_a^2/n_a + s_b^2/n_b with the
    Welch-Satterthwaite df; paired: t = mean(d) / (sd(d) / sqrt(n)) on n - 1,
    d = a - b, pairs in the order given.

    Parameters
    ----------
    a, b : array (n_a,), (n_b,)
        The two samples (same length and order when ``paired_samples``).
    alternative : "two-sided", "less" or "greater"
        The alternative hypothesis about mean(a) - mean(b).

    Examples
    --------
    >>> r = ttest([5.0, 6.5, 7.0], [1.0, 2.0, 3.0], paired_samples=True)
    >>> r.test, r.df, round(r.t, 6), round(r.cohen_d, 2)   # d = 4, 4.5, 4
    ('paired', 2.0, 25.0, 14.43)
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

    Examples
    --------
    >>> r = ttest_from_stats(8.211, 0.241, 50, 6.791, 0.202, 50)   # thesis Table 4.4, SP3
    >>> r.p < 1e-50
    True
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
    """Factorial ANOVA: a balanced 2^k by contrasts, any other design by least squares.

    2^k: contrast_T = sum(y prod x_f), effect_T = contrast_T / (n 2^(k-1)),
    SS_T = contrast_T^2 / (n 2^k), left-out terms pooled as error.  Other
    factors (or those named ``categorical`` / ``continuous``) are read as the
    command line reads them (:func:`collabassess.analysis.design.code_design`)
    and fitted by least squares (``analysis.linear_anova``).

    Parameters
    ----------
    data : DataFrame or mapping of columns
        One row per run: the response column and one column per factor.
    terms : text such as ``"SA,SB,SA:SB"``, or tuples of factor names
        The model; the other terms are pooled as error.
    categorical, continuous : factors read as categorical, or as one linear column.
    ss_type, posthoc : 1 (in the order of ``factors``), 2 or 3; ``"tukey"``/``"dunnett"``.

    Examples
    --------
    >>> runs = {"A": [0, 1, 0, 1], "B": [0, 0, 1, 1], "y": [28.0, 36.0, 18.0, 31.0]}
    >>> table = anova(runs, ["A", "B"], "y", terms="A,B")
    >>> [(t.term, t.effect) for t in table.terms]
    [('A', 10.5), ('B', -7.5)]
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
    """Group means, percent difference to the reference group, best values and their ratio.

    Examples
    --------
    >>> c = compare([0.04, 0.03, 0.02, 0.025], ["RD", "RD", "RS", "RS"], reference="RS",
    ...             cost_ratio=1.5)
    >>> round(c.best_ratio["RD"], 3), c.verdicts["RD"].split(":")[0]
    (1.6, 'worth it')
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
    """APR as sub-plan ``subplan`` (0-based) takes dt longer with success ``success``.

    APR(dt) = R(r_new) / (E0(r_new) + P_j dt) with P_j = prod_{i<j} r_i; the
    break-even dt* solves APR(dt*) = APR_base.

    Examples
    --------
    >>> w = whatif([3.0, 2.0], [0.9, 1.0], 1.0, 5.0, 0, success=1.0)
    >>> round(w.apr_base, 5), round(w.breakeven_delta_t, 4)   # 0.9 / 5.4; (6 - 5) / 1
    (0.16667, 1.0)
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
    """The exact gradient of the thesis APR in each sub-plan's time and success rate.

    APR = R / E (docs/model.md); the result holds ``apr``, ``d_tau`` and ``d_r``
    (shape (m,)), ``d_setup`` and ``d_troubleshooting``; an elasticity is
    ``tau * d_tau / apr``.

    Parameters
    ----------
    tau, r : array (m,)
        Equivalent sub-plan times (s, > 0) and success rates in [0, 1].
    setup_time, troubleshooting_time : float
        t0 and tR (s, > 0).

    Examples
    --------
    >>> g = apr_sensitivity([4.0, 1.0], [0.8, 1.0], 1.0, 10.0)
    >>> round(g.apr, 6), [round(float(v), 6) for v in g.d_tau]
    (0.114286, [-0.016327, -0.013061])
    """
    from collabassess.markov.sensitivity import apr_gradient

    return apr_gradient(
        np.asarray(tau, dtype=float), np.asarray(r, dtype=float), setup_time, troubleshooting_time
    )
