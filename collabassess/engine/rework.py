"""The rework cost of a sub-plan's failure under the thesis semantics.

A failure of equivalent sub-plan j is a failure of exactly one of its
detection actions: the first to fail, the checks taken in the sub-plan's
action order (absorbed checks fail late, at the sub-plan's end, so the order
is the listed one).  With the sub-plan's actions a_1 .. a_n in that order and
r_i their success rates (1 for an action that is no check),

    P_k = (prod_{i<k} r_i) (1 - r_k)     the chance that a_k is the first to fail,

so sum_k P_k = 1 - r_j.  The expected rework of an attempt of j that reaches
it is e_j = sum_k P_k c_k, and the cost of one failure of j is

    c_j = e_j / (1 - r_j)                (0 where r_j = 1: j never fails),

the same for the cost per second C_j and the cost per failure.  The cash
flow's terms (1 - r_j) C_j and phi_j c_j then charge each check its own cost
once per failure of its own.  A sub-plan with one detection action has
c_j = that action's cost exactly, as the thesis defines it; summing the
checks' costs instead would charge every failure of a sub-plan with two
checks both their costs.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from numpy.typing import NDArray

from collabassess.plan.reduce import Reduction, Segment
from collabassess.taskspec.models import SpecModel

__all__ = [
    "check_costs",
    "first_failure_chances",
    "first_failure_derivative",
    "subplan_rework",
]


def first_failure_chances(rates: NDArray[np.float64]) -> NDArray[np.float64]:
    """P_k = (prod_{i<k} r_i) (1 - r_k) along the last axis.

    Examples
    --------
    >>> [round(float(p), 12) for p in first_failure_chances(np.array([0.9, 1.0, 0.8]))]
    [0.1, 0.0, 0.18]
    """
    before = np.concatenate(
        [np.ones((*rates.shape[:-1], 1)), np.cumprod(rates, axis=-1)[..., :-1]], axis=-1
    )
    return before * (1.0 - rates)


def first_failure_derivative(rates: NDArray[np.float64], a: int) -> NDArray[np.float64]:
    """dP_k / dr_a for one sub-plan's rates (shape (n,)), without dividing by any r.

    0 for k < a; -prod_{i<a} r_i for k = a; prod_{i<k, i != a} r_i (1 - r_k) for k > a.

    Examples
    --------
    >>> [round(float(d), 12) for d in first_failure_derivative(np.array([0.9, 0.8]), 0)]
    [-1.0, 0.2]
    """
    others = rates.copy()
    others[a] = 1.0
    before = np.concatenate(([1.0], np.cumprod(others)[:-1]))
    out = before * (1.0 - rates)
    out[:a] = 0.0
    out[a] = -before[a]
    return out


def check_costs(
    model: SpecModel, segment: Segment, cost: str
) -> tuple[list[str], NDArray[np.float64]]:
    """A sub-plan's detection actions in its order, and each one's ``cost`` field (EUR)."""
    checks = [a for a in segment.actions if model.actions[a].detection]
    return checks, np.array([float(getattr(model.actions[a], cost)) for a in checks])


def subplan_rework(
    model: SpecModel,
    reduction: Reduction,
    action_success: Mapping[str, NDArray[np.float64]],
    cost: str,
    variants: int,
) -> NDArray[np.float64]:
    """c_j (module docstring) of every sub-plan, for each variant: shape (variants, m).

    ``cost`` names the action field (``rework_cost_per_second`` or
    ``rework_cost_per_failure``); ``action_success`` holds each action's
    success rate per variant.  A sub-plan with at most one detection action
    takes that action's cost as it is (no rounding).
    """
    out = np.zeros((variants, len(reduction.segments)))
    for j, segment in enumerate(reduction.segments):
        checks, costs = check_costs(model, segment, cost)
        if len(checks) <= 1 or not np.any(costs):
            out[:, j] = costs.sum()
            continue
        rates = np.stack([np.broadcast_to(action_success[a], (variants,)) for a in checks], -1)
        chances = first_failure_chances(rates)
        failing = chances.sum(axis=-1)
        expected = chances @ costs
        out[:, j] = np.divide(expected, failing, out=np.zeros(variants), where=failing > 0)
    return out
