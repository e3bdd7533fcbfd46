"""Two-sample (Student, Welch) and paired t-tests, from data or from summary statistics."""

from __future__ import annotations

import dataclasses
import math
from typing import Literal, get_args

import numpy as np

from collabassess.analysis.significance import check_alpha
from collabassess.exception import AnalysisError
from collabassess.results import TTestResult

__all__ = [
    "CONSTANT_DIFFERENT",
    "CONSTANT_EQUAL",
    "DIFFERENT",
    "PAIRS_EQUAL",
    "PAIRS_SHIFTED",
    "SAME",
    "Alternative",
    "from_stats",
    "paired",
    "two_sample",
]

Alternative = Literal["two-sided", "less", "greater"]
SAME = "no evidence the two differ — consistent with one population"
DIFFERENT = "differs"
CONSTANT_EQUAL = (
    "undefined: both samples are constant (and equal), so there is no variation to test"
)
CONSTANT_DIFFERENT = "differs: both samples are constant and their values differ"
PAIRS_EQUAL = "undefined: every pair has the same two values, so there is no variation to test"
PAIRS_SHIFTED = "differs: every pair differs by the same amount"


def _check_options(alpha: float, alternative: str) -> None:
    check_alpha(alpha)
    if alternative not in get_args(Alternative):
        raise AnalysisError(
            f"alternative must be 'two-sided', 'less' or 'greater', got {alternative!r}"
        )


def _interval(
    diff: float, se: float, df: float, alpha: float, alternative: str
) -> tuple[float, float]:
    from scipy import stats

    if alternative == "two-sided":
        half = stats.t.ppf(1 - alpha / 2, df) * se
        return diff - half, diff + half
    crit = stats.t.ppf(1 - alpha, df) * se
    if alternative == "less":
        return -math.inf, diff + crit
    return diff - crit, math.inf


def _p_value(t: float, df: float, alternative: str) -> float:
    """The p-value of t on df degrees of freedom under ``alternative``."""
    from scipy import stats

    if alternative == "two-sided":
        return float(2 * stats.t.sf(abs(t), df))
    return float(stats.t.cdf(t, df) if alternative == "less" else stats.t.sf(t, df))


def _refuse_missing(values: np.ndarray, label: str, *, pairs: bool = False) -> None:
    """A NaN or infinite value makes every statistic undefined: name the first one and refuse.

    Left in, NaN turns t and p into NaN (and p = 1 after the no-variation rule),
    which would read as "no evidence the two differ" about data with a hole.
    """
    bad = np.flatnonzero(~np.isfinite(values))
    if len(bad) == 0:
        return
    where = f"pair {bad[0] + 1}" if pairs else f"value {bad[0] + 1}"
    fix = "drop that pair (both of its values) or fill it in" if pairs else "drop it or fill it in"
    raise AnalysisError(
        f"sample {label!r} has {len(bad)} missing or non-finite value(s); the first is "
        f"{where}, counted from 1 ({float(values[bad[0]])!r}): {fix}"
    )


def _verdict(p: float, alpha: float) -> str:
    return DIFFERENT if p <= alpha else SAME


def _constant(result: TTestResult, diff: float, *, pairs: bool = False) -> TTestResult:
    """No variation at all: t and p do not exist; the samples differ or they do not.

    The difference is then known exactly, so its interval is the point (diff, diff)
    whatever the alternative (a Welch df would be undefined here).
    """
    if pairs:
        verdict = PAIRS_SHIFTED if diff != 0 else PAIRS_EQUAL
    else:
        verdict = CONSTANT_DIFFERENT if diff != 0 else CONSTANT_EQUAL
    return dataclasses.replace(
        result,
        t=math.nan,
        p=math.nan,
        ci=(diff, diff),
        verdict=verdict,
        significant=diff != 0,
    )


#: The largest mean or standard deviation a summary t-test takes: its squares, times
#: the sample sizes, stay far inside float64 (about 1.8e308).
MAX_SUMMARY_VALUE = 1e100
#: The largest sample size a summary t-test takes.
MAX_SUMMARY_SIZE = 10**15


def _check_summary_sizes(*summary: float) -> None:
    """Refuse summaries whose variances would overflow (or that are not finite)."""
    means_sds = summary[0:2] + summary[3:5]
    sizes = (summary[2], summary[5])
    if not all(math.isfinite(v) and abs(v) <= MAX_SUMMARY_VALUE for v in means_sds):
        raise AnalysisError(
            f"means and standard deviations must be finite and at most {MAX_SUMMARY_VALUE:g} "
            "in size: express them in a larger unit"
        )
    if any(n > MAX_SUMMARY_SIZE for n in sizes):
        raise AnalysisError(f"sample sizes must be at most {MAX_SUMMARY_SIZE:,}")


