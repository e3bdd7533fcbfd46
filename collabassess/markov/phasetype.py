"""Acyclic phase-type times in Coxian form, and the exact two-moment fit of a (mean, cv).

A Coxian time with phases 0 .. n-1 always starts in phase 0; phase j lasts
an exponential time of rate lambda_j (1/s), after which the time goes on to
phase j + 1 with probability c_j and ends otherwise (the last phase always
ends).  Its sub-generator T and initial vector alpha = e_0 are

    T[j, j] = -lambda_j,   T[j, j + 1] = lambda_j c_j,   F(t) = 1 - alpha exp(T t) 1.

:func:`fit_two_moments` matches a mean m > 0 and a coefficient of variation
cv > 0 exactly (up to rounding):

* cv = 1: one exponential phase of rate 1 / m;
* cv < 1: with k = ceil(1 / cv^2), the mixture (Tijms) of Erlang(k - 1) with
  weight p and Erlang(k) with weight 1 - p at the common rate mu,

      p = [k cv^2 - sqrt(k (1 + cv^2) - k^2 cv^2)] / (1 + cv^2),   mu = (k - p) / m,

  which is the Coxian of k phases of rate mu that go on with probability 1,
  except after phase k - 2 where they go on with probability 1 - p (plain
  Erlang(k) when 1 / cv^2 is an integer);
* cv > 1: the hyperexponential with balanced means (p1 / lambda1 = p2 / lambda2 = m / 2),

      p1 = [1 + sqrt((cv^2 - 1) / (cv^2 + 1))] / 2,  lambda1 = 2 p1 / m,  lambda2 = 2 p2 / m,

  written as its equivalent Coxian of two phases: rate lambda1 >= lambda2 first,
  then phase 2 with probability q = p2 (lambda1 - lambda2) / lambda1 (the Laplace
  transforms agree: lambda1 / (lambda1 + s) [1 - q + q lambda2 / (lambda2 + s)]
  = p1 lambda1 / (lambda1 + s) + p2 lambda2 / (lambda2 + s)).

A cv < 1 needs k = ceil(1 / cv^2) phases: cv 0.5 needs 4, cv 0.3 needs 12,
cv 0.1 needs 100 and cv 0.03 needs 1112 (no acyclic phase-type time with
fewer phases has so small a cv).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from collabassess.exception import ChainError, StateSpaceTooLarge

__all__ = [
    "INSTANT",
    "Coxian",
    "erlang_mixture_weights",
    "fit_many",
    "fit_two_moments",
    "phases_needed",
]

#: Relative slack below which 1 / cv^2 counts as the integer it rounds to (a few ulps).
_INTEGER_SLACK = 1e-14


@dataclass(frozen=True, eq=False)
class Coxian:
    """An acyclic phase-type time in Coxian form, starting in phase 0.

    ``rates`` (shape (n,), 1/s) are the phase rates lambda_j;
    ``continue_probability`` (shape (n - 1,)) the probabilities c_j in (0, 1]
    of going on from phase j to phase j + 1.  :data:`INSTANT`, one phase of
    infinite rate, is the zero time.
    """

    rates: NDArray[np.float64]
    continue_probability: NDArray[np.float64]

    def __post_init__(self) -> None:
        rates = np.array(self.rates, dtype=float).reshape(-1)
        going = np.array(self.continue_probability, dtype=float).reshape(-1)
        if len(rates) == 0:
            raise ChainError("a Coxian time needs at least one phase")
        if going.shape != (len(rates) - 1,):
            raise ChainError(
                f"continue_probability must have shape ({len(rates) - 1},), got {going.shape}"
            )
        instant = len(rates) == 1 and rates[0] == math.inf
        if not instant and (np.any(~np.isfinite(rates)) or np.any(rates <= 0)):
            raise ChainError("every phase rate must be finite and > 0 (1/s)")
        if np.any(~(going > 0)) or np.any(going > 1):
            raise ChainError(
                "every continue probability must lie in (0, 1]: a phase that is never "
                "reached should be dropped"
            )
        rates.setflags(write=False)
        going.setflags(write=False)
        object.__setattr__(self, "rates", rates)
        object.__setattr__(self, "continue_probability", going)

    @classmethod
    def exponential(cls, rate: float) -> Coxian:
        """One exponential phase of ``rate`` (1/s)."""
        return cls(np.array([float(rate)]), np.empty(0))

    @property
    def phase_count(self) -> int:
        """The number of phases n."""
        return len(self.rates)

    def reach(self) -> NDArray[np.float64]:
        """P(phase j is visited) = c_0 c_1 ... c_{j-1}, shape (n,)."""
        return np.concatenate(([1.0], np.cumprod(self.continue_probability)))

    def completion_rates(self) -> NDArray[np.float64]:
        """The rate lambda_j (1 - c_j) at which the time ends from phase j (last: lambda_{n-1})."""
        going = np.append(self.continue_probability, 0.0)
        with np.errstate(invalid="ignore"):
            ending = self.rates * (1.0 - going)
        return np.where(going == 1.0, 0.0, ending)

    def advance_rates(self) -> NDArray[np.float64]:
        """The rate lambda_j c_j of going on from phase j to j + 1, shape (n - 1,)."""
        return np.asarray(self.rates[:-1] * self.continue_probability, dtype=float)

    def mean(self) -> float:
        """E[X] = sum_j P(phase j visited) / lambda_j (s)."""
        return math.fsum((self.reach() / self.rates).tolist())

    def variance(self) -> float:
        """Var X, s^2, by the backward recursion over X_j (the time left on entering phase j).

        X_j = E_j + B_j X_{j+1} with E_j ~ Exp(lambda_j), B_j ~ Bernoulli(c_j), so

            E[X_j] = 1 / lambda_j + c_j E[X_{j+1}],
            Var X_j = 1 / lambda_j^2 + c_j Var X_{j+1} + c_j (1 - c_j) E[X_{j+1}]^2,

        a sum of non-negative terms (no cancellation even for a small cv).
        """
        mean_after, var_after = 0.0, 0.0
        for j in range(self.phase_count - 1, -1, -1):
            c = float(self.continue_probability[j]) if j < self.phase_count - 1 else 0.0
            inverse = 1.0 / float(self.rates[j])
            var_after = inverse * inverse + c * var_after + c * (1.0 - c) * mean_after**2
            mean_after = inverse + c * mean_after
        return var_after

    def cv(self) -> float:
        """The coefficient of variation sqrt(Var X) / E[X] (nan for the zero time)."""
        mean = self.mean()
        return math.sqrt(self.variance()) / mean if mean > 0 else math.nan

    def moments(self, k: int) -> NDArray[np.float64]:
        """E[X], E[X^2], ..., E[X^k] (s^i), by the same backward recursion.

        E[X_j^r] = sum_{i=0}^{r} C(r, i) (i! / lambda_j^i) E[(B_j X_{j+1})^(r-i)],
        E[(B_j X_{j+1})^s] = c_j E[X_{j+1}^s] for s >= 1 (1 for s = 0).
        """
        if k < 1:
            raise ChainError(f"moments(k) needs k >= 1, got {k}")
        after = [1.0] + [0.0] * k
        for j in range(self.phase_count - 1, -1, -1):
            c = float(self.continue_probability[j]) if j < self.phase_count - 1 else 0.0
            inverse = 1.0 / float(self.rates[j])
            tail = [1.0] + [c * after[s] for s in range(1, k + 1)]
            after = [1.0] + [
                math.fsum(
                    math.comb(r, i) * math.factorial(i) * inverse**i * tail[r - i]
                    for i in range(r + 1)
                )
                for r in range(1, k + 1)
            ]
        return np.array(after[1:])

    def subgenerator(self) -> NDArray[np.float64]:
        """T (n x n, 1/s): -lambda_j on the diagonal, lambda_j c_j above it."""
        n = self.phase_count
        t = np.diag(-self.rates)
        t[np.arange(n - 1), np.arange(1, n)] = self.advance_rates()
        return np.asarray(t, dtype=float)


#: The zero time: one phase of infinite rate (mean 0, variance 0); zero-time actions carry it.
INSTANT = Coxian(np.array([math.inf]), np.empty(0))


def _check(mean: float, cv: float) -> None:
    if not (math.isfinite(mean) and mean > 0):
        raise ChainError(f"a phase-type fit needs a finite mean > 0 s, got {mean!r}")
    if not (math.isfinite(cv) and cv > 0):
        raise ChainError(
            f"a phase-type fit needs a finite cv > 0, got {cv!r} (cv 0 is a deterministic "
            "time, which no phase-type time has)"
        )


def phases_needed(cv: float) -> int:
    """The phases of :func:`fit_two_moments` for ``cv``: ceil(1 / cv^2) below 1, else 1 or 2.

    Examples
    --------
    >>> [phases_needed(cv) for cv in (1.0, 0.5, 0.3, 0.1, 0.03, 2.0)]
    [1, 4, 12, 100, 1112, 2]
    """
    _check(1.0, cv)
    if cv > 1:
        return 2
    with np.errstate(over="ignore", divide="ignore", under="ignore"):
        inverse = float(np.float64(1.0) / (np.float64(cv) * cv))
    return max(1, math.ceil(min(inverse, 2.0**62) * (1.0 - _INTEGER_SLACK)))


def erlang_mixture_weights(mean: float, cv: float) -> tuple[int, float, float]:
    """(k, p, mu) of the fit for 0 < cv <= 1: Erlang(k - 1) w.p. p, else Erlang(k), rate mu.

    p = [k cv^2 - sqrt(k (1 + cv^2) - k^2 cv^2)] / (1 + cv^2) and
    mu = (k - p) / mean (1/s), with k = :func:`phases_needed` (cv); p = 0 when
    1 / cv^2 is the integer k.  A sampler can draw Gamma(k or k - 1, 1 / mu)
    from these without the k phases.
    """
    k = phases_needed(cv)
    square = cv * cv
    root = math.sqrt(max(0.0, k * (1.0 + square - k * square)))
    p = min(1.0, max(0.0, (k * square - root) / (1.0 + square)))
    if p < 1e-14:  # 1 / cv^2 is the integer k up to rounding: plain Erlang(k)
        p = 0.0
    if p == 1.0:  # exactly Erlang(k - 1): the k-th phase would never be reached
        k, p = k - 1, 0.0
    return k, p, (k - p) / mean


def _erlang_mixture(mean: float, cv: float, k: int) -> Coxian:
    k, p, _ = erlang_mixture_weights(mean, cv)
    going = np.ones(k - 1)
    if p > 0:
        going[k - 2] = 1.0 - p
    return Coxian(np.full(k, (k - p) / mean), going)


def _hyperexponential(mean: float, cv: float) -> Coxian:
    square = cv * cv
    p1 = (1.0 + math.sqrt((square - 1.0) / (square + 1.0))) / 2.0
    p2 = 1.0 / (2.0 * (square + 1.0) * p1)  # p1 p2 = 1 / (2 (cv^2 + 1)), without cancellation
    q = p2 * (1.0 - p2 / p1)  # p2 (lambda1 - lambda2) / lambda1
    if not q > 0:
        return Coxian.exponential(1.0 / mean)
    return Coxian(np.array([2.0 * p1 / mean, 2.0 * p2 / mean]), np.array([q]))


def fit_two_moments(mean: float, cv: float, *, max_phases: int | None = None) -> Coxian:
    """The Coxian time with mean ``mean`` (s) and coefficient of variation ``cv``, exactly.

    See the module docstring for the three cases (exponential, Erlang
    mixture, balanced-means hyperexponential as a Coxian of two phases).

    Raises
    ------
    ChainError
        A mean that is not finite and > 0, a cv that is not finite and > 0, or
        (:class:`~collabassess.exception.StateSpaceTooLarge`) a fit that needs
        more than ``max_phases`` phases.
    """
    _check(mean, cv)
    k = phases_needed(cv)
    if max_phases is not None and k > max_phases:
        raise StateSpaceTooLarge(
            f"cv {cv:g} needs {k:,} phases (ceil(1 / cv^2)), more than max_phases={max_phases:,}",
            "give a larger cv, or estimate the APR by Monte Carlo",
            parameter="max_phases",
        )
    if cv > 1:
        return _hyperexponential(mean, cv)
    if k == 1:
        return Coxian.exponential(1.0 / mean)
    return _erlang_mixture(mean, cv, k)


def fit_many(
    means: Sequence[float] | NDArray[np.float64],
    cvs: Sequence[float] | NDArray[np.float64],
    *,
    max_phases: int | None = None,
) -> tuple[Coxian, ...]:
    """:func:`fit_two_moments` of each (mean, cv); a mean of exactly 0 s gives :data:`INSTANT`.

    Raises
    ------
    ChainError
        Lengths that differ, or a pair :func:`fit_two_moments` refuses.
    """
    means_a = np.asarray(means, dtype=float).reshape(-1)
    cvs_a = np.asarray(cvs, dtype=float).reshape(-1)
    if means_a.shape != cvs_a.shape:
        raise ChainError(f"{len(means_a)} means but {len(cvs_a)} cvs")
    return tuple(
        INSTANT if m == 0 else fit_two_moments(float(m), float(c), max_phases=max_phases)
        for m, c in zip(means_a, cvs_a, strict=True)
    )
