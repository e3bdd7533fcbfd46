"""Fields of a 2^k ANOVA that the published tables do not show, checked one by one.

Each term carries the critical F of its own test (1 and df_E degrees of
freedom, from scipy), and Lenth's summary of a design with no effects says
that nothing can be judged (NaN margins, no pseudo standard error).
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from scipy import stats

from collabassess.analysis.anova import factorial_anova, lenth_summary


def _design(k: int, replicates: int) -> np.ndarray:
    cells = np.array(list(itertools.product([False, True], repeat=k)), dtype=bool)
    return np.repeat(cells, replicates, axis=0)


@pytest.mark.parametrize(("k", "replicates", "alpha"), [(2, 3, 0.05), (3, 2, 0.01)])
def test_every_term_carries_the_critical_f_of_its_test(
    k: int, replicates: int, alpha: float
) -> None:
    levels = _design(k, replicates)
    y = np.random.default_rng(k).normal(10.0, 1.0, len(levels))
    result = factorial_anova(y, levels, "ABC"[:k], alpha=alpha)
    expected = stats.f.ppf(1 - alpha, 1, result.error.df)
    assert result.error.df == 2**k * (replicates - 1)
    assert [t.f_critical for t in result.terms] == pytest.approx(
        [expected] * len(result.terms), rel=1e-12
    )
    assert result.f_critical == pytest.approx(expected, rel=1e-12)


def test_a_lenth_summary_of_no_effects_judges_nothing() -> None:
    summary = lenth_summary({}, 0.05)
    assert summary.pse == 0.0 and summary.df == 0.0 and summary.effects == {}
    assert math.isnan(summary.margin_of_error)
    assert math.isnan(summary.simultaneous_margin_of_error)