#: Standard deviations above the first or all below the second are rescaled before the
#: test (see :func:`_summary_test`).
UNSCALED_SD_MAX = 2.0**64
UNSCALED_SD_MIN = 2.0**-64


def _summary_test(
    summary: tuple[float, float, int, float, float, int],
    *,
    welch: bool,
    alternative: str,
    alpha: float,
) -> tuple[float, float, float, bool, tuple[float, float], float]:
    """t, df, p, whether both samples are constant, the interval and Cohen's d of a summary.

    ``summary`` is (mean, sd, n) of a, then of b.

    Welch's df squares the variances, (s^2/n)^2, which overflows for an sd
    above about 1e77 and underflows into subnormals (losing digits) for one
    below about 1e-77.  t, df, p and d do not depend on the unit, so larger sds
    (and sds that are all small) are first divided by a power of two, which is
    exact, and so is the difference of the means (taken first: the means
    themselves could overflow once divided by a tiny unit); the interval is
    computed in the unit given.  Every figure is the one an unscaled
    computation would give where that one neither overflows nor underflows.
    """
    mean_a, sd_a, n_a, mean_b, sd_b, n_b = summary
    largest = max(sd_a, sd_b)
    rescaled = largest > UNSCALED_SD_MAX or 0 < largest < UNSCALED_SD_MIN
    unit = math.ldexp(1.0, math.frexp(largest)[1]) if rescaled else 1.0
    sd_a, sd_b = sd_a / unit, sd_b / unit
    # The difference is taken before it is scaled: scaled means could overflow (a mean
    # of 1e100 over sds of 1e-300) and their difference be inf - inf.
    difference = mean_a - mean_b
    diff = difference / unit
    # t and p from this df, not from scipy's ttest_ind_from_stats, whose df squares
    # with ** 2.  Products, not ** 2: C's pow need not round as a product does, and
    # then a unit 2**k times smaller could move the last bit of df, and of p with it.
    va, vb = sd_a * sd_a / n_a, sd_b * sd_b / n_b
    pooled_df = n_a + n_b - 2
    pooled_sd = math.sqrt(((n_a - 1) * (sd_a * sd_a) + (n_b - 1) * (sd_b * sd_b)) / pooled_df)
    if welch:
        se = math.sqrt(va + vb)
        total = va + vb
        df = total * total / (va * va / (n_a - 1) + vb * vb / (n_b - 1)) if total > 0 else math.nan
    else:
        se = pooled_sd * math.sqrt(1 / n_a + 1 / n_b)
        df = pooled_df
    # se = 0: a placeholder t and p, replaced by the constant-sample verdict.
    t = diff / se if se > 0 else math.nan
    p = 1.0 if se == 0 else _p_value(t, df, alternative)
    # The interval in the unit given (where the scaled one could overflow; exact alike).
    low, high = _interval(difference, se * unit, df, alpha, alternative)
    cohen_d = diff / pooled_sd if pooled_sd > 0 else math.nan
    # Constant samples: se is 0 in the scaled unit (where a tiny se cannot underflow).
    return t, float(df), p, se == 0, (low, high), cohen_d


