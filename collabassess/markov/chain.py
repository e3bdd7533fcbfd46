"""The CTMC of a task plan (thesis eq. 3.46-3.50) and its Average Product Rate.

States: S0 setup, S1..Sm executing equivalent sub-plan j, S_{m+1} troubleshooting.
Rates::

    S0 -> S1       : 1 / t0
    Sj -> S_{j+1}  : r_j / tau_j            j = 1..m-1
    Sj -> S_{m+1}  : (1 - r_j) / tau_j      j = 1..m-1
    Sm -> S1       : 1 / tau_m              (a product leaves; the next episode starts)
    S_{m+1} -> S0  : 1 / tR

The thesis counts no failure branch out of Sm (the product leaves whatever
happens), so r_m only scales the yield: APR = pi_m r_m / tau_m.

Renewal-reward closed form.  Let P_j = prod_{i<j} r_i (P_1 = 1) be the chance
that an attempt reaches sub-plan j and R = P_m r_m the chance it yields a good
product.  An attempt lasts on average

    E = sum_j P_j tau_j + (1 - P_m) (tR + t0)

so APR = R / E and pi_j = P_j tau_j / E, pi_0 = (1 - P_m) t0 / E,
pi_{m+1} = (1 - P_m) tR / E.  A form with (1 - R) in place of (1 - P_m)
agrees only when r_m = 1; the form here is the one the chain above actually
has when an absorbed detection action leaves r_m < 1.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from collabassess.exception import ChainError

__all__ = [
    "EXPLICIT_SOLVE_MAX_STATES",
    "ChainError",
    "ChainParameters",
    "apr_closed_form",
    "apr_from_stationary",
    "attempt_time",
    "check_chain",
    "generator",
    "state_meanings",
    "stationary_closed_form",
    "stationary_closed_form_batch",
    "stationary_explicit",
]

#: Above this many states the explicit solve is skipped and the closed form used.
EXPLICIT_SOLVE_MAX_STATES = 2_000
#: States eliminated per block of the GTH reduction; 32-128 ran alike at 2,000 states.
_GTH_BLOCK = 64


@dataclass(frozen=True)
class ChainParameters:
    """Information of one chain: sub-plan times tau (s), success rates r, t0 and tR (s).

    Build it with :meth:`ChainParameters.of`, which checks the values.

    Attributes
    ----------
    tau : ndarray, shape (m,)
        Equivalent sub-plan times (s, > 0).
    r : ndarray, shape (m,)
        Equivalent sub-plan success rates in [0, 1].
    setup_time : float
        t0 (s, > 0).
    troubleshooting_time : float
        tR (s, > 0).

    Examples
    --------
    >>> params = ChainParameters.of([4.0, 1.0], [0.8, 1.0], 1.0, 10.0)
    >>> params.states
    ['S0', 'S1', 'S2', 'S3']
    """

    tau: NDArray[np.float64]
    r: NDArray[np.float64]
    setup_time: float
    troubleshooting_time: float

    @classmethod
    def of(
        cls, tau: ArrayLike, r: ArrayLike, setup_time: float, troubleshooting_time: float
    ) -> ChainParameters:
        """Checked parameters from arrays (raises ChainError naming the first bad one)."""
        tau_a = np.asarray(tau, dtype=float)
        r_a = np.asarray(r, dtype=float)
        check_chain(tau_a, r_a, setup_time, troubleshooting_time)
        return cls(tau_a, r_a, float(setup_time), float(troubleshooting_time))

    @property
    def states(self) -> list[str]:
        """``S0`` ... ``S{m+1}``."""
        return [f"S{i}" for i in range(len(self.tau) + 2)]


def check_chain(
    tau: NDArray[np.float64], r: NDArray[np.float64], setup_time: float, troubleshooting_time: float
) -> None:
    """Raise :class:`ChainError` naming the first bad parameter.

    Parameters
    ----------
    tau, r : ndarray, shape (..., m)
        Sub-plan times (finite, > 0 s, 1/tau finite) and success rates in [0, 1].
    setup_time, troubleshooting_time : float
        t0 and tR (finite, > 0 s).

    Returns
    -------
    None
        When every parameter is usable.

    Raises
    ------
    ChainError
        The first bad parameter, in the order above.

    Examples
    --------
    >>> import numpy as np
    >>> check_chain(np.array([4.0, 1.0]), np.array([0.8, 1.0]), 1.0, 10.0)
    >>> check_chain(np.array([4.0, 0.0]), np.array([0.8, 1.0]), 1.0, 10.0)
    ... # doctest: +IGNORE_EXCEPTION_DETAIL
    Traceback (most recent call last):
    ...
    collabassess.exception.ChainError: every sub-plan time must be finite and > 0 s, got min 0.0
    """
    if tau.ndim < 1 or tau.shape[-1] < 1:
        raise ChainError(f"expected at least one sub-plan time, got shape {tau.shape}")
    if tau.shape != r.shape:
        raise ChainError(f"tau and r must have the same shape, got {tau.shape} and {r.shape}")
    if not np.all(np.isfinite(tau)) or np.any(tau <= 0):
        raise ChainError(
            f"every sub-plan time must be finite and > 0 s, got min {float(tau.min())!r}"
        )
    with np.errstate(over="ignore"):  # tau > 0 here, so 1/tau cannot divide by zero
        if not np.all(np.isfinite(1.0 / tau)):
            raise ChainError("a sub-plan time is so small that its rate 1/t overflows")
    if not np.all((r >= 0) & (r <= 1)):
        raise ChainError("every success rate must lie in [0, 1]")
    for label, value in (
        ("setup time t0", setup_time),
        ("troubleshooting time tR", troubleshooting_time),
    ):
        if not np.isfinite(value) or value <= 0:
            raise ChainError(f"the {label} must be finite and > 0 s, got {value!r}")


def _reach_probabilities(r: NDArray[np.float64]) -> NDArray[np.float64]:
    """P_j = prod_{i<j} r_i along the last axis."""
    reach = np.empty(r.shape)
    reach[..., 0] = 1.0
    np.cumprod(r[..., :-1], axis=-1, out=reach[..., 1:])
    return reach


def _failure_probability(reach: NDArray[np.float64], r: NDArray[np.float64]) -> NDArray[np.float64]:
    """1 - P_m, the chance that an attempt fails before the last sub-plan.

    Computed as 1 - P_m where that is exact enough (P_m <= 1/2: relative error below
    2 eps), and as sum_{k<m} P_k (1 - r_k) - non-negative terms, no cancellation -
    where P_m is close to 1.
    """
    last = reach[..., -1]
    failure = 1.0 - last
    close = last > 0.5
    if np.any(close):
        precise = np.einsum("...k,...k->...", reach[..., :-1], 1.0 - r[..., :-1])
        failure = np.where(close, precise, failure)
    return np.asarray(failure)


def attempt_time(
    tau: NDArray[np.float64],
    r: NDArray[np.float64],
    setup_time: ArrayLike,
    troubleshooting_time: ArrayLike,
) -> NDArray[np.float64]:
    r"""The expected length of one attempt, in s; vectorised over leading axes.

    .. math:: E = \sum_j P_j \tau_j + (1 - P_m)(t_R + t_0), \quad P_j = \prod_{i<j} r_i

    :math:`1 - P_m` is summed as :math:`\sum_{k<m} P_k (1 - r_k)` when
    :math:`P_m` is near 1, so it keeps its relative precision.

    Parameters
    ----------
    tau, r : ndarray, shape (..., m)
        Sub-plan times (s) and success rates.
    setup_time, troubleshooting_time : float or array_like, shape (...)
        t0 and tR (s).

    Returns
    -------
    ndarray, shape (...)
        E (s).

    Examples
    --------
    The worked example of the model: 4 + 0.8 * 1 + 0.2 * (10 + 1) = 7 s.

    >>> import numpy as np
    >>> round(float(attempt_time(np.array([4.0, 1.0]), np.array([0.8, 1.0]), 1.0, 10.0)), 12)
    7.0
    """
    tau, r = np.asarray(tau, dtype=np.float64), np.asarray(r, dtype=np.float64)
    reach = _reach_probabilities(r)
    failure = _failure_probability(reach, r)
    total: NDArray[np.float64] = np.einsum("...k,...k->...", reach, tau) + failure * (
        np.asarray(troubleshooting_time, dtype=np.float64)
        + np.asarray(setup_time, dtype=np.float64)
    )
    return total


def apr_closed_form(
    tau: ArrayLike, r: ArrayLike, setup_time: ArrayLike, troubleshooting_time: ArrayLike
) -> NDArray[np.float64]:
    r"""Average Product Rate by renewal-reward, APR = R / E[attempt] (products per s).

    .. math:: APR = \frac{R}{E}, \quad R = P_m r_m, \quad
              E = \sum_j P_j \tau_j + (1 - P_m)(t_R + t_0)

    with :math:`P_j = \prod_{i<j} r_i`; vectorised over leading axes.

    Parameters
    ----------
    tau : array_like, shape (..., m)
        Equivalent sub-plan times, s (> 0).
    r : array_like, shape (..., m)
        Equivalent sub-plan success rates in [0, 1].
    setup_time, troubleshooting_time : float or array_like, shape (...)
        t0 and tR, s (> 0).

    Returns
    -------
    ndarray, shape (...)
        APR (1/s).

    Examples
    --------
    0.8 / 7 and 0.5 / (2 + 0.5 * 2 + 0.5 * 11) = 0.5 / 8.5; the explicit solve
    of the generator gives the same (see :func:`stationary_explicit`):

    >>> [round(float(a), 6) for a in apr_closed_form([[4.0, 1.0], [2.0, 2.0]],
    ...                                              [[0.8, 1.0], [0.5, 1.0]], 1.0, 10.0)]
    [0.114286, 0.058824]
    """
    tau_a = np.asarray(tau, dtype=float)
    r_a = np.asarray(r, dtype=float)
    reach = _reach_probabilities(r_a)
    good = reach[..., -1] * r_a[..., -1]
    attempt = np.einsum("...k,...k->...", reach, tau_a) + _failure_probability(reach, r_a) * (
        np.asarray(troubleshooting_time, dtype=np.float64)
        + np.asarray(setup_time, dtype=np.float64)
    )
    apr: NDArray[np.float64] = good / attempt
    return apr


def stationary_closed_form(params: ChainParameters) -> NDArray[np.float64]:
    r"""Stationary distribution (S0, S1..Sm, S_{m+1}) from the renewal-reward argument.

    .. math:: \pi_0 = (1 - P_m) t_0 / E, \quad \pi_j = P_j \tau_j / E, \quad
              \pi_{m+1} = (1 - P_m) t_R / E

    Parameters
    ----------
    params : ChainParameters
        The chain.

    Returns
    -------
    ndarray, shape (m + 2,)
        :math:`\pi`, summing to 1.

    Examples
    --------
    E = 7 s: pi = (0.2, 4, 0.8, 2) / 7, as the explicit solve of Q finds it:

    >>> params = ChainParameters.of([4.0, 1.0], [0.8, 1.0], 1.0, 10.0)
    >>> [round(float(p * 7), 12) for p in stationary_closed_form(params)]
    [0.2, 4.0, 0.8, 2.0]
    >>> [round(float(p * 7), 12) for p in stationary_explicit(generator(params))]
    [0.2, 4.0, 0.8, 2.0]
    """
    batch = stationary_closed_form_batch(
        params.tau[None, :], params.r[None, :], params.setup_time, params.troubleshooting_time
    )
    first: NDArray[np.float64] = batch[0]
    return first


def stationary_closed_form_batch(
    tau: NDArray[np.float64],
    r: NDArray[np.float64],
    setup_time: ArrayLike,
    troubleshooting_time: ArrayLike,
) -> NDArray[np.float64]:
    """Vectorised :func:`stationary_closed_form` for arrays of shape (n, m) -> (n, m + 2).

    Parameters
    ----------
    tau, r : ndarray, shape (n, m)
        Sub-plan times (s) and success rates, one chain per row.
    setup_time, troubleshooting_time : float or array_like, shape (n,)
        t0 and tR (s).

    Returns
    -------
    ndarray, shape (n, m + 2)
        One stationary distribution per row.

    Examples
    --------
    The second chain: E = 8.5 s, pi = (0.5, 2, 1, 5) / 8.5.

    >>> import numpy as np
    >>> pi = stationary_closed_form_batch(np.array([[4.0, 1.0], [2.0, 2.0]]),
    ...                                   np.array([[0.8, 1.0], [0.5, 1.0]]), 1.0, 10.0)
    >>> [round(float(p * 8.5), 12) for p in pi[1]]
    [0.5, 2.0, 1.0, 5.0]
    """
    tau, r = np.asarray(tau, dtype=np.float64), np.asarray(r, dtype=np.float64)
    reach = _reach_probabilities(r)
    failure = _failure_probability(reach, r)
    t0 = np.broadcast_to(np.asarray(setup_time, dtype=float), failure.shape)
    t_r = np.broadcast_to(np.asarray(troubleshooting_time, dtype=float), failure.shape)
    occupancy = np.concatenate(
        [(failure * t0)[..., None], reach * tau, (failure * t_r)[..., None]], axis=-1
    )
    pi: NDArray[np.float64] = occupancy / occupancy.sum(axis=-1, keepdims=True)
    return pi


def generator(params: ChainParameters) -> NDArray[np.float64]:
    r"""Dense generator Q (rows sum to 0) of the chain, shape (m + 2, m + 2), rates in 1/s.

    Off the diagonal: :math:`q_{01} = 1/t_0`, :math:`q_{j,j+1} = r_j/\tau_j`
    and :math:`q_{j,m+1} = (1 - r_j)/\tau_j` for j < m, :math:`q_{m1} = 1/\tau_m`,
    :math:`q_{m+1,0} = 1/t_R`; :math:`q_{ii} = -\sum_{k \ne i} q_{ik}`.  With
    m = 1 the completion S1 -> S1 is a self-loop that Q cannot show.

    Parameters
    ----------
    params : ChainParameters
        The chain.

    Returns
    -------
    ndarray, shape (m + 2, m + 2)
        Q (1/s).

    Examples
    --------
    >>> q = generator(ChainParameters.of([4.0, 1.0], [0.8, 1.0], 1.0, 10.0))
    >>> q.round(12).tolist()
    [[-1.0, 1.0, 0.0, 0.0], [0.0, -0.25, 0.2, 0.05], [0.0, 1.0, -1.0, 0.0], [0.1, 0.0, 0.0, -0.1]]
    >>> q.sum(axis=1).tolist()
    [0.0, 0.0, 0.0, 0.0]
    """
    m = len(params.tau)
    n = m + 2
    q = np.zeros((n, n))
    trouble = m + 1
    q[0, 1] = 1.0 / params.setup_time
    q[trouble, 0] = 1.0 / params.troubleshooting_time
    for j in range(1, m):
        tau, r = params.tau[j - 1], params.r[j - 1]
        q[j, j + 1] += r / tau
        q[j, trouble] += (1.0 - r) / tau
    if m > 1:
        q[m, 1] = 1.0 / params.tau[m - 1]
    # With m = 1 the completion S1 -> S1 is a self-loop, invisible in Q.
    np.fill_diagonal(q, 0.0)
    np.fill_diagonal(q, -q.sum(axis=1))
    return q


def stationary_explicit(q: NDArray[np.float64]) -> NDArray[np.float64]:
    r"""Solve pi Q = 0, sum(pi) = 1 from Q alone, without the closed form.

    The recurrent class is found as the one closed strongly connected
    component of the transition graph (transient states get pi = 0 exactly);
    on it the Grassmann-Taksar-Heyman state reduction is run.  GTH uses no
    subtraction, so every pi_i carries a small *relative* error even when it
    is tiny - which a plain LU solve of [Q^T; 1^T] does not give.

    Parameters
    ----------
    q : ndarray, shape (n, n)
        A generator: off-diagonal rates >= 0 (the diagonal is ignored),
        n <= EXPLICIT_SOLVE_MAX_STATES.

    Returns
    -------
    ndarray, shape (n,)
        :math:`\pi` with :math:`\pi Q = 0`, summing to 1.

    Raises
    ------
    ChainError
        Q is not square, too large, has a negative rate, or is not a unichain.

    Examples
    --------
    A two-state chain with rates 2 (0 -> 1) and 3 (1 -> 0): pi = (3, 2) / 5.

    >>> import numpy as np
    >>> pi = stationary_explicit(np.array([[-2.0, 2.0], [3.0, -3.0]]))
    >>> [round(float(p), 12) for p in pi]
    [0.6, 0.4]
    """
    q = np.asarray(q, dtype=np.float64)
    n = q.shape[0]
    if q.ndim != 2 or q.shape != (n, n):
        raise ChainError(f"Q must be square, got shape {q.shape}")
    if n > EXPLICIT_SOLVE_MAX_STATES:
        raise ChainError(
            f"the explicit solve is limited to {EXPLICIT_SOLVE_MAX_STATES} states "
            f"(got {n}); use the closed form"
        )
    rates = np.where(np.eye(n, dtype=bool), 0.0, q)
    if np.any(rates < 0):
        raise ChainError("off-diagonal rates of Q must be >= 0")
    recurrent = _recurrent_class(rates)
    pi = np.zeros(n)
    pi[recurrent] = _gth(rates[np.ix_(recurrent, recurrent)])
    return pi


def _recurrent_class(rates: NDArray[np.float64]) -> NDArray[np.intp]:
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import connected_components

    graph = csr_matrix(rates > 0)
    count, labels = connected_components(graph, directed=True, connection="strong")
    sources, targets = graph.nonzero()
    leaves = labels[sources] != labels[targets]
    open_classes = set(labels[sources[leaves]].tolist())
    closed = [c for c in range(count) if c not in open_classes]
    if len(closed) != 1:
        raise ChainError(
            f"the chain has {len(closed)} closed classes; a task-plan chain must be a unichain"
        )
    return np.flatnonzero(labels == closed[0])


def _gth(rates: NDArray[np.float64]) -> NDArray[np.float64]:
    r"""GTH state reduction in blocks of :data:`_GTH_BLOCK` states, then back-substitution.

    Eliminating state k divides column k by its outflow
    :math:`s_k = \sum_{j<k} a_{kj}` and adds :math:`a_{ik} a_{kj}` to every
    :math:`a_{ij}`, i, j < k.  Inside a block the rows and columns that the
    block still needs are updated at once; the leading part outside it only
    needs the sum of the block's rank-1 terms, which is one matrix product
    :math:`A_{SS} \mathrel{+}= A_{SB} A_{BS}` (BLAS) instead of one
    :math:`k \times k` pass per state.  Every term stays a sum of products
    of non-negative numbers, so no subtraction enters.
    """
    a = np.array(rates, dtype=np.float64)
    n = a.shape[0]
    end = n
    while end > 1:
        start = max(1, end - _GTH_BLOCK)
        for k in range(end - 1, start - 1, -1):
            a[:k, k] /= a[k, :k].sum()
            a[start:k, :k] += np.outer(a[start:k, k], a[k, :k])
            a[:start, start:k] += np.outer(a[:start, k], a[k, start:k])
        a[:start, :start] += a[:start, start:end] @ a[start:end, :start]
        end = start
    pi = np.zeros(n)
    pi[0] = 1.0
    for k in range(1, n):
        pi[k] = pi[:k] @ a[:k, k]
    normalised: NDArray[np.float64] = pi / pi.sum()
    return normalised


def apr_from_stationary(pi: NDArray[np.float64], params: ChainParameters) -> float:
    r"""APR = pi_m r_m / tau_m (eq. 3.50), products per s.

    The rate of good completions: the share of time in the last sub-plan
    times its completion rate :math:`1/\tau_m` and its success rate.

    Parameters
    ----------
    pi : ndarray, shape (m + 2,)
        The stationary distribution.
    params : ChainParameters
        The chain.

    Returns
    -------
    float
        APR (1/s).

    Examples
    --------
    From the explicit solve, the closed form's 0.8 / 7:

    >>> params = ChainParameters.of([4.0, 1.0], [0.8, 1.0], 1.0, 10.0)
    >>> round(apr_from_stationary(stationary_explicit(generator(params)), params), 12)
    0.114285714286
    >>> round(0.8 / 7, 12)
    0.114285714286
    """
    m = len(params.tau)
    return float(np.float64(pi[m]) * params.r[m - 1] / params.tau[m - 1])


STATE_MEANINGS_SETUP = "setup"
STATE_MEANINGS_TROUBLE = "troubleshooting"


def state_meanings(subplan_ids: list[str]) -> list[str]:
    """What each state S0, S1..Sm, S_{m+1} of the thesis chain means, in words.

    Parameters
    ----------
    subplan_ids : list of str
        The sub-plans' names, in order.

    Returns
    -------
    list of str
        m + 2 phrases, one per state.

    Examples
    --------
    >>> state_meanings(["SP1", "SP2"])
    ['setup', 'executing SP1', 'executing SP2', 'troubleshooting']
    """
    return (
        [STATE_MEANINGS_SETUP] + [f"executing {s}" for s in subplan_ids] + [STATE_MEANINGS_TROUBLE]
    )
