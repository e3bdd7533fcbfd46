"""The blocked GTH reduction gives what the one-state-at-a-time reduction gives.

The reference is the textbook GTH of ``benchmarks/_common.py``: one rank-1
update of the whole leading block per eliminated state.  Sizes run across block boundaries
(the block is 64 states), and every answer is also checked by its residual
pi Q = 0.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from collabassess.markov.chain import stationary_explicit

sys.path.append(str(Path(__file__).resolve().parent.parent / "benchmarks"))
from _common import sequential_gth  # the benchmark's reference reduction


def _irreducible_rates(n: int, seed: int, density: float) -> np.ndarray:
    rng = np.random.default_rng(seed)
    rates = rng.random((n, n)) * (rng.random((n, n)) < density)
    rates *= 10.0 ** rng.uniform(-6, 3, size=(n, n))  # rates over nine decades
    rates += np.roll(np.eye(n), 1, axis=1)  # a ring keeps every state recurrent
    np.fill_diagonal(rates, 0.0)
    return rates


@settings(max_examples=40, deadline=None)
@given(
    n=st.integers(2, 200),
    seed=st.integers(0, 2**32 - 1),
    density=st.sampled_from([0.0, 0.05, 0.5]),
)
def test_blocked_gth_matches_the_sequential_reduction(n: int, seed: int, density: float) -> None:
    rates = _irreducible_rates(n, seed, density)
    q = rates - np.diag(rates.sum(axis=1))
    pi = stationary_explicit(q)
    reference = sequential_gth(rates)
    np.testing.assert_allclose(pi, reference, rtol=1e-12, atol=0.0)
    assert abs(pi.sum() - 1.0) < 1e-12
    assert np.max(np.abs(pi @ q)) <= 1e-12 * np.max(np.abs(q))


def test_a_block_boundary_in_a_birth_death_chain_is_exact() -> None:
    # Birth rate 1, death rate 2 on 130 states: pi_i proportional to 2^-i, two block seams.
    n = 130
    rates = np.zeros((n, n))
    rates[np.arange(n - 1), np.arange(1, n)] = 1.0
    rates[np.arange(1, n), np.arange(n - 1)] = 2.0
    q = rates - np.diag(rates.sum(axis=1))
    expected = 0.5 ** np.arange(n)
    np.testing.assert_allclose(stationary_explicit(q), expected / expected.sum(), rtol=1e-13)


@pytest.mark.parametrize("n", [1, 2, 3, 63, 64, 65, 66, 127, 128, 129, 130, 192, 193])
def test_every_block_edge(n: int) -> None:
    """One block (n <= 65) is the sequential reduction to the bit; seams agree to 1e-13."""
    rates = _irreducible_rates(n, seed=n, density=0.3)
    q = rates - np.diag(rates.sum(axis=1))
    pi, reference = stationary_explicit(q), sequential_gth(rates)
    if n <= 65:  # the only deferred entry is a[0, 0], which GTH never reads
        np.testing.assert_array_equal(pi, reference)
    else:
        np.testing.assert_allclose(pi, reference, rtol=1e-13, atol=0.0)