def from_stats(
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
    label_a: str = "a",
    label_b: str = "b",
) -> TTestResult:
    r"""Two-sample t-test from published means, standard deviations and sizes.

    Student: :math:`t = (m_a - m_b) / (s_p \sqrt{1/n_a + 1/n_b})` on
    :math:`df = n_a + n_b - 2`, with the pooled
    :math:`s_p^2 = ((n_a-1)s_a^2 + (n_b-1)s_b^2) / df`.  Welch:
    :math:`se^2 = s_a^2/n_a + s_b^2/n_b` on the Welch-Satterthwaite
    :math:`df = se^4 / ((s_a^2/n_a)^2/(n_a-1) + (s_b^2/n_b)^2/(n_b-1))`.
    Cohen's :math:`d = (m_a - m_b) / s_p`.  With no variation at all (se = 0)
    t and p are NaN and the verdict says whether the constant values differ.

    Parameters
    ----------
    mean_a, sd_a, n_a : float, float, int
        Mean, sample standard deviation (n - 1 divisor) and size (>= 2) of a.
    mean_b, sd_b, n_b : float, float, int
        The same for b.
    welch : bool, default False
        Welch's unequal-variance test.
    alternative : {"two-sided", "less", "greater"}
        The alternative hypothesis about mean_a - mean_b.
    alpha : float, default 0.05
        Significance level, in (0, 1).
    label_a, label_b : str
        Names of the samples.

    Returns
    -------
    TTestResult
        t, df, p, the (1 - alpha) interval of the difference, Cohen's d and the
        verdict.

    Raises
    ------
    AnalysisError
        n < 2, a non-finite or negative summary, or one too large to square.

    Examples
    --------
    By hand: s_p = sqrt((2 * 4 + 2 * 1) / 4) = sqrt(2.5), se = s_p sqrt(2/3),
    t = 2 / (sqrt(2.5) sqrt(2/3)) = 1.549193:

    >>> r = from_stats(10.0, 2.0, 3, 8.0, 1.0, 3)
    >>> round(r.t, 6), r.df, round(r.cohen_d, 6)
    (1.549193, 4.0, 1.264911)
    >>> import math
    >>> round(2 / (math.sqrt(2.5) * math.sqrt(2 / 3)), 6), round(2 / math.sqrt(2.5), 6)
    (1.549193, 1.264911)
    """
    _check_options(alpha, alternative)
    if n_a < 2 or n_b < 2:
        raise AnalysisError(f"each sample needs n >= 2, got n = {n_a} and {n_b}")
    if not all(math.isfinite(v) for v in (mean_a, sd_a, mean_b, sd_b)):
        raise AnalysisError(
            f"means and standard deviations must be finite numbers, got mean {mean_a!r}, "
            f"sd {sd_a!r} ({label_a}) and mean {mean_b!r}, sd {sd_b!r} ({label_b})"
        )
    if sd_a < 0 or sd_b < 0:
        raise AnalysisError("standard deviations must be >= 0")
    _check_summary_sizes(mean_a, sd_a, n_a, mean_b, sd_b, n_b)
    t, df, p, constant, (low, high), cohen_d = _summary_test(
        (mean_a, sd_a, n_a, mean_b, sd_b, n_b), welch=welch, alternative=alternative, alpha=alpha
    )
    diff = mean_a - mean_b
    out = TTestResult(
        test="welch" if welch else "student",
        alternative=alternative,
        alpha=alpha,
        n_a=n_a,
        n_b=n_b,
        mean_a=mean_a,
        mean_b=mean_b,
        sd_a=sd_a,
        sd_b=sd_b,
        t=t,
        df=df,
        p=p,
        ci=(low, high),
        cohen_d=cohen_d,
        verdict=_verdict(p, alpha),
        significant=p <= alpha,
        label_a=label_a,
        label_b=label_b,
    )
    return _constant(out, diff) if constant else out


