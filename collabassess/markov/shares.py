"""Where the time goes in the thesis chain: time shares, an OEE split and agent busy shares.

With pi the stationary distribution (closed form) and P_j = prod_{i<j} r_i:

- setup = pi_0, troubleshooting = pi_{m+1};
- the time in Sj belongs to the attempt that runs sub-plan j, and that attempt
  ends in a good product iff sub-plans j ... m all succeed, with probability
  G_j = prod_{i>=j} r_i (r_m included: a bad product wastes the whole attempt).
  Sojourns are independent of outcomes, so by renewal-reward

      productive = sum_j pi_j G_j,     wasted = sum_j pi_j (1 - G_j),

  and the four shares sum to 1.  1 - G_j is formed as -expm1(sum log r_i),
  which keeps its relative precision when every r is near 1.

OEE split against the ideal cycle (every r = 1, no setup or troubleshooting:
ideal rate 1 / sum_j tau_j):

- availability = sum_j pi_j = 1 - setup - troubleshooting (the share of time
  spent working on sub-plans);
- quality = productive / (productive + wasted);
- performance = APR sum_j tau_j / productive.

Their product is APR sum_j tau_j = APR / ideal rate exactly.  In this chain
the good attempts run at the nominal times, productive = APR sum_j tau_j
(good attempts per second times the mean length of a good attempt), so
performance is 1 up to rounding: the thesis chain has no speed loss.

Busy share of a lane (an executor): an action of sub-plan j is executed in an
attempt iff the attempt reaches j (probability P_j), attempts start at the
rate 1 / E[attempt], so with T_{l,j} the summed mean times of lane l's actions
in sub-plan j

    busy_l = sum_j P_j T_{l,j} / E[attempt],    idle_l = 1 - busy_l.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from collabassess.markov.chain import (
    ChainParameters,
    apr_closed_form,
    attempt_time,
    stationary_closed_form,
)
from collabassess.markov.concurrent import ConcurrentChain, running_actions
from collabassess.results import AgentShare, OeeSplit, TimeShares

__all__ = [
    "busy_shares",
    "concurrent_busy_shares",
    "concurrent_oee_split",
    "concurrent_time_shares",
    "oee_split",
    "success_to_end",
    "time_shares",
]


def success_to_end(r: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(G_j, 1 - G_j) with G_j = prod_{i>=j} r_i, the chance an attempt at sub-plan j ends well.

    1 - G_j = -expm1(sum_{i>=j} log r_i): no cancellation when every r is near 1.
    """
    with np.errstate(divide="ignore"):
        logs = np.log(r)
    tail = np.cumsum(logs[::-1])[::-1]
    return np.exp(tail), -np.expm1(tail)


def time_shares(params: ChainParameters) -> TimeShares:
    """Long-run shares of time in setup, troubleshooting, productive and wasted work (sum 1)."""
    pi = stationary_closed_form(params)
    good, bad = success_to_end(params.r)
    work = pi[1:-1]
    return TimeShares(
        setup=float(pi[0]),
        troubleshooting=float(pi[-1]),
        productive=float(work @ good),
        wasted=float(work @ bad),
    )


def oee_split(params: ChainParameters, shares: TimeShares | None = None) -> OeeSplit:
    """Availability, performance and quality with A x P x Q = APR / (1 / sum tau) (see above)."""
    shares = shares or time_shares(params)
    apr = float(
        apr_closed_form(params.tau, params.r, params.setup_time, params.troubleshooting_time)
    )
    cycle = float(params.tau.sum())
    working = shares.productive + shares.wasted
    quality = shares.productive / working if working > 0 else 0.0
    performance = apr * cycle / shares.productive if shares.productive > 0 else 1.0
    return OeeSplit(
        availability=working,
        performance=performance,
        quality=quality,
        oee=apr * cycle,
        ideal_rate=1.0 / cycle,
    )


