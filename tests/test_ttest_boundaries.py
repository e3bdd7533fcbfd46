"""The t-test's limits on summaries, and what its refusals name.

Each limit is checked on both sides of its boundary (the value at the limit is
accepted, the next one refused), for every one of the six summary figures, and
each refusal is read for the sample it names and the fix it gives.  The
accepted cases are checked against scipy's ``ttest_ind_from_stats``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from scipy import stats

from collabassess.analysis.ttest import (
    MAX_SUMMARY_SIZE,
    MAX_SUMMARY_VALUE,
    from_stats,
    paired,
    two_sample,
)
from collabassess.exception import AnalysisError

ALTERNATIVES = ["two-sided", "less", "greater"]
BASE = {"mean_a": 10.0, "sd_a": 2.0, "n_a": 5, "mean_b": 8.0, "sd_b": 1.0, "n_b": 6}


def _run(**changed: float) -> object:
    values = {**BASE, **changed}
    return from_stats(*values.values())


@pytest.mark.parametrize("figure", ["mean_a", "sd_a", "mean_b", "sd_b"])
def test_a_mean_or_sd_at_the_limit_is_accepted_and_matches_scipy(figure: str) -> None:
    result = _run(**{figure: MAX_SUMMARY_VALUE})
    values = {**BASE, figure: MAX_SUMMARY_VALUE}
    expected = stats.ttest_ind_from_stats(*values.values())
    assert result.t == pytest.approx(float(expected.statistic), rel=1e-12)


@pytest.mark.parametrize("figure", ["mean_a", "sd_a", "mean_b", "sd_b"])
def test_a_mean_or_sd_beyond_the_limit_is_refused(figure: str) -> None:
    with pytest.raises(AnalysisError, match="express them in a larger unit"):
        _run(**{figure: 1.0000000001 * MAX_SUMMARY_VALUE})


@pytest.mark.parametrize("figure", ["n_a", "n_b"])
def test_a_size_at_the_limit_is_accepted_and_matches_scipy(figure: str) -> None:
    result = _run(**{figure: MAX_SUMMARY_SIZE})
    values = {**BASE, figure: MAX_SUMMARY_SIZE}
    expected = stats.ttest_ind_from_stats(*values.values())
    assert result.t == pytest.approx(float(expected.statistic), rel=1e-12)


@pytest.mark.parametrize("figure", ["n_a", "n_b"])
@pytest.mark.parametrize("size", [MAX_SUMMARY_SIZE + 1, 10**101])
def test_a_size_beyond_the_limit_is_refused_as_a_size(figure: str, size: int) -> None:
    # 10**101 is also above the limit on means: it must still be read as a size.
    with pytest.raises(AnalysisError, match=f"sample sizes must be at most {MAX_SUMMARY_SIZE:,}"):
        _run(**{figure: size})


def test_missing_values_name_their_sample() -> None:
    with pytest.raises(AnalysisError, match=r"sample 'before' has 1 missing .* value 2\b"):
        two_sample(np.array([1.0, math.nan, 3.0]), np.array([1.0, 2.0]), label_a="before")
    with pytest.raises(AnalysisError, match=r"sample 'after' has 2 missing .* value 1\b"):
        two_sample(np.array([1.0, 2.0]), np.array([math.inf, 1.0, math.nan]), label_b="after")


def test_missing_pairs_are_refused_as_pairs() -> None:
    with pytest.raises(AnalysisError, match=r"first is pair 2\b.*drop that pair"):
        paired(np.array([1.0, math.nan, 3.0]), np.array([1.0, 2.0, 4.0]))
    with pytest.raises(AnalysisError, match=r"first is value 2\b.*: drop it or fill it in$"):
        two_sample(np.array([1.0, math.nan, 3.0]), np.array([1.0, 2.0]))


@pytest.mark.parametrize("welch", [False, True])
def test_tiny_sds_are_computed_in_a_larger_unit(welch: bool) -> None:
    # Sizes of 10**15 with an sd of 1e-160: the variance terms s^2 / n underflow
    # (scipy's to 0 / 0).  In a unit 2**531 times larger they are ordinary numbers.
    unit = math.ldexp(1.0, 531)
    tiny = from_stats(0.0, 1e-160, 10**15, 3e-168, 2e-160, 10**15, welch=welch)
    big = (1e-160 * unit, 3e-168 * unit, 2e-160 * unit)
    plain = from_stats(0.0, big[0], 10**15, big[1], big[2], 10**15, welch=welch)
    assert (tiny.t, tiny.df, tiny.p, tiny.cohen_d) == (plain.t, plain.df, plain.p, plain.cohen_d)
    assert tiny.ci == (plain.ci[0] / unit, plain.ci[1] / unit)
    # By hand: se = sqrt((1 + 4) / 1e15) 1e-160, t = -3e-168 / se.
    assert tiny.t == pytest.approx(-3e-8 / math.sqrt(5e-15), rel=1e-12)
    equal = from_stats(0.0, 1e-160, 10**15, 0.0, 1e-160, 10**15, welch=welch)
    assert (equal.t, equal.p, equal.significant) == (0.0, 1.0, False)
    # Means of 1e100 over sds of 1e-300: t is beyond any float (inf, p = 0), and the
    # interval, in the unit given, is the difference itself (the scaled one overflowed).
    big = 1e100 * (1 - 1e-16)
    apart = from_stats(1e100, 1e-300, 10, big, 1e-300, 10, welch=welch)
    assert (apart.t, apart.p, apart.cohen_d, apart.significant) == (math.inf, 0.0, math.inf, True)
    assert apart.ci == (1e100 - big, 1e100 - big)


def test_samples_with_tiny_sds_are_not_called_constant() -> None:
    """sds of 5e-324 over 10**15 values: the se underflows in the unit given, not in the
    scaled one, so the test is made (t = (1e-300 / 5e-324) / sqrt(2e-15), about 4.5e30)."""
    result = from_stats(1e-300, 5e-324, 10**15, 0.0, 5e-324, 10**15)
    assert result.t == pytest.approx((1e-300 / 5e-324) / math.sqrt(2e-15), rel=1e-12)
    assert (result.p, result.significant) == (0.0, True)
    assert "constant" not in result.verdict


def test_paired_values_too_large_to_square_are_refused() -> None:
    with pytest.raises(AnalysisError, match=r"paired values must be at most 1e\+100 in size"):
        paired(np.array([1e308, 1e308, 9e307]), np.array([-1e308, -1e308, -9e307]))
    limit = paired(np.array([1e100, 5e99, 2e99]), np.array([0.0, 1e99, 0.0]))
    assert math.isfinite(limit.t) and math.isfinite(limit.p)


def test_sds_inside_the_plain_range_are_not_rescaled() -> None:
    """Rescaling by a power of two is exact for normal numbers, not for a mean pushed into
    the subnormals: an sd of 2**40 is used as it is, so Cohen's d of a mean near the
    smallest normal number is the one correctly rounded quotient (a rescaled mean would
    round first, 2 * (m / 2**41) here differing from m / 2**40)."""
    mean, sd = 3.200240435553088e-308, 2.0**40
    assert mean / sd != 2 * (mean / 2**41)  # the case tells the two apart
    result = from_stats(mean, sd, 10, 0.0, sd, 10)
    assert result.cohen_d == mean / sd


@pytest.mark.parametrize("test", ["summary", "paired"])
def test_an_unknown_alternative_is_refused_at_the_boundary(test: str) -> None:
    with pytest.raises(AnalysisError, match="alternative must be 'two-sided', 'less' or 'greater'"):
        if test == "summary":
            from_stats(0.0, 1.0, 2, 1.0, 66.0, 3, alternative="bogus")  # type: ignore[arg-type]
        else:
            paired(np.array([1.0, 2.0, 3.0]), np.array([1.0, 3.0, 2.0]), alternative="up")  # type: ignore[arg-type]


SUMMARY = st.tuples(
    st.floats(-1e3, 1e3),
    st.floats(1e-3, 1e3),
    st.integers(2, 10**6),
    st.floats(-1e3, 1e3),
    st.floats(1e-3, 1e3),
    st.integers(2, 10**6),
)


@settings(max_examples=200, deadline=None)
@given(SUMMARY, st.integers(-60, 300), st.booleans(), st.sampled_from(ALTERNATIVES))
# Found by a run: with sd ** 2 (C's pow) the df moved by its last bit in the larger unit.
@example((0.0, 906.3421306078349, 240736, 0.0, 1.0, 21), 52, True, "two-sided")
def test_the_test_does_not_depend_on_the_unit(
    summary: tuple[float, float, int, float, float, int],
    exponent: int,
    welch: bool,
    alternative: str,
) -> None:
    """The same samples in a unit 2**exponent times smaller: the same t, df, p and d, bit
    for bit, and the interval scaled exactly; up to sds of 1e93, where Welch's df
    squares variances near 1e186 squared (beyond float64) unless they are rescaled."""
    m_a, s_a, n_a, m_b, s_b, n_b = summary
    unit = math.ldexp(1.0, exponent)
    base = from_stats(*summary, welch=welch, alternative=alternative)
    scaled = from_stats(
        m_a * unit,
        s_a * unit,
        n_a,
        m_b * unit,
        s_b * unit,
        n_b,
        welch=welch,
        alternative=alternative,
    )
    assert (scaled.t, scaled.df, scaled.p, scaled.cohen_d, scaled.verdict) == (
        base.t,
        base.df,
        base.p,
        base.cohen_d,
        base.verdict,
    )
    assert scaled.ci == (base.ci[0] * unit, base.ci[1] * unit)


def test_a_welch_test_on_large_sds_matches_the_same_test_in_small_units() -> None:
    # Before the rescaling, (s^2/n)^2 overflowed and the command ended in an internal error.
    large = from_stats(1e100, 1e100, 2, -1e100, 1e100, 2, welch=True)
    small = from_stats(1.0, 1.0, 2, -1.0, 1.0, 2, welch=True)
    assert (large.t, large.df) == pytest.approx((small.t, small.df), rel=1e-15)
    assert large.p == pytest.approx(small.p, rel=1e-12)
    assert large.ci == pytest.approx((small.ci[0] * 1e100, small.ci[1] * 1e100), rel=1e-12)
