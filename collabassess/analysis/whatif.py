"""Estimating a new strategy: APR as sub-plan j takes Delta t longer and succeeds with r_new.

With P_j = prod_{i<j} r_i fixed (earlier sub-plans are unchanged), replacing
(tau_j, r_j) by (tau_j + dt, r_new) gives

    APR(dt, r_new) = R(r_new) / (E0(r_new) + P_j dt)

where R and E0 are the chain's good-product probability and attempt time
with r_new and dt = 0.  The break-even dt* solves APR(dt*, r_new) = APR_base:

    dt* = (R(r_new) / APR_base - E0(r_new)) / P_j

The strategy pays off in time when dt < dt*; dt* < 0 means it never does.
"""

from __future__ import annotations

import numpy as np

from collabassess.exception import AnalysisError
from collabassess.markov.chain import apr_closed_form, attempt_time
from collabassess.results import WhatIf

__all__ = ["whatif"]


def whatif(
    tau: np.ndarray,
    r: np.ndarray,
    setup_time: float,
    troubleshooting_time: float,
    j: int,
    success_new: float | None = None,
    max_delta: float | None = None,
    points: int = 101,
    *,
    task_plan: str = "",
    variant: dict[str, bool] | None = None,
) -> WhatIf:
    r"""Curve APR(dt), exact break-even dt*, and dt*(r) over a range of r (the region).

    With :math:`P_j = \prod_{i<j} r_i`, replacing :math:`(\tau_j, r_j)` by
    :math:`(\tau_j + \Delta t, r_{new})` gives
    :math:`APR(\Delta t) = R(r_{new}) / (E_0(r_{new}) + P_j \Delta t)` and the
    break-even :math:`\Delta t^* = (R(r_{new}) / APR_{base} - E_0(r_{new})) / P_j`
    (module docstring).  The region is :math:`\Delta t^*(r)` on 21 rates from
    :math:`\min(r_j, r_{new})` to 1.

    Parameters
    ----------
    tau, r : ndarray, shape (m,)
        Equivalent sub-plan times (s) and success rates.
    setup_time, troubleshooting_time : float
        t0 and tR (s).
    j : int
        The sub-plan that changes, from 0.
    success_new : float or None
        Its new success rate in [0, 1] (None: unchanged).
    max_delta : float or None
        The end of the curve's dt axis, > 0 (None: twice dt*, at least tau_j).
    points : int, default 101
        Points on the curve.
    task_plan : str
        The plan's name, for the result.
    variant : dict of str to bool or None
        The variant, for the result.

    Returns
    -------
    WhatIf
        Base APR, APR at dt = 0, dt*, the curve and the region.

    Raises
    ------
    AnalysisError
        No sub-plan j, a success rate outside [0, 1], or max_delta <= 0.

    Examples
    --------
    tau = (3, 2), r = (0.9, 1), t0 = 1, tR = 5: APR_base = 0.9 / 5.4; a perfect
    SP1 gives 1 / 5, and dt* = (1 / (1/6) - 5) / 1 = 1 s:

    >>> import numpy as np
    >>> w = whatif(np.array([3.0, 2.0]), np.array([0.9, 1.0]), 1.0, 5.0, 0, 1.0)
    >>> round(w.apr_base, 6), round(w.apr_new_at_zero, 6), round(w.breakeven_delta_t, 9)
    (0.166667, 0.2, 1.0)
    >>> w.curve[-1]["delta_t"], w.curve[-1]["apr"]   # max(2 dt*, tau_1) = 3 s: 1 / (5 + 3)
    (3.0, 0.125)
    """
    tau = np.asarray(tau, dtype=float)
    r = np.asarray(r, dtype=float)
    m = len(tau)
    if not 0 <= j < m:
        raise AnalysisError(f"sub-plan SP{j + 1} does not exist; the plan has SP1..SP{m}")
    r_new = float(r[j] if success_new is None else success_new)
    if not 0 <= r_new <= 1:
        raise AnalysisError(f"success_new={r_new} must lie in [0, 1]", parameter="success_new")
    base = float(apr_closed_form(tau, r, setup_time, troubleshooting_time))
    reach = float(np.prod(r[:j]))

    def breakeven(success: float) -> float:
        rr = r.copy()
        rr[j] = success
        good = float(np.prod(rr))
        e0 = float(attempt_time(tau, rr, setup_time, troubleshooting_time))
        if base <= 0:
            return float("inf") if good > 0 else float("nan")
        return (good / base - e0) / reach  # base > 0, so every earlier r, and reach, is > 0

    dt_star = breakeven(r_new)
    if max_delta is None:
        max_delta = max(2 * dt_star, tau[j]) if np.isfinite(dt_star) and dt_star > 0 else tau[j]
    if max_delta <= 0:
        raise AnalysisError(f"max_delta={max_delta} must be > 0 s", parameter="max_delta")
    deltas = np.linspace(0.0, max_delta, points)
    taus = np.tile(tau, (points, 1))
    taus[:, j] += deltas
    rs = np.tile(r, (points, 1))
    rs[:, j] = r_new
    aprs = apr_closed_form(taus, rs, setup_time, troubleshooting_time)
    lo = min(r[j], r_new)
    grid = np.linspace(lo, 1.0, 21)
    region = [{"success": float(s), "breakeven_delta_t": breakeven(float(s))} for s in grid]
    return WhatIf(
        task_plan,
        variant or {},
        f"SP{j + 1}",
        float(tau[j]),
        float(r[j]),
        r_new,
        base,
        float(aprs[0]),
        dt_star,
        [{"delta_t": float(d), "apr": float(a)} for d, a in zip(deltas, aprs, strict=True)],
        region,
    )