def busy_shares(params: ChainParameters, lane_times: ArrayLike) -> list[AgentShare]:
    """Busy and idle shares of each lane from its action times per sub-plan.

    Parameters
    ----------
    params : ChainParameters
        The chain.
    lane_times : array (lanes, m)
        T_{l,j}, s: the summed mean times of lane l's actions in sub-plan j (a
        joint action counts in every lane that holds it).

    Returns
    -------
    list of AgentShare
        busy_l = sum_j P_j T_{l,j} / E[attempt] and idle_l = 1 - busy_l, per lane.
    """
    times = np.atleast_2d(np.asarray(lane_times, dtype=float))
    reach = np.concatenate([[1.0], np.cumprod(params.r[:-1])])
    attempt = float(
        attempt_time(params.tau, params.r, params.setup_time, params.troubleshooting_time)
    )
    busy = times @ reach / attempt
    return [AgentShare(float(b), float(1.0 - b)) for b in busy]


def _attempt_outcomes(chain: ConcurrentChain) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(g_s, b_s): the chance that the attempt running in state s ends in a product, or fails.

    Inside an attempt the chain moves along ``forward`` (rates F) with exit rates
    lambda, so on the running states (diag(lambda) - F) g = c and
    (diag(lambda) - F) b = f, with c the product rate and f the rate at which
    the state's own attempt fails (not a failure at the start of the attempt
    after a product, which belongs to that next attempt); b is solved for,
    not taken as 1 - g, so it keeps its relative precision when every check
    nearly always passes.
    """
    from scipy import sparse
    from scipy.sparse.linalg import splu

    running = slice(2, chain.state_count)
    system = (sparse.diags(chain.exit_rates) - chain.forward).tocsc()[running, running]
    factor = splu(system.tocsc())
    good, bad = np.zeros(chain.state_count), np.zeros(chain.state_count)
    good[running] = factor.solve(np.asarray(chain.completion[running], dtype=float))
    bad[running] = factor.solve(np.asarray(chain.attempt_failure[running], dtype=float))
    return good, bad


def concurrent_time_shares(chain: ConcurrentChain, stationary: ArrayLike) -> TimeShares:
    """Setup, troubleshooting, productive and wasted shares of a concurrent chain (sum 1).

    productive = sum_s pi_s g_s and wasted = sum_s pi_s b_s over the running states,
    g and b from :func:`_attempt_outcomes`: by renewal-reward, as for the thesis chain.
    """
    pi = np.asarray(stationary, dtype=float)
    good, bad = _attempt_outcomes(chain)
    return TimeShares(
        setup=float(pi[chain.setup_state]),
        troubleshooting=float(pi[chain.troubleshooting_state]),
        productive=float(pi @ good),
        wasted=float(pi @ bad),
    )


def concurrent_oee_split(apr: float, shares: TimeShares) -> OeeSplit:
    """Availability and quality as for the thesis chain; performance 1 by definition.

    The ideal cycle is the mean makespan of an attempt whose every check passes,
    E[M], with the actions' own random times.  Times do not depend on the checks'
    outcomes, so an attempt that ends well lasts M in distribution and, by
    renewal-reward, productive = APR E[M]: E[M] = productive / APR, and
    performance = APR E[M] / productive = 1.  The concurrent chain has no speed
    factor apart from the plan itself; lanes waiting on each other show in the
    agents' idle shares, not here.
    """
    working = shares.productive + shares.wasted
    quality = shares.productive / working if working > 0 else 0.0
    ideal = apr / shares.productive if shares.productive > 0 and apr > 0 else 0.0
    oee = working * quality
    return OeeSplit(
        availability=working, performance=1.0, quality=quality, oee=oee, ideal_rate=ideal
    )


def concurrent_busy_shares(
    chain: ConcurrentChain, stationary: ArrayLike, owned: list[list[int]]
) -> list[AgentShare]:
    """Busy and idle shares of agents owning actions (indices into the chain's actions).

    busy_o = sum_s pi_s 1{some action of o runs in s}: an agent is busy while any
    action it owns is running, whatever else runs beside it.
    """
    from scipy import sparse

    pi = np.asarray(stationary, dtype=float)
    runs = running_actions(chain)
    out = []
    for actions in owned:
        member = np.zeros(runs.shape[1])
        member[actions] = 1.0
        busy_state = (runs @ sparse.csr_matrix(member[:, None])).toarray().ravel() > 0
        busy = float(pi[busy_state].sum())
        out.append(AgentShare(busy, 1.0 - busy))
    return out
