"""The chain's attempt length is computed in float64 whatever dtype its arguments have.

Success rates given as float32 or long double are read as float64, so the
figure is the one float64 arguments give (oracle: the same call on float64
arrays), and the result is float64 (a long double would otherwise carry
through the sums).
"""

from __future__ import annotations

import numpy as np
import pytest

from collabassess.markov.chain import attempt_time


@pytest.mark.parametrize("dtype", [np.float32, np.longdouble])
def test_attempt_time_is_float64_whatever_the_rates_dtype(dtype: type) -> None:
    tau, r = np.array([4.0, 1.0, 3.0]), np.array([0.9, 0.7, 0.95]).astype(dtype)
    expected = attempt_time(tau, r.astype(np.float64), 1.0, 10.0)  # the same values
    got = attempt_time(tau, r, 1.0, 10.0)
    assert got.dtype == np.float64 and got == expected


@pytest.mark.parametrize("dtype", [np.float32, np.longdouble])
def test_attempt_time_is_float64_whatever_the_setup_and_repair_dtype(dtype: type) -> None:
    tau, r = np.array([4.0, 1.0, 3.0]), np.array([0.9, 0.7, 0.95])
    t0, t_r = np.array([1.1, 2.3]).astype(dtype), np.array([10.3, 7.7]).astype(dtype)
    expected = attempt_time(tau, r, t0.astype(np.float64), t_r.astype(np.float64))
    got = attempt_time(tau, r, t0, t_r)
    assert got.dtype == np.float64 and np.array_equal(got, expected)
