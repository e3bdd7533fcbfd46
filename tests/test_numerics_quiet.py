"""Numerics that must stay silent: no overflow or division warnings on valid inputs."""

from __future__ import annotations

import math
import warnings

import numpy_financial as npf
import pytest

from collabassess.economics.cashflow import EconomicInputs, irr


def test_irr_searching_near_minus_one_raises_no_overflow_warning() -> None:
    """36 periods, NPV(0) < 0: the search evaluates the annuity near r = -1, where
    (1 + r)^-t overflows to +inf on purpose; that must not surface as a warning."""
    inputs = EconomicInputs(3.5, 0.004, 120_000, 0.005, 36, 576_000.0)
    flows = [576.0 - 120_000, *([576.0] * 36)]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        rate = irr(0.001, inputs)
    assert rate < 0 and not math.isnan(rate)
    assert rate == pytest.approx(float(npf.irr(flows)), rel=1e-10)
