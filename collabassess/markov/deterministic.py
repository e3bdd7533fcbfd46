"""The concurrent semantics solved exactly when every action time is deterministic.

With fixed times t_i every attempt runs the same schedule: an action starts
when its predecessors have finished, so its completion time is the longest
path to it,

    C_i = max_{p in pred(i)} C_p + t_i      (C_i = t_i without predecessors).

The detection actions are met in the order of their completion times; ties
are broken in topological order (a tie between two failing checks changes no
time, only which check its failure flow is charged to).  With the checks in
that order j = 1..m, success rates r_j and S = prod_j r_j,

    P(abort at j) = prod_{i<j} r_i (1 - r_j),
    E[attempt]    = sum_j P(abort at j) C_j + S C_end,    C_end = max_i C_i,
    E[cycle]      = E[attempt] + (1 - S)(tR + t0),
    APR = S / E[cycle],    phi_j = P(abort at j) / E[cycle].

Setup t0 and troubleshooting tR run alone after a failed attempt, so they
enter by their means only (their cvs do not matter).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from collabassess.exception import ChainError
from collabassess.markov.montecarlo import TimedNetwork

__all__ = ["DeterministicSolution", "completion_times", "solve_deterministic"]


@dataclass(frozen=True)
class DeterministicSolution:
    """APR (1/s), success S, E[attempt] and E[cycle] (s), and each check's failure flow (1/s).

    ``failure_flows[d]`` belongs to ``detection_actions[d]`` (topological
    order); ``check_order`` lists the detection actions in the order an
    attempt meets them.
    """

    apr: float
    success: float
    attempt_time: float
    cycle_time: float
    detection_actions: tuple[str, ...]
    failure_flows: tuple[float, ...]
    check_order: tuple[str, ...]
    method: str


def completion_times(net: TimedNetwork) -> tuple[float, ...]:
    """C_i = max over predecessors p of C_p, plus t_i: the longest path to each action (s)."""
    done: list[float] = []
    for i, preds in enumerate(net.predecessors):
        done.append(max((done[p] for p in preds), default=0.0) + float(net.time[i]))
    return tuple(done)


def solve_deterministic(net: TimedNetwork, *, ignore_cv: bool = False) -> DeterministicSolution:
    """The exact APR of a network whose action times are all deterministic.

    See the module docstring for the formula.  With ``ignore_cv`` the times
    are taken at their means whatever their cvs (the APR of the mean-time
    schedule, which is not the APR of random times).

    Raises
    ------
    ChainError
        An action that takes time has a cv > 0 (and not ``ignore_cv``), or an
        attempt cycle of zero length (every action and recovery zero-time).
    """
    random = [a for a, t, cv in zip(net.actions, net.time, net.cv, strict=True) if t > 0 and cv > 0]
    if random and not ignore_cv:
        raise ChainError(
            f"{random[0]!r} has cv > 0: its time is not deterministic; evaluate by the "
            "concurrent chain or Monte Carlo, or give it cv 0"
        )
    done = completion_times(net)
    detections = [i for i in range(len(net.actions)) if net.detection[i]]
    order = sorted(detections, key=lambda i: (done[i], i))  # ties: topological order
    reach, attempt, abort = 1.0, 0.0, dict.fromkeys(detections, 0.0)
    for i in order:
        r = float(net.success[i])
        abort[i] = reach * (1.0 - r)
        attempt += abort[i] * done[i]
        reach *= r
    success = reach
    attempt += success * max(done)
    cycle = attempt + (1.0 - success) * (net.troubleshooting_time + net.setup_time)
    if not (math.isfinite(cycle) and cycle > 0):
        raise ChainError(f"the expected cycle time is {cycle!r} s: some action must take time")
    return DeterministicSolution(
        success / cycle,
        success,
        attempt,
        cycle,
        net.detection_actions,
        tuple(abort[i] / cycle for i in detections),
        tuple(net.actions[i] for i in order),
        "longest paths of the deterministic times; checks in completion order",
    )
