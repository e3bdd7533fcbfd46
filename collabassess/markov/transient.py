"""Products in a finite horizon: the transient count N(T) of the thesis chain.

The chain of :mod:`collabassess.markov.chain` is augmented with a product
counter n: every completion of Sm moves (Sm, n) to (S1, n + 1) at rate
r_m / tau_m (a good product) and to (S1, n) at rate (1 - r_m) / tau_m (a bad
one).  Two ways to read N(T) off it:

**Exact: uniformisation.**  With Lambda = the largest exit rate and the
uniformised step P = I + Q / Lambda split as P = P0 + z P1 (P1 the counting
transitions), the distribution of (state, N(T)) is

    v(T) = sum_k Poisson(k; Lambda T) v0 P^k.

The Poisson sum is cut to [L, R] with P(K < L) <= eps/2 and P(K > R) <= eps/2
(``scipy.stats.poisson.ppf`` / ``isf``, which invert the regularised
incomplete gamma function in log space, so no weight under- or overflows:
the job Fox and Glynn's recurrence does by hand), so the neglected mass is
at most eps = 1e-12.  The counter is cut at N_max (counts above it are
dropped; a count only grows, so every probability at n <= N_max is exact and
the dropped mass is P(N(T) > N_max), measured and kept below eps).  v0 P^L is
formed by binary powering of P as a matrix polynomial in z (products by FFT
convolution, O(s^3 N log N) each, s = m + 2), then the R - L steps of the
window one by one.

**Large T: renewal.**  Products form a (delayed) renewal process: the time X
between two products has mean mu = 1 / APR and variance sigma^2 (closed form
in :func:`renewal_moments`), so

    E[N(T)] = T / mu + E[X^2] / (2 mu^2) - mu_1 / mu + o(1),
    Var N(T) = T sigma^2 / mu^3 + O(1),

with mu_1 the mean time to the first product (from S0 when cold; from
steady state mu_1 = E[X^2] / (2 mu) and E[N(T)] = T / mu exactly).  P(N >= n)
is then the normal tail with a continuity correction.  It is used when the
exact method would take more than :data:`EXACT_MAX_STEPS` steps.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from typing import TYPE_CHECKING, Literal

import numpy as np
from numpy.typing import NDArray

from collabassess.exception import ChainError
from collabassess.markov.chain import ChainParameters, apr_closed_form, stationary_closed_form
from collabassess.markov.phasetype import Coxian
from collabassess.results import PartsInHorizon

if TYPE_CHECKING:  # scipy is imported where a counting chain is solved
    from scipy import sparse

    from collabassess.markov.concurrent import ConcurrentChain

__all__ = [
    "DEFAULT_TRUNCATION",
    "EXACT_MAX_CELLS",
    "EXACT_MAX_STEPPED_WORK",
    "EXACT_MAX_STEPS",
    "EXACT_MAX_WORK",
    "STEPPED_DENSITY",
    "STEPPED_MIN_STATES",
    "STEP_OVERHEAD_WORK",
    "CountDistribution",
    "CountingChain",
    "Method",
    "PartsInHorizon",
    "RenewalMoments",
    "Start",
    "Uniformised",
    "chain_count_distribution",
    "chain_parts_in_horizon",
    "chain_renewal_moments",
    "chain_transitions",
    "check_horizon_request",
    "concurrent_counting_chain",
    "count_distribution",
    "expected_products",
    "expected_products_batch",
    "first_passage_moments",
    "first_product_time",
    "parts_in_horizon",
    "renewal_moments",
    "step_matrices",
    "stepped",
    "with_phase_type",
]

#: Bound on the probability mass that the exact method neglects.
DEFAULT_TRUNCATION = 1e-12
#: Above this many uniformisation steps (the right truncation point R) the renewal limit is used.
EXACT_MAX_STEPS = 2_000_000
#: Above this many counter-polynomial entries, (N_max + 1) s^2, the renewal limit is used.
EXACT_MAX_CELLS = 20_000_000
#: For a counting chain of many states (the concurrent one): above this estimated work
#: (multiply-adds, a few seconds) the renewal limit is used.
EXACT_MAX_WORK = 1e9
#: A counting chain of at least this many states, with at most this share of nonzero
#: step entries, is stepped sparsely instead of powered densely.
STEPPED_MIN_STATES = 16
STEPPED_DENSITY = 0.25
#: The work bound of a chain stepped sparsely, and the fixed cost of one of its steps,
#: in the same multiply-adds (about a nanosecond each stepped: 4e9 is a few seconds).
EXACT_MAX_STEPPED_WORK = 4e9
STEP_OVERHEAD_WORK = 20_000

#: Where the horizon starts: in S0 before setup (``cold``) or in the stationary distribution.
Start = Literal["cold", "steady"]
#: How N(T) is found: exact where it fits (``auto``), always exact, or the renewal limit.
Method = Literal["auto", "exact", "renewal"]


@dataclass(frozen=True)
class RenewalMoments:
    """The time X between two products (s): mean mu, variance sigma^2, and the start delays.

    ``first_cold`` is E[time to the first product] from S0 (setup first),
    ``first_steady`` the same from the stationary distribution (E[X^2] / (2 mu)).
    Infinite when no attempt can yield a good product.
    """

    mean: float
    variance: float
    first_cold: float
    first_steady: float

    def constant(self, start: Start) -> float:
        """The renewal constant c of E[N(T)] = T / mu + c + o(1), products."""
        if not math.isfinite(self.mean):
            return 0.0
        first = self.first_cold if start == "cold" else self.first_steady
        return (self.variance + self.mean**2) / (2 * self.mean**2) - first / self.mean


@dataclass(frozen=True)
class CountDistribution:
    """P(N(T) = n) for n = 0 ... len - 1 by uniformisation, and what it neglected.

    ``steps`` is R, the last Poisson term summed (from ``left`` = L);
    ``poisson_neglected`` the Poisson mass outside [L, R];
    ``count_neglected`` the mass of counts above the last one kept.
    """

    probabilities: NDArray[np.float64]
    steps: int
    left: int
    rate: float
    poisson_neglected: float
    count_neglected: float


@dataclass(frozen=True)
class Uniformised:
    """One uniformised step P = P0 + z P1 (dense, s x s): P1 the steps that make a product.

    Rows of P0 + P1 sum to 1; a step takes an Exp(``rate``) time (Lambda, 1/s).
    """

    p0: NDArray[np.float64]
    p1: NDArray[np.float64]
    rate: float


@dataclass(frozen=True)
class CountingChain:
    """A CTMC whose marked transitions each complete one product (rates in 1/s, sparse).

    ``others[i, j]`` (i != j) is the rate of the transitions from i to j that make
    no product; ``products[i, j]`` that of the ones that make one (i == j allowed: a
    product that restarts in the state it left).  Every product must restart the
    chain in one distribution, whatever state it leaves from (true of the thesis
    chain, where it restarts in S1, and of the concurrent one, where it restarts
    in the start distribution of an attempt): then the times between products are
    independent and identically distributed, a renewal process.  ``cold`` is the
    state a cold start begins in (setup).
    """

    others: sparse.csr_matrix
    products: sparse.csr_matrix
    cold: int

    @property
    def state_count(self) -> int:
        """s, the number of states."""
        return int(self.others.shape[0])

    def leaving(self) -> NDArray[np.float64]:
        """The total rate out of each state, product self-loops included (1/s)."""
        return np.asarray(self.others.sum(axis=1) + self.products.sum(axis=1)).ravel()

    def uniformised(self) -> Uniformised:
        """P0 and P1 with Lambda the largest rate out (dense; only for small chains)."""
        leave = self.leaving()
        lam = float(leave.max())
        p0 = np.asarray(self.others.toarray(), dtype=float) / lam
        p1 = np.asarray(self.products.toarray(), dtype=float) / lam
        np.fill_diagonal(p0, 0.0)
        # The self-loop completes each row to 1, as in step_matrices.
        p0[np.diag_indices_from(p0)] = 1.0 - p0.sum(axis=1) - p1.sum(axis=1)
        return Uniformised(p0, p1, lam)


def step_matrices(params: ChainParameters) -> tuple[NDArray[np.float64], float, float]:
    """P0 (no product), the product probability p1 of a step out of Sm, and Lambda (1/s).

    The uniformised step is P = P0 + z P1 with P1 = p1 at (Sm, S1) only; rows of
    P0 + P1 sum to 1.  Lambda is the largest exit rate.
    """
    m = len(params.tau)
    s = m + 2
    exit_rates = np.concatenate(
        [[1 / params.setup_time], 1 / params.tau, [1 / params.troubleshooting_time]]
    )
    lam = float(exit_rates.max())
    p0 = np.diag(1 - exit_rates / lam)
    p0[0, 1] += exit_rates[0] / lam
    p0[s - 1, 0] += exit_rates[s - 1] / lam
    for j in range(1, m):
        p0[j, j + 1] += params.r[j - 1] * exit_rates[j] / lam
        p0[j, s - 1] += (1 - params.r[j - 1]) * exit_rates[j] / lam
    p0[m, 1] += (1 - params.r[m - 1]) * exit_rates[m] / lam
    p1 = float(params.r[m - 1] * exit_rates[m] / lam)
    # Each row's self-loop completes it to 1 exactly, so no mass drifts over many steps.
    np.fill_diagonal(p0, 0.0)
    diagonal = 1 - p0.sum(axis=1)
    diagonal[m] -= p1
    np.fill_diagonal(p0, diagonal)
    return p0, p1, lam


def first_passage_moments(
    params: ChainParameters,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """E[T_i] and E[T_i^2] of the time T_i to the next good product from each state (s, s^2).

    With q_i the rate of leaving state i for another state or with a product (a
    bad completion of S1 when m = 1 is a self-loop: it only stretches the
    exponential sojourn, to rate r_1 / tau_1) and p_ij the jump probabilities
    (the good product, out of Sm with rate r_m / tau_m, absorbs), the sojourn
    S_i ~ Exp(q_i) is independent of the jump, so

        h_i = 1 / q_i + sum_j p_ij h_j,
        s_i = 2 / q_i^2 + (2 / q_i) sum_j p_ij h_j + sum_j p_ij s_j,

    two (m + 2)-dimensional linear solves.  Infinite when no product can come.
    """
    m = len(params.tau)
    s = m + 2
    if params.r[-1] == 0 or np.any(params.r[:-1] == 0):
        return np.full(s, math.inf), np.full(s, math.inf)
    rates = np.zeros((s, s))
    rates[0, 1] = 1 / params.setup_time
    rates[s - 1, 0] = 1 / params.troubleshooting_time
    for j in range(1, m):
        rates[j, j + 1] = params.r[j - 1] / params.tau[j - 1]
        rates[j, s - 1] = (1 - params.r[j - 1]) / params.tau[j - 1]
    if m > 1:
        rates[m, 1] = (1 - params.r[-1]) / params.tau[-1]
    leave = rates.sum(axis=1)
    leave[m] += params.r[-1] / params.tau[-1]
    jump = rates / leave[:, None]
    a = np.eye(s) - jump
    h = np.asarray(np.linalg.solve(a, 1 / leave), dtype=np.float64)
    second = np.asarray(
        np.linalg.solve(a, 2 / leave**2 + (2 / leave) * (jump @ h)), dtype=np.float64
    )
    return h, second


def first_product_time(params: ChainParameters, start: Start = "cold") -> float:
    """E[time to the first good product] (s) from S0 (``cold``) or from pi (``steady``)."""
    h, _ = first_passage_moments(params)
    if start == "cold":
        return float(h[0])
    if not math.isfinite(float(h[0])):
        return math.inf
    return float(stationary_closed_form(params) @ h)


def renewal_moments(params: ChainParameters) -> RenewalMoments:
    """Closed-form moments of the time X between two good products (s, s^2).

    X is a run of attempts up to the first good one: X = A + 1{A fails} X' with
    A one attempt and X' an independent copy, so with R = P_m r_m

        mu = E[A] / R,    E[X^2] = (E[A^2] + 2 E[A 1{fail}] mu) / R.

    An attempt that fails in sub-plan j < m (probability P_j (1 - r_j)) lasts
    D_j + U + W (D_j the sum of the first j sub-plan times, U ~ tR, W ~ t0, all
    exponential); one that reaches the end (P_m) lasts D_m, and fails with
    1 - r_m.  With c_j = sum_{i<=j} tau_i and v_j = sum_{i<=j} tau_i^2:

        E[A 1{fail}] = sum_{j<m} P_j (1 - r_j)(c_j + tR + t0) + P_m (1 - r_m) c_m,
        E[A^2] = sum_{j<m} P_j (1 - r_j)(v_j + tR^2 + t0^2 + (c_j + tR + t0)^2)
                 + P_m (v_m + c_m^2).
    """
    tau, r = params.tau, params.r
    t0, t_r = params.setup_time, params.troubleshooting_time
    reach = np.concatenate([[1.0], np.cumprod(r[:-1])])
    good = float(reach[-1] * r[-1])
    h, _ = first_passage_moments(params)
    if good == 0:
        return RenewalMoments(math.inf, math.inf, math.inf, math.inf)
    c, v = np.cumsum(tau), np.cumsum(tau**2)
    fail = reach[:-1] * (1 - r[:-1])
    loop = c[:-1] + t_r + t0
    bad_end = reach[-1] * (1 - r[-1]) * c[-1]
    first_moment = float(fail @ loop + reach[-1] * c[-1])
    fail_moment = float(fail @ loop + bad_end)
    second_moment = float(
        fail @ (v[:-1] + t_r**2 + t0**2 + loop**2) + reach[-1] * (v[-1] + c[-1] ** 2)
    )
    mean = first_moment / good
    second = (second_moment + 2 * fail_moment * mean) / good
    return RenewalMoments(mean, second - mean**2, float(h[0]), second / (2 * mean))


def _poisson_window(rate: float, eps: float) -> tuple[int, int, NDArray[np.float64], float]:
    """(L, R, Poisson weights on L..R, mass outside) with P(K < L), P(K > R) <= eps / 2.

    L and R by ``scipy.stats.poisson.ppf`` / ``isf`` (checked against ``cdf`` / ``sf``,
    which are accurate for tiny tails).  The weights follow Fox and Glynn: w_k / w_{k-1}
    = rate / k from the mode outwards (one rounding per step; no factorial or power is
    formed, so nothing under- or overflows), scaled to sum to 1 - outside.  Taking
    ``poisson.pmf`` instead leaves a relative error near 1e-11 at rate 1e4.
    """
    from scipy.stats import poisson

    left = int(poisson.ppf(eps / 2, rate)) if rate > 0 else 0
    while left > 0 and poisson.cdf(left - 1, rate) > eps / 2:
        left -= 1
    right = int(poisson.isf(eps / 2, rate)) if rate > 0 else 0
    while poisson.sf(right, rate) > eps / 2:
        right += 1
    outside = float((poisson.cdf(left - 1, rate) if left > 0 else 0.0) + poisson.sf(right, rate))
    mode = min(max(int(rate), left), right)
    k = np.arange(left, right + 1, dtype=float)
    ratios = np.ones(len(k))
    up, down = slice(mode - left + 1, None), slice(None, mode - left)
    ratios[up] = rate / k[up]
    ratios[down] = k[mode - left : 0 : -1][::-1] / rate  # w_{k} / w_{k+1} = (k + 1) / rate
    weights = np.empty(len(k))
    weights[mode - left :] = np.cumprod(ratios[mode - left :])
    weights[: mode - left] = np.cumprod(ratios[down][::-1])[::-1]
    return left, right, weights * ((1.0 - outside) / weights.sum()), outside


def _polynomial_product(
    a: NDArray[np.float64], b: NDArray[np.float64], keep: int
) -> NDArray[np.float64]:
    """The product of two matrix polynomials (axis 0 = degree), degree ``keep`` a bucket.

    ``a`` (da, r, s) and ``b`` (db, s, s); coefficients of degree >= keep are summed
    into coefficient ``keep`` (the overflow of the counter: a count only grows, so
    whatever reaches it stays).  By real FFT: absolute error ~ 1e-16 per
    coefficient, negative round-off clipped.
    """
    from scipy.fft import irfft, next_fast_len, rfft

    full = len(a) + len(b) - 1
    size = next_fast_len(full, real=True)
    product = np.matmul(rfft(a, size, axis=0), rfft(b, size, axis=0))
    out = np.clip(irfft(product, size, axis=0)[:full], 0.0, None)
    if full > keep + 1:
        out[keep] = out[keep:].sum(axis=0)
        out = out[: keep + 1]
    return np.asarray(out, dtype=float)


def _power_times(
    vector: NDArray[np.float64], step: Uniformised, power: int, keep: int
) -> NDArray[np.float64]:
    """Row vector v P^power, P = P0 + z P1 in z, by binary powering (degree keep: overflow)."""
    base = np.stack([step.p0, step.p1])
    out = vector
    while power:
        if power & 1:
            out = _polynomial_product(out, base, keep)
        power >>= 1
        if power:
            base = _polynomial_product(base, base, keep)
    return out


def _window_sum(
    v: NDArray[np.float64], step: Uniformised, weights: NDArray[np.float64]
) -> NDArray[np.float64]:
    """sum_k w_k v P^k over the Poisson window, v of shape (keep + 1, s), the last row overflow.

    A P1 with at most s entries (one in the thesis chain) is applied entry by entry,
    which costs less than a second dense product per step.
    """
    sources, targets = np.nonzero(step.p1)
    values = step.p1[sources, targets].tolist()
    entries = list(zip(sources.tolist(), targets.tolist(), values, strict=True))
    few = len(entries) <= step.p0.shape[0]
    total: NDArray[np.float64] = weights[0] * v
    for w in weights[1:]:
        nxt = v @ step.p0
        if few:
            for i, j, value in entries:
                nxt[1:, j] += v[:-1, i] * value
                nxt[-1, j] += v[-1, i] * value
        else:
            counted = v @ step.p1
            nxt[1:] += counted[:-1]
            nxt[-1] += counted[-1]
        v = nxt
        total += w * v
    return total


def _count_probabilities(
    step: Uniformised,
    start_vector: NDArray[np.float64],
    seconds: float,
    eps: float,
    max_count: int,
    cap: int,
) -> CountDistribution:
    """P(N(T) = n), n <= max_count, doubling max_count up to ``cap`` until the rest is <= eps."""
    s = step.p0.shape[0]
    window = _poisson_window(step.rate * seconds, eps)
    start = start_vector.reshape(1, 1, s)

    def mass_by_count(keep: int) -> NDArray[np.float64]:
        v = _power_times(start, step, window[0], keep)[:, 0]
        v = np.concatenate([v, np.zeros((keep + 1 - len(v), s))])
        return np.asarray(_window_sum(v, step, window[2]).sum(axis=1))

    return _doubled_until_kept(mass_by_count, window, step.rate, eps, max_count, cap)


def _doubled_until_kept(
    mass_by_count: Callable[[int], NDArray[np.float64]],
    window: tuple[int, int, NDArray[np.float64], float],
    rate: float,
    eps: float,
    max_count: int,
    cap: int,
) -> CountDistribution:
    """The distribution of counts 0..max_count, max_count doubled until the rest is <= eps.

    ``mass_by_count(keep)`` gives the mass of counts 0..keep - 1 and, last, of
    the overflow; max_count grows up to ``cap``.
    """
    left, right, _, outside = window
    while True:
        keep = max_count + 1
        mass = mass_by_count(keep)
        dropped = float(mass[keep])
        if dropped <= eps or max_count >= cap:
            return CountDistribution(mass[:keep], right, left, rate, outside, dropped)
        max_count = min(cap, 2 * max_count)


def _stepped_probabilities(
    step: Uniformised,
    start_vector: NDArray[np.float64],
    seconds: float,
    eps: float,
    max_count: int,
    cap: int,
) -> CountDistribution:
    """:func:`_count_probabilities` one sparse step at a time, v P^L included.

    For a chain of many states and few transitions (the concurrent one) the
    binary powering's dense s^3 products cost more than R sparse steps of
    (keep + 1) x nnz each.  The counter is held transposed, s x (keep + 1), so
    that every step is a CSR product with a dense block.
    """
    from scipy import sparse

    s = step.p0.shape[0]
    window = _poisson_window(step.rate * seconds, eps)
    left, _, weights, _ = window
    p0 = sparse.csr_array(step.p0.T)
    p1 = sparse.csr_array(step.p1.T)

    def advance(u: NDArray[np.float64]) -> NDArray[np.float64]:
        nxt = np.asarray(p0 @ u)
        counted = np.asarray(p1 @ u)
        nxt[:, 1:] += counted[:, :-1]
        nxt[:, -1] += counted[:, -1]  # the overflow bucket keeps what reaches it
        return nxt

    def mass_by_count(keep: int) -> NDArray[np.float64]:
        u = np.zeros((s, keep + 1))
        u[:, 0] = start_vector
        for _ in range(left):
            u = advance(u)
        total = weights[0] * u
        for w in weights[1:]:
            u = advance(u)
            total += w * u
        return np.asarray(total.sum(axis=0))

    return _doubled_until_kept(mass_by_count, window, step.rate, eps, max_count, cap)


def _count_guess(moments: RenewalMoments, seconds: float, cap: int) -> int:
    """The largest count kept at first: the renewal mean plus ten sd (and 20), at most cap."""
    guess = 0.0
    if math.isfinite(moments.mean):
        guess = seconds / moments.mean + 10 * math.sqrt(
            seconds * moments.variance / moments.mean**3 + 1
        )
    return int(min(cap, guess + 20))


def count_distribution(
    params: ChainParameters,
    seconds: float,
    start: Start = "cold",
    *,
    eps: float = DEFAULT_TRUNCATION,
    max_count: int | None = None,
) -> CountDistribution:
    """P(N(T) = n) by uniformisation of the counter-augmented chain (see the module text).

    ``max_count`` is the largest count kept (default: from the renewal limit, mean plus
    ten standard deviations, doubled until the mass above it is below ``eps``).
    """
    p0, p1, lam = step_matrices(params)
    m, s = len(params.tau), p0.shape[0]
    counted = np.zeros((s, s))
    counted[m, 1] = p1
    _, right, _, _ = _poisson_window(lam * seconds, eps)
    cap = 1 + right // m  # a product takes at least m steps
    if max_count is None:
        max_count = _count_guess(renewal_moments(params), seconds, cap)
    start_vector = stationary_closed_form(params) if start == "steady" else np.eye(s)[0]
    return _count_probabilities(
        Uniformised(p0, counted, lam), start_vector, seconds, eps, max_count, cap
    )


def _method_choice(
    rate: float,
    states: int,
    moments: RenewalMoments,
    seconds: float,
    eps: float,
    max_work: float | None = None,
    transitions: int | None = None,
) -> str | None:
    """Why the exact method is not used (None: it is), for Lambda = ``rate`` and s ``states``.

    With ``max_work``, also when the estimated work of the cheaper exact path
    (:func:`_exact_work`; ``transitions`` given: the stepped one may be it)
    exceeds it.
    """
    from scipy.stats import poisson

    mean_steps = rate * seconds
    if mean_steps > EXACT_MAX_STEPS:  # the right tail is beyond the mean (and isf is NaN far out)
        return f"uniformisation would need about {mean_steps:,.0f} steps > {EXACT_MAX_STEPS:,}"
    right = int(poisson.isf(eps / 2, mean_steps)) if mean_steps > 0 else 0
    if right > EXACT_MAX_STEPS:
        return f"uniformisation would need {right:,} steps > {EXACT_MAX_STEPS:,}"
    if math.isfinite(moments.mean):
        dense, stepped_work = _exact_work(rate, states, moments, seconds, eps, transitions)
        counter = _counts(moments, seconds) + 21
        cells = counter * (states if stepped_work < dense else states**2)
        if cells > EXACT_MAX_CELLS:
            return f"the product counter would need {cells:,.0f} cells > {EXACT_MAX_CELLS:,}"
        work = min(dense, stepped_work)
        if max_work is not None and work > max_work:
            return f"uniformisation would take about {work:,.0f} multiply-adds > {max_work:,.0f}"
    return None


def _counts(moments: RenewalMoments, seconds: float) -> float:
    """The counts the exact method keeps: the renewal mean plus ten sd."""
    return seconds / moments.mean + 10 * math.sqrt(seconds * moments.variance / moments.mean**3)


def _exact_work(
    rate: float,
    states: int,
    moments: RenewalMoments,
    seconds: float,
    eps: float,
    transitions: int | None,
) -> tuple[float, float]:
    """The estimated multiply-adds of the dense path and of the stepped one (inf: none).

    Dense: (R - L) window steps of a (counts, s) by (s, s) product, plus log2 L
    polynomial squarings of about counts s^3 each.  Stepped (``transitions``:
    the nonzero entries of a step): R steps of counts x transitions each plus a
    fixed cost per step, scaled to the dense path's units by the ratio of the
    two bounds (a stepped multiply-add costs that much less).
    """
    from scipy.stats import poisson

    if not math.isfinite(moments.mean):
        return math.inf, math.inf
    mean = rate * seconds
    right = int(poisson.isf(eps / 2, mean)) if mean > 0 else 0
    left = int(poisson.ppf(eps / 2, mean)) if mean > 0 else 0
    counter = _counts(moments, seconds) + 21
    dense = (right - left) * counter * states**2 + math.log2(left + 2) * counter * states**3
    if transitions is None:
        return dense, math.inf
    stepped_work = right * (counter * transitions + STEP_OVERHEAD_WORK)
    return dense, stepped_work * EXACT_MAX_WORK / EXACT_MAX_STEPPED_WORK


def check_horizon_request(seconds: float, start: str, target: int | None) -> None:
    """Refuse a horizon that is not finite and > 0 s, an unknown start or a negative target."""
    if not (math.isfinite(seconds) and seconds > 0):
        raise ChainError(f"the horizon must be a finite time > 0 s, got {seconds!r}")
    if start not in ("cold", "steady"):
        raise ChainError(f"the start must be 'cold' or 'steady', got {start!r}")
    if target is not None and target < 0:
        raise ChainError(f"the target must be a count >= 0, got {target}")


def _horizon(
    moments: RenewalMoments,
    seconds: float,
    start: Start,
    target: int | None,
    reason: str | None,
    exact: Callable[[], CountDistribution] | None,
    eps: float,
) -> PartsInHorizon:
    """The figures from the renewal limit (``exact`` None, with ``reason``) or the count law."""
    first = moments.first_cold if start == "cold" else moments.first_steady
    if not math.isfinite(moments.mean):
        p_none = None if target is None else float(target == 0)
        return PartsInHorizon(
            seconds, start, 0.0, 0.0, target, p_none, math.inf,
            "no good product can come (a success rate is 0)", 0, 0.0, 0.0, 0.0,
        )  # fmt: skip
    renewal_mean, renewal_sd = _renewal_mean_sd(moments, seconds, start)
    if exact is None:
        p_renewal = None if target is None else _normal_at_least(target, renewal_mean, renewal_sd)
        tail = "; P(N >= n) its normal tail, the count's skewness left out" if target else ""
        text = f"renewal limit (CLT{tail})" + (f": {reason}" if reason else "")
        return PartsInHorizon(
            seconds, start, renewal_mean, renewal_sd, target, p_renewal, first, text, 0,
            math.nan, renewal_mean, renewal_sd,
        )  # fmt: skip
    dist = exact()
    n = np.arange(len(dist.probabilities))
    mean = float(n @ dist.probabilities)
    sd = math.sqrt(max(0.0, float(((n - mean) ** 2) @ dist.probabilities)))
    p_at_least = None if target is None else min(1.0, float(dist.probabilities[target:].sum()))
    neglected = dist.poisson_neglected + dist.count_neglected
    text = f"uniformisation ({dist.steps:,} steps, truncation {eps:.0e})"
    return PartsInHorizon(
        seconds, start, mean, sd, target, p_at_least, first, text, dist.steps, neglected,
        renewal_mean, renewal_sd,
    )  # fmt: skip


def parts_in_horizon(
    params: ChainParameters,
    seconds: float,
    start: Start = "cold",
    target: int | None = None,
    *,
    eps: float = DEFAULT_TRUNCATION,
    method: Method = "auto",
) -> PartsInHorizon:
    """E[N(T)], sd, P(N(T) >= target) and E[time to first product] for a horizon T (s).

    ``method`` ``auto`` takes the exact uniformisation unless it would need more than
    :data:`EXACT_MAX_STEPS` steps or :data:`EXACT_MAX_CELLS` counter cells, then the
    renewal limit (whose E[N(T)] error decays exponentially in T and whose variance
    is off by O(1), i.e. O(1/T) relative).

    Raises
    ------
    ChainError
        ``seconds`` not finite and > 0, ``start`` unknown or ``target`` negative.
    """
    check_horizon_request(seconds, start, target)
    moments = renewal_moments(params)
    reason = None
    if method == "auto" and math.isfinite(moments.mean):
        _, _, lam = step_matrices(params)
        reason = _method_choice(lam, len(params.tau) + 2, moments, seconds, eps)
    exact: Callable[[], CountDistribution] | None = None
    if method == "exact" or (method == "auto" and reason is None):
        exact = partial(count_distribution, params, seconds, start, eps=eps)
    return _horizon(moments, seconds, start, target, reason, exact, eps)


def _renewal_mean_sd(moments: RenewalMoments, seconds: float, start: Start) -> tuple[float, float]:
    """T / mu + c and sqrt(T sigma^2 / mu^3) (0 and 0 when no product can come)."""
    if not math.isfinite(moments.mean):
        return 0.0, 0.0
    mean = seconds / moments.mean + moments.constant(start)
    return max(0.0, mean), math.sqrt(seconds * moments.variance / moments.mean**3)


def _normal_at_least(target: int, mean: float, sd: float) -> float:
    """P(N >= target) by the normal limit with a continuity correction."""
    if target <= 0:
        return 1.0
    if sd == 0:
        return 1.0 if mean >= target else 0.0
    from scipy.stats import norm

    return float(norm.sf((target - 0.5 - mean) / sd))


def chain_renewal_moments(chain: CountingChain, stationary: NDArray[np.float64]) -> RenewalMoments:
    """The time X between two products of a counting chain, from its generator (s, s^2).

    Killed at its next product, the chain has the sub-generator T = A0 - diag(q)
    (A0 the rates of ``others``, q the total rates out, products included), so the
    time to the next product from each state is phase-type with

        h = (-T)^{-1} 1,    E[T_i^2] = 2 ((-T)^{-1} h)_i,

    two sparse solves.  A product restarts the chain in alpha = pi A1 / (pi A1 1)
    (A1 the product rates, pi ``stationary``), so mu = alpha h (= 1 / APR),
    E[X^2] = 2 alpha (-T)^{-1} h, the cold delay is h at ``chain.cold`` and the
    steady one pi h (= E[X^2] / (2 mu), the stationary renewal's forward time).
    Infinite when no product can come.
    """
    from scipy import sparse
    from scipy.sparse.linalg import splu

    pi = np.asarray(stationary, dtype=float)
    flow = np.asarray(chain.products.T @ pi, dtype=float).ravel()
    if not float(flow.sum()) > 0:
        return RenewalMoments(math.inf, math.inf, math.inf, math.inf)
    restart = flow / flow.sum()
    others = chain.others.tolil()
    others.setdiag(0.0)
    killed = (sparse.diags(chain.leaving()) - others.tocsr()).tocsc()
    factor = splu(killed)
    h = np.asarray(factor.solve(np.ones(chain.state_count)), dtype=float)
    second = 2 * np.asarray(factor.solve(h), dtype=float)
    mean, second_moment = float(restart @ h), float(restart @ second)
    return RenewalMoments(mean, second_moment - mean**2, float(h[chain.cold]), float(pi @ h))


def chain_count_distribution(
    chain: CountingChain,
    seconds: float,
    start_vector: NDArray[np.float64],
    *,
    eps: float = DEFAULT_TRUNCATION,
    moments: RenewalMoments,
) -> CountDistribution:
    """P(N(T) = n) of a counting chain by the uniformisation of :func:`count_distribution`.

    A step makes at most one product, so no more than R + 1 counts are kept; the
    first guess of the largest is the renewal mean plus ten sd, as for the thesis.
    """
    step = chain.uniformised()
    _, right, _, _ = _poisson_window(step.rate * seconds, eps)
    cap = right + 1
    max_count = _count_guess(moments, seconds, cap)
    sparse = stepped(chain, seconds, moments, eps)
    solve = _stepped_probabilities if sparse else _count_probabilities
    return solve(step, start_vector, seconds, eps, max_count, cap)


def stepped(chain: CountingChain, seconds: float, moments: RenewalMoments, eps: float) -> bool:
    """Whether N(T) is found one sparse step at a time rather than by dense powering.

    For a chain of many states and few transitions, where that is the cheaper
    path (:func:`_exact_work`).
    """
    transitions = _sparse_transitions(chain)
    if transitions is None:
        return False
    rate = float(chain.leaving().max())
    dense, stepped_work = _exact_work(rate, chain.state_count, moments, seconds, eps, transitions)
    return stepped_work < dense


def _sparse_transitions(chain: CountingChain) -> int | None:
    """The nonzero entries of a step, for a chain sparse and large enough to be stepped."""
    s, transitions = chain.state_count, chain_transitions(chain)
    return (
        transitions if s >= STEPPED_MIN_STATES and transitions <= STEPPED_DENSITY * s * s else None
    )


def chain_transitions(chain: CountingChain) -> int:
    """The nonzero entries of one uniformised step: transitions plus the diagonal."""
    return int(chain.others.nnz + chain.products.nnz + chain.state_count)


def chain_parts_in_horizon(
    chain: CountingChain,
    stationary: NDArray[np.float64],
    seconds: float,
    start: Start = "cold",
    target: int | None = None,
    *,
    eps: float = DEFAULT_TRUNCATION,
    method: Method = "auto",
) -> PartsInHorizon:
    """:func:`parts_in_horizon` for any counting chain (``stationary`` its pi).

    The same methods and the same choice between them: exact uniformisation unless it
    would need more than :data:`EXACT_MAX_STEPS` steps, :data:`EXACT_MAX_CELLS`
    counter cells ((counts + 21) s^2, the dense step of s states) or, as the work
    grows with s^3 where the thesis chain has a handful of states, more than
    :data:`EXACT_MAX_WORK` multiply-adds; else the renewal limit with the moments
    of :func:`chain_renewal_moments`.

    Raises
    ------
    ChainError
        ``seconds`` not finite and > 0, ``start`` unknown or ``target`` negative.
    """
    check_horizon_request(seconds, start, target)
    moments = chain_renewal_moments(chain, stationary)
    reason = None
    if method == "auto" and math.isfinite(moments.mean):
        rate = float(chain.leaving().max())
        # _method_choice bounds the cheaper path, as chain_count_distribution takes it.
        reason = _method_choice(
            rate,
            chain.state_count,
            moments,
            seconds,
            eps,
            EXACT_MAX_WORK,
            _sparse_transitions(chain),
        )
    exact: Callable[[], CountDistribution] | None = None
    if method == "exact" or (method == "auto" and reason is None):
        begin = np.asarray(stationary, dtype=float)
        if start == "cold":
            begin = np.eye(chain.state_count)[chain.cold]
        exact = partial(chain_count_distribution, chain, seconds, begin, eps=eps, moments=moments)
    return _horizon(moments, seconds, start, target, reason, exact, eps)


def concurrent_counting_chain(chain: ConcurrentChain) -> CountingChain:
    """The concurrent chain with its product transitions marked (cold start: setup).

    A state s completes products at rate c_s (``chain.completion``), and each product
    restarts the next attempt in its start distribution e (``chain.start`` on the
    running states; a start check that fails sends it to troubleshooting with the
    rest, 1 - sum e).  So the product rates are A1 = c e^T, rank one, and the other
    transitions are the generator's off-diagonal rates less A1's (the generator
    merges both and drops product self-loops).  What the subtraction leaves below
    1e-12 of the state's rate out is a product transition's rounding, and is dropped.
    """
    from scipy import sparse

    restart = np.array(chain.start, dtype=float)
    restart[chain.troubleshooting_state] = max(0.0, 1.0 - float(restart.sum()))
    rows, cols = np.flatnonzero(chain.completion), np.flatnonzero(restart)
    n = chain.state_count
    products = sparse.csr_matrix(
        (
            np.outer(chain.completion[rows], restart[cols]).ravel(),
            (np.repeat(rows, len(cols)), np.tile(cols, len(rows))),
        ),
        shape=(n, n),
    )
    merged = chain.generator.tolil()
    merged.setdiag(0.0)
    rest = products.tolil()
    rest.setdiag(0.0)
    others = (merged.tocsr() - rest.tocsr()).tocoo()
    scale = np.asarray(abs(chain.generator.diagonal()), dtype=float)
    keep = others.data > 1e-12 * scale[others.row]
    others = sparse.csr_matrix(
        (others.data[keep], (others.row[keep], others.col[keep])), shape=(n, n)
    )
    return CountingChain(others, products, chain.setup_state)


def with_phase_type(
    chain: CountingChain, stationary: NDArray[np.float64], state: int, time: Coxian
) -> tuple[CountingChain, NDArray[np.float64]]:
    """The chain with ``state``'s exponential sojourn replaced by the phase-type ``time``.

    ``time`` must have the state's mean sojourn, 1 / q_s (q_s its total rate out),
    so the APR and the long-run shares are unchanged; only the law of the count
    in a horizon changes.  Phase 1 is ``state`` itself (what enters it, and a
    cold start, begins there); phases 2..k are new states appended.  Phase i
    goes on to phase i + 1 at lambda_i c_i and ends at lambda_i (1 - c_i),
    leaving as the state left, in proportion to its rates out (products
    included).  The stationary mass of ``state`` is split over the phases by
    their expected occupancy, P(phase i visited) / lambda_i over the mean.

    Examples
    --------
    An exponential ``time`` of the same rate gives the same chain back:

    >>> from scipy import sparse
    >>> from collabassess.markov.phasetype import Coxian
    >>> c = CountingChain(sparse.csr_matrix([[0, 2.0], [0, 0]]),
    ...                   sparse.csr_matrix([[0, 0], [1.0, 0]]), 0)
    >>> same, pi = with_phase_type(c, np.array([1 / 3, 2 / 3]), 0, Coxian.exponential(2.0))
    >>> same.others.toarray().tolist(), pi.tolist() == [1 / 3, 2 / 3]
    ([[0.0, 2.0], [0.0, 0.0]], True)
    """
    from scipy import sparse

    n, k = chain.others.shape[0], time.phase_count
    others, products = chain.others.tolil(copy=True), chain.products.tolil(copy=True)
    out_others, out_products = chain.others.getrow(state), chain.products.getrow(state)
    total = float(out_others.sum() + out_products.sum())
    size = n + k - 1
    others.resize((size, size))
    products.resize((size, size))
    phases = [state, *range(n, n + k - 1)]
    ending, going = time.completion_rates(), time.advance_rates()
    for i, phase in enumerate(phases):
        share = ending[i] / total
        others[phase, :] = 0.0
        products[phase, :] = 0.0
        for j, rate in zip(out_others.indices, out_others.data, strict=True):
            others[phase, int(j)] = rate * share
        for j, rate in zip(out_products.indices, out_products.data, strict=True):
            products[phase, int(j)] = rate * share
        if i < k - 1:
            others[phase, phases[i + 1]] = going[i]
    occupancy = time.reach() / time.rates / time.mean()
    pi = np.concatenate([np.asarray(stationary, dtype=float), np.zeros(k - 1)])
    pi[phases] = float(stationary[state]) * occupancy
    return (
        CountingChain(sparse.csr_matrix(others), sparse.csr_matrix(products), chain.cold),
        pi,
    )


#: Taylor terms of the scaled block exponential (norm <= 1/2: truncation below 1e-19).
_TAYLOR_TERMS = 18


def _batched_expm(blocks: NDArray[np.float64]) -> NDArray[np.float64]:
    """The exponential of each matrix of a stack (n, k, k): scale by 2^-j, Taylor, square j times.

    j makes every scaled max-row-sum norm <= 1/2, so the Taylor tail (18 terms, by
    Horner) is below 1e-22; squaring a block whose exponential is (sub)stochastic
    keeps the error near j ulps.  scipy's ``expm`` works one matrix at a time with
    a Pade approximant: on the thousands of small chains of an input-draw run that
    costs far more than one stacked product per squaring.
    """
    norm = float(np.abs(blocks).sum(axis=2).max()) if blocks.size else 0.0
    squarings = max(0, math.ceil(math.log2(norm / 0.5))) if norm > 0.5 else 0
    scaled = blocks / 2.0**squarings
    eye = np.broadcast_to(np.eye(blocks.shape[1]), blocks.shape)
    out = eye + scaled / _TAYLOR_TERMS
    for n in range(_TAYLOR_TERMS - 1, 0, -1):
        out = eye + np.matmul(scaled, out) / n
    for _ in range(squarings):
        out = np.matmul(out, out)
    return np.asarray(out, dtype=float)


def expected_products_batch(
    tau: NDArray[np.float64],
    r: NDArray[np.float64],
    setup_time: NDArray[np.float64],
    troubleshooting_time: NDArray[np.float64],
    seconds: float,
    start: Start = "cold",
) -> NDArray[np.float64]:
    """E[N(T)] of many thesis chains at once (rows of ``tau`` and ``r``, shape (n, m)).

    From the stationary distribution E[N(T)] = T APR exactly.  From a cold start,
    with Q the generator and c the rate of good products out of each state
    (r_m / tau_m at Sm),

        E[N(T)] = e_0 (integral_0^T exp(Q t) dt) c,

    the top-right block of exp([[Q, c], [0, 0]] T) (Van Loan's block exponential),
    an (m + 3)-square matrix exponential per chain, all in one stack.  Exact
    (no truncation of a sum); the uniformised count law is its oracle in the tests.

    Raises
    ------
    ChainError
        ``seconds`` not finite and > 0, or ``start`` unknown.
    """
    check_horizon_request(seconds, start, None)
    tau, r = np.atleast_2d(tau).astype(float), np.atleast_2d(r).astype(float)
    t0, t_r = np.asarray(setup_time, dtype=float), np.asarray(troubleshooting_time, dtype=float)
    if start == "steady":
        return seconds * np.asarray(apr_closed_form(tau, r, t0, t_r), dtype=float).reshape(-1)
    n, m = tau.shape
    s = m + 2
    block = np.zeros((n, s + 1, s + 1))
    rows = np.arange(n)
    block[rows, 0, 1] = 1 / t0
    block[rows, s - 1, 0] = 1 / t_r
    for j in range(1, m):
        block[rows, j, j + 1] = r[:, j - 1] / tau[:, j - 1]
        block[rows, j, s - 1] = (1 - r[:, j - 1]) / tau[:, j - 1]
    # Out of Sm every completion returns to S1 (a good one counted in column s).
    block[rows, m, 1] += 1 / tau[:, m - 1]
    block[rows, m, s] = r[:, m - 1] / tau[:, m - 1]
    generator = block[:, :s, :s]
    # The diagonal: minus the rate out (a self-loop S1 -> S1 when m = 1 cancels itself).
    generator[:, np.arange(s), np.arange(s)] -= generator.sum(axis=2)
    return np.maximum(0.0, _batched_expm(block * seconds)[:, 0, s])


def expected_products(params: ChainParameters, seconds: float, start: Start = "cold") -> float:
    """E[N(T)] of one thesis chain (:func:`expected_products_batch` of one row)."""
    return float(
        expected_products_batch(
            params.tau[None, :], params.r[None, :], np.array([params.setup_time]),
            np.array([params.troubleshooting_time]), seconds, start,
        )[0]
    )  # fmt: skip
