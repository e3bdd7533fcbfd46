"""The explicit stationary solve (blocked GTH) against one-state-at-a-time GTH.

Both reduce the same random unichain generators (a ring plus 1 % random
rates); the sequential reduction is the textbook one, one rank-1 update of
the whole leading block per eliminated state.  Printed: median wall seconds
(the sequential reduction at 2,000 states is timed once: it takes seconds),
their ratio, and the largest relative difference of pi between the two; then
the blocked solve on one BLAS thread against the default pool (the commands
run OpenBLAS on one thread unless the user sets a thread count).
"""

from __future__ import annotations

import numpy as np
from _common import median_seconds, sequential_gth
from threadpoolctl import threadpool_info, threadpool_limits

from collabassess.markov.chain import EXPLICIT_SOLVE_MAX_STATES, stationary_explicit


def _generator(n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    rates = np.roll(np.eye(n), 1, axis=1) + (rng.random((n, n)) < 0.01) * rng.random((n, n))
    np.fill_diagonal(rates, 0.0)
    return rates, rates - np.diag(rates.sum(axis=1))


def main() -> None:
    rng = np.random.default_rng(2026)
    for n, repeats in ((500, 5), (1000, 3), (EXPLICIT_SOLVE_MAX_STATES, 3)):
        rates, q = _generator(n, rng)
        blocked = median_seconds(lambda q=q: stationary_explicit(q), repeats)
        sequential = median_seconds(lambda r=rates: sequential_gth(r), 1 if n > 1000 else repeats)
        pi, reference = stationary_explicit(q), sequential_gth(rates)
        difference = float(np.max(np.abs(pi - reference) / reference))
        print(
            f"{n:>5} states: blocked {blocked:.3f} s, sequential {sequential:.3f} s: "
            f"{sequential / blocked:.1f}x; max relative difference {difference:.1e}"
        )
        with threadpool_limits(limits=1, user_api="blas"):
            one_thread = median_seconds(lambda q=q: stationary_explicit(q), repeats)
        print(
            f"{'':>5}         blocked on one BLAS thread {one_thread:.3f} s against "
            f"{blocked:.3f} s on {_blas_threads()}: {one_thread / blocked:.2f}x"
        )


def _blas_threads() -> str:
    counts = sorted({pool["num_threads"] for pool in threadpool_info()})
    return "/".join(map(str, counts)) + " threads"


if __name__ == "__main__":
    main()