def two_sample(
    a: np.ndarray,
    b: np.ndarray,
    *,
    welch: bool = False,
    alternative: Alternative = "two-sided",
    alpha: float = 0.05,
    label_a: str = "a",
    label_b: str = "b",
) -> TTestResult:
    """Two independent samples (Student or Welch), via their summary statistics.

    The samples' means and standard deviations (n - 1 divisor) go to
    :func:`from_stats`.

    Parameters
    ----------
    a, b : ndarray, shape (n_a,) and (n_b,)
        The samples (at least 2 finite values each).
    welch : bool, default False
        Welch's unequal-variance test.
    alternative : {"two-sided", "less", "greater"}
        The alternative hypothesis about mean(a) - mean(b).
    alpha : float, default 0.05
        Significance level.
    label_a, label_b : str
        Names of the samples (in messages and the result).

    Returns
    -------
    TTestResult
        As :func:`from_stats` returns it.

    Raises
    ------
    AnalysisError
        A missing or non-finite value (the first is named), or fewer than 2.

    Examples
    --------
    Welch's df for these samples is 0.0058333^2 / ((0.0041667^2 + 0.0016667^2) / 3):

    >>> import numpy as np
    >>> a, b = np.array([8.1, 8.3, 8.2, 8.0]), np.array([6.8, 6.7, 6.9, 6.8])
    >>> r = two_sample(a, b, welch=True)
    >>> round(r.t, 4), round(r.df, 4)
    (17.6756, 5.069)
    >>> va, vb = a.var(ddof=1) / 4, b.var(ddof=1) / 4
    >>> round(float((va + vb) ** 2 / ((va**2 + vb**2) / 3)), 4)
    5.069
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    _refuse_missing(a, label_a)
    _refuse_missing(b, label_b)
    if len(a) < 2 or len(b) < 2:
        raise AnalysisError(
            f"each group needs at least 2 values, got {len(a)} ({label_a}) and {len(b)} ({label_b})"
        )
    return from_stats(
        float(a.mean()),
        float(a.std(ddof=1)),
        len(a),
        float(b.mean()),
        float(b.std(ddof=1)),
        len(b),
        welch=welch,
        alternative=alternative,
        alpha=alpha,
        label_a=label_a,
        label_b=label_b,
    )


def paired(
    a: np.ndarray,
    b: np.ndarray,
    *,
    alternative: Alternative = "two-sided",
    alpha: float = 0.05,
    label_a: str = "a",
    label_b: str = "b",
) -> TTestResult:
    r"""Paired t-test on d = a - b.

    :math:`t = \bar d / (s_d / \sqrt n)` on n - 1 df; Cohen's
    :math:`d_z = \bar d / s_d`; the interval is
    :math:`\bar d \pm t_{1-\alpha/2,\,n-1} s_d / \sqrt n`.  When every
    difference is the same, t and p are NaN and the verdict says whether the
    pairs are shifted.

    Parameters
    ----------
    a, b : ndarray, shape (n,)
        The paired observations, pairs in the same order (n >= 2).
    alternative : {"two-sided", "less", "greater"}
        The alternative hypothesis about mean(d).
    alpha : float, default 0.05
        Significance level.
    label_a, label_b : str
        Names of the samples.

    Returns
    -------
    TTestResult
        t, df, p, the interval of mean(d), d_z and the verdict.

    Raises
    ------
    AnalysisError
        Unequal lengths, fewer than 2 pairs, a missing value, or a value above
        MAX_SUMMARY_VALUE in size.

    Examples
    --------
    d = (4, 4.5, 4): mean 25/6, sd sqrt(1/12), t = (25/6) / (sqrt(1/12) / sqrt(3)) = 25:

    >>> import numpy as np
    >>> r = paired(np.array([5.0, 6.5, 7.0]), np.array([1.0, 2.0, 3.0]))
    >>> round(r.t, 9), r.df, [round(float(c), 6) for c in r.ci]
    (25.0, 2.0, [3.449558, 4.883775])
    >>> from scipy import stats
    >>> half = stats.t.ppf(0.975, 2) * np.sqrt(1 / 12) / np.sqrt(3)
    >>> round(float(25 / 6 - half), 6), round(float(25 / 6 + half), 6)
    (3.449558, 4.883775)
    """
    from scipy import stats

    _check_options(alpha, alternative)
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    if len(a) != len(b) or len(a) < 2:
        raise AnalysisError(f"a paired test needs at least 2 matched pairs, got {len(a)}")
    _refuse_missing(a, label_a, pairs=True)
    _refuse_missing(b, label_b, pairs=True)
    if max(float(np.abs(a).max()), float(np.abs(b).max())) > MAX_SUMMARY_VALUE:
        # Their differences' squares would overflow, and the test read "no evidence".
        raise AnalysisError(
            f"paired values must be at most {MAX_SUMMARY_VALUE:g} in size: express them in a "
            "larger unit"
        )
    d = a - b
    sd_d = float(d.std(ddof=1))
    se = sd_d / math.sqrt(len(d))
    statistic, p = math.nan, 1.0  # no variation: replaced by the verdict below
    if sd_d > 0:
        result = stats.ttest_rel(a, b, alternative=alternative)
        statistic, p = float(result.statistic), float(result.pvalue)
    out = TTestResult(
        test="paired",
        alternative=alternative,
        alpha=alpha,
        n_a=len(a),
        n_b=len(b),
        mean_a=float(a.mean()),
        mean_b=float(b.mean()),
        sd_a=float(a.std(ddof=1)),
        sd_b=float(b.std(ddof=1)),
        t=statistic,
        df=float(len(d) - 1),
        p=p,
        ci=_interval(float(d.mean()), se, len(d) - 1, alpha, alternative),
        cohen_d=float(d.mean()) / sd_d if sd_d > 0 else math.nan,
        verdict=_verdict(p, alpha),
        significant=p <= alpha,
        label_a=label_a,
        label_b=label_b,
    )
    return _constant(out, float(d.mean()), pairs=True) if sd_d == 0 else out
