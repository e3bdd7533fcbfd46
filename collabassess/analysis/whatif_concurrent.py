"""The what-if under the concurrent semantics: each point an exact solve of the variant's chain.

The closed form of :mod:`collabassess.analysis.whatif` holds for the thesis
semantics only; under the concurrent semantics the new strategy's extra time
and success go onto one action of the variant's own timed network and every
APR(dt) is an answer of the engine.  This module is apart from the closed
form so that the arrays-only statistics (``collabassess.stats``) never load
the engine.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from collabassess.engine.methods import network_seed, variant_apr
from collabassess.engine.options import EvaluationOptions
from collabassess.engine.select import SelectedVariant
from collabassess.exception import AnalysisError
from collabassess.results import WhatIf

__all__ = ["whatif_concurrent"]


def _target_action(chosen: SelectedVariant, j: int) -> str:
    """The action that takes the extra time under the concurrent semantics.

    The detection action that closes sub-plan j (the one of its coordination
    product that is a detection action), or the last action of the last sub-plan.
    """
    segment = chosen.reduction.segments[j]
    actions = chosen.spec.model.actions
    for action in segment.closing:
        if actions[action].detection:
            return action
    return segment.actions[-1]


class _ConcurrentWhatIf:
    """APR of one variant with extra time and a new success on one sub-plan's closing action."""

    def __init__(self, chosen: SelectedVariant, j: int, options: EvaluationOptions):
        self.j, self.options = j, options
        self.r_j = float(chosen.r[j])
        self.net = chosen.timed_network(options.cv)
        target = _target_action(chosen, j)
        position = {a: i for i, a in enumerate(self.net.actions)}
        self.target = position[target]
        # The sub-plan's r is the product over its actions; all but the target stay.
        self.others = math.prod(
            float(self.net.success[position[a]])
            for a in chosen.reduction.segments[j].actions
            if a != target
        )
        self.own = float(self.net.time[self.target])
        # One Monte Carlo stream for every change tried (common random numbers), so
        # that a simulated APR moves with the change, not with the noise.
        self.seed = network_seed(options.seed, self.net)
        self.base = self.apr(0.0, self.r_j)

    def action_success(self, success: float) -> float:
        if abs(success - self.r_j) <= 1e-15:
            return float(self.net.success[self.target])
        if not self.net.detection[self.target]:
            raise AnalysisError(
                f"SP{self.j + 1} ends without a detection action, so under "
                "the concurrent semantics its success cannot change"
            )
        if self.others <= 0 or success / self.others > 1 + 1e-12:
            raise AnalysisError(
                f"SP{self.j + 1} cannot reach r = {success:g}: its other "
                f"detection actions already give {self.others:.6g}"
            )
        return min(1.0, success / self.others)

    def apr(self, dt: float, success: float) -> float:
        time, rate = self.net.time.copy(), self.net.success.copy()
        time[self.target] = max(0.0, time[self.target] + dt)
        rate[self.target] = self.action_success(success)
        changed = dataclasses.replace(self.net, time=time, success=rate)
        return variant_apr(changed, self.options, seed=self.seed)

    def breakeven(self, success: float) -> float:
        from scipy.optimize import brentq

        def gap(dt: float) -> float:
            return self.apr(dt, success) - self.base

        at_zero = gap(0.0)
        if at_zero == 0:
            return 0.0
        if at_zero < 0:
            if gap(-self.own) < 0:
                return math.nan
            return float(brentq(gap, -self.own, 0.0, xtol=1e-12))
        upper = max(self.own, 1.0)
        for _ in range(60):
            if gap(upper) < 0:
                return float(brentq(gap, 0.0, upper, xtol=1e-12))
            upper *= 2
        return math.inf


