"""Information vectors (time, success) of actions under strategy variants, vectorised.

A change effect of a strategy that is on replaces or adjusts an action's
information, in strategy order (``apply`` first, then ``factors``) and within
one effect in the order ``time``, ``time_scale``, ``time_delta``, then
``success``, ``failure_scale``:

    t <- time;  t <- t * time_scale;  t <- t + time_delta
    r <- success;  r <- 1 - (1 - r) * failure_scale
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
from numpy.typing import NDArray

from collabassess.diagnostics import KeyPath
from collabassess.exception import StructureError
from collabassess.plan.variants import ResolvedPlan, change_effects
from collabassess.taskspec.models import MAX_TIME, ChangeEffect, SpecModel

__all__ = ["Information", "factors_touching", "variant_information"]

Information = tuple[dict[str, NDArray[np.float64]], dict[str, NDArray[np.float64]]]


def variant_information(
    model: SpecModel,
    resolved: ResolvedPlan,
    actions: Iterable[str],
    variants: NDArray[np.bool_],
    *,
    with_setup: bool = True,
) -> Information:
    """Times (s) and success rates per action for a batch of variants.

    Parameters
    ----------
    actions
        The actions to compute; ``with_setup`` adds the plan's setup and
        troubleshooting actions.
    variants : bool array (n, k)
        On/off of the plan's k factors, one row per variant.

    Returns
    -------
    times, successes
        Per action id, arrays of shape (n,).

    Raises
    ------
    StructureError
        A change that makes a time negative or a failure probability exceed 1.
    """
    n = variants.shape[0]
    ids = list(dict.fromkeys(actions))
    if with_setup:
        ids += [resolved.setup, resolved.troubleshooting]
    # One block per quantity, a row per action (each row its own memory: a change
    # rebinds an action's row, never writes into it); far cheaper than an array each.
    rows = [model.actions[a] for a in ids]
    time_rows = np.repeat(np.array([a.time for a in rows], dtype=float)[:, None], n, axis=1)
    success_rows = np.repeat(np.array([a.success for a in rows], dtype=float)[:, None], n, axis=1)
    times = dict(zip(ids, time_rows, strict=True))
    succ = dict(zip(ids, success_rows, strict=True))
    factor_column = {f: i for i, f in enumerate(resolved.factors)}
    for name in resolved.strategy_order:
        mask = variants[:, factor_column[name]] if name in factor_column else np.ones(n, bool)
        if not mask.any():
            continue
        for index, effect in change_effects(model, name):
            if effect.change in times:
                _apply_change(effect, mask, times, succ, ("strategies", name, "effects", index))
    return times, succ


def _apply_change(
    effect: ChangeEffect,
    mask: NDArray[np.bool_],
    times: dict[str, NDArray[np.float64]],
    succ: dict[str, NDArray[np.float64]],
    path: KeyPath,
) -> None:
    """Apply one change effect where ``mask`` holds (the variants with its strategy on)."""
    target = effect.change
    t = times[target]
    if effect.time is not None:
        t = np.where(mask, effect.time, t)
    if effect.time_scale is not None:
        t = np.where(mask, t * effect.time_scale, t)
    if effect.time_delta is not None:
        t = np.where(mask, t + effect.time_delta, t)
    if np.any(t > MAX_TIME):
        raise StructureError(
            (*path, "time_scale" if effect.time_scale is not None else "time_delta"),
            "time-too-large",
            f"this change makes the time of {target!r} exceed {MAX_TIME:g} s "
            f"({float(t.max()):g} s)",
            "times are in seconds; use a smaller time_scale or time_delta",
        )
    if np.any(t < 0):
        raise StructureError(
            (*path, "time_delta"),
            "negative-time",
            f"this change makes the time of {target!r} negative ({float(t.min()):g} s)",
            "use a smaller time_delta",
        )
    times[target] = t
    s = succ[target]
    if effect.success is not None:
        s = np.where(mask, effect.success, s)
    if effect.failure_scale is not None:
        s = np.where(mask, 1.0 - (1.0 - s) * effect.failure_scale, s)
        if np.any(s < 0):
            raise StructureError(
                (*path, "failure_scale"),
                "success-range",
                f"this failure_scale makes the failure probability of {target!r} exceed 1",
                "use a smaller failure_scale",
            )
    succ[target] = s


def factors_touching(
    model: SpecModel, resolved: ResolvedPlan, actions: Iterable[str]
) -> tuple[str, ...]:
    """The plan's factors whose change effects touch any of ``actions``, in factor order."""
    wanted = set(actions)
    return tuple(
        f for f in resolved.factors if any(e.change in wanted for _, e in change_effects(model, f))
    )
