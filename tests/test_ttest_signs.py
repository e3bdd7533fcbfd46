"""The sign of t is the sign of the difference of the means, down to the smallest float.

A summary t-test rescales large summaries by a power of two (exact for normal
numbers); a difference of a few subnormals must keep its sign through the
test, as scipy's unscaled statistic does.  Oracle: the sign of
mean_a - mean_b computed here.
"""

from __future__ import annotations

import math

from hypothesis import given, settings
from hypothesis import strategies as st

from collabassess.analysis.ttest import from_stats

TINY = math.ulp(0.0)  # 5e-324, the smallest subnormal


@settings(max_examples=100, deadline=None)
@given(
    st.integers(-4, 4),
    st.integers(-4, 4),
    st.floats(0.25, 1.0),  # se <= sd: |t| >= |difference|, no underflow to 0
    st.integers(2, 50),
    st.booleans(),
)
def test_t_has_the_sign_of_a_subnormal_difference(
    a: int, b: int, sd: float, n: int, welch: bool
) -> None:
    mean_a, mean_b = a * TINY, b * TINY
    result = from_stats(mean_a, sd, n, mean_b, sd, n, welch=welch)
    assert (result.t > 0) == (a > b) and (result.t < 0) == (a < b)
    assert a != b or result.t == 0.0