def whatif_concurrent(
    chosen: SelectedVariant,
    j: int,
    success_new: float | None = None,
    max_delta: float | None = None,
    options: EvaluationOptions | None = None,
    points: int = 101,
) -> WhatIf:
    r"""The what-if under the concurrent semantics, each point an exact chain solve.

    The new strategy adds dt to the action that closes sub-plan j (its
    detection action; the last action for the last sub-plan) and sets that
    action's success so that the sub-plan's r becomes r_new.  APR(dt) has no
    closed form here: the break-even dt* is the root of
    :math:`APR(\Delta t) - APR_{base}` (Brent's method), searched down to
    minus the action's time when even no extra time does not pay off (nan
    when saving all of it would not either).

    Parameters
    ----------
    chosen : SelectedVariant
        The variant (:func:`collabassess.api.select`).
    j : int
        The sub-plan that changes, from 0.
    success_new : float or None
        Its new success rate in [0, 1] (None: unchanged).
    max_delta : float or None
        The end of the curve's dt axis, > 0 (None: twice dt*, at least tau_j).
    options : EvaluationOptions or None
        The evaluation (default: the concurrent semantics).
    points : int, default 101
        Points on the curve.

    Returns
    -------
    WhatIf
        Base APR, APR at dt = 0, dt*, the curve and the region of dt*(r).

    Raises
    ------
    AnalysisError
        A sub-plan that does not exist, an r_new outside [0, 1], or an r_new that
        the closing action cannot give (above 1, or a change on a sub-plan that
        ends without a detection action).

    Examples
    --------
    A plan of one lane, where the concurrent chain's APR equals the thesis's
    closed form (renewal-reward depends on the means only): P1 of the
    single-arm spec has SP1 = 4 s (r = 0.95) and SP2 = 4.9 s, so the base
    APR is 0.95 / 9.005 and dt* = 9.005 / 0.95 - 8.9 = 0.578947 s, as
    :func:`collabassess.analysis.whatif.whatif` finds it:

    >>> from collabassess.api import select
    >>> from collabassess.engine.options import EvaluationOptions
    >>> chosen = select("specs/non-collaboration.yaml", "P1")
    >>> concurrent = EvaluationOptions(semantics="concurrent")
    >>> w = whatif_concurrent(chosen, 0, 1.0, options=concurrent, points=3)
    >>> round(w.apr_base, 6), round(w.breakeven_delta_t, 6)
    (0.105497, 0.578947)
    >>> [round(p["apr"], 6) for p in w.curve]   # 1 / (8.9 + dt), dt = 0, 2, 4
    [0.11236, 0.091743, 0.077519]
    """
    options = options or EvaluationOptions(semantics="concurrent")
    m = len(chosen.tau)
    if not 0 <= j < m:
        raise AnalysisError(f"sub-plan SP{j + 1} does not exist; the plan has SP1..SP{m}")
    model = _ConcurrentWhatIf(chosen, j, options)
    r_new = model.r_j if success_new is None else float(success_new)
    if not 0 <= r_new <= 1:
        raise AnalysisError(f"success_new={r_new} must lie in [0, 1]", parameter="success_new")
    dt_star = model.breakeven(r_new)
    if max_delta is None:  # as the thesis form: twice the break-even, at least the sub-plan time
        tau_j = float(chosen.tau[j])
        grown = math.isfinite(dt_star) and dt_star > 0
        max_delta = max(2 * dt_star, tau_j) if grown else tau_j
    if max_delta <= 0:
        raise AnalysisError(f"max_delta={max_delta} must be > 0 s", parameter="max_delta")
    curve = [
        {"delta_t": float(d), "apr": model.apr(float(d), r_new)}
        for d in np.linspace(0.0, max_delta, points)
    ]
    region = []
    # The target itself is on the grid: the region reaches it even where the closing
    # action cannot raise r much further (the region then ends at the last r it reaches).
    grid = np.union1d(np.linspace(min(model.r_j, r_new), 1.0, 21), [r_new])
    for s in grid:
        try:
            region.append({"success": float(s), "breakeven_delta_t": model.breakeven(float(s))})
        except AnalysisError:
            break  # the closing action cannot reach this r
    return WhatIf(
        chosen.task_plan,
        dict(chosen.variant),
        f"SP{j + 1}",
        float(chosen.tau[j]),
        model.r_j,
        r_new,
        model.base,
        curve[0]["apr"],
        dt_star,
        curve,
        region,
    )
