"""Whether a strategy pays and up to what price; what if one action changed.

A strategy S is assessed as a whole in one variant of a task plan (the other
factors as given, else off): the variant with S off against the same variant
with S on, each evaluated by the engine (:func:`evaluate_plan`, so the chosen
semantics applies).  With the money of the spec,

    NPV(S on) = T A (APR M - C_r - c_S - rework) - (I_0 + I_S)

where T is ``seconds_per_period``, A = sum_{t=0}^{N} (1 + i)^-t, c_S the
strategy's running cost per second and I_S its investment.  Neither c_S nor
I_S changes the chain, so NPV is linear in each: slope -1 in I_S and -T A in
c_S, and the break-evens follow in closed form
(:func:`~collabassess.economics.decision.breakeven_investment`,
:func:`~collabassess.economics.decision.breakeven_running_cost`).

An action what-if changes one action's base time or success in the spec (the
strategies' effects then apply on top, as they would to the edited spec) and
evaluates the variant again.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping

from pydantic import ValidationError

from collabassess.diagnostics import closest_name
from collabassess.economics.cashflow import EconomicInputs, discounted_payback
from collabassess.economics.decision import (
    breakeven_investment,
    breakeven_running_cost,
    npv_slope_per_running_cost,
    strategy_running_cost,
)
from collabassess.engine.evaluate import PlanEvaluation, evaluate_plan, selected_plans
from collabassess.engine.options import EvaluationOptions
from collabassess.exception import AnalysisError, SelectionError
from collabassess.results import ActionChange, MoneyFigures, StrategyWhatIf, VariantWhatIf
from collabassess.taskspec.models import Action, spec_mapping
from collabassess.taskspec.spec import Spec

__all__ = ["action_whatif", "changed_action_spec", "strategy_whatif", "variant_figures"]


def _levels(spec: Spec, task_plan: str, variant: Mapping[str, bool] | None) -> dict[str, bool]:
    """Every factor of the plan: as ``variant`` names it, else off (names checked)."""
    selected_plans(spec, [task_plan], variant)
    factors = spec.model.task_plans[task_plan].factors
    unknown = [f for f in variant or {} if f not in factors]
    if unknown:
        raise SelectionError(
            "variant",
            unknown[0],
            f"is not a factor of {task_plan!r} (factors: {', '.join(factors) or 'none'})",
        )
    return {f: bool((variant or {}).get(f, False)) for f in factors}


def _evaluated(
    spec: Spec, task_plan: str, levels: dict[str, bool], options: EvaluationOptions
) -> PlanEvaluation:
    return evaluate_plan(spec, task_plan, levels or None, options)


def _figures(plan: PlanEvaluation) -> MoneyFigures:
    def money(column: str) -> float | None:
        values = plan.economics.get(column)
        return None if values is None else float(values[0])

    return MoneyFigures(
        float(plan.apr[0]),
        money("net_present_value"),
        money("discounted_payback_periods"),
        money("cost_per_part"),
        money("cash_flow_per_second"),
        money("investment"),
    )


def variant_figures(
    spec: Spec,
    task_plan: str,
    variant: Mapping[str, bool] | None = None,
    options: EvaluationOptions | None = None,
) -> MoneyFigures:
    """APR and money of one variant (factors not named are off).

    :math:`NPV = T A F - I` with F the cash flow per second
    (:func:`~collabassess.economics.cashflow.cash_flow_per_second`), T the
    seconds per period and A the annuity factor.

    Parameters
    ----------
    spec : Spec
        A checked spec.
    task_plan : str
        The task plan.
    variant : mapping of str to bool or None
        The variant (factors not named: off).
    options : EvaluationOptions or None
        The semantics (default: the thesis's).

    Returns
    -------
    MoneyFigures
        APR, NPV, payback, cost per part, cash flow per second and investment
        (the money None without economics).

    Raises
    ------
    SelectionError
        An unknown task plan or factor.

    Examples
    --------
    The NPV is T A F - I, as the annuity factor gives it:

    >>> from collabassess.api import load
    >>> from collabassess.economics.cashflow import annuity_factor
    >>> spec = load("specs/kitting.yaml")
    >>> money = variant_figures(spec, "kitting", {"CAM2": True})
    >>> econ = spec.model.economics
    >>> T, A = econ.seconds_per_period, annuity_factor(econ.interest_rate, econ.periods)
    >>> round(money.npv, 2) == round(T * A * money.cash_flow_per_second - money.investment, 2)
    True
    """
    levels = _levels(spec, task_plan, variant)
    return _figures(_evaluated(spec, task_plan, levels, options or EvaluationOptions()))


def _uses(plan: PlanEvaluation, action: str) -> bool:
    group, _ = plan.group_of(0)
    return action in group.action_times


def changed_action_spec(
    spec: Spec, action: str, *, time: float | None = None, success: float | None = None
) -> tuple[Spec, ActionChange]:
    """The spec with one action's base ``time`` or ``success`` changed (exactly one).

    The new value is checked as the spec's own would be (bounds; r < 1 only on
    a detection action).

    Parameters
    ----------
    spec : Spec
        A checked spec.
    action : str
        The action that changes.
    time, success : float or None
        Its new base time (s) or success rate; exactly one is given.

    Returns
    -------
    spec : Spec
        A copy of the spec with the action changed.
    change : ActionChange
        The field changed, its value before and after.

    Raises
    ------
    SelectionError
        An action the spec does not have.
    AnalysisError
        Neither or both of time and success, or a value the spec could not hold.

    Examples
    --------
    >>> from collabassess.api import load
    >>> changed, change = changed_action_spec(load("specs/kitting.yaml"), "Inspect", time=3.0)
    >>> change.field, change.before, change.after, changed.model.actions["Inspect"].time
    ('time', 4.0, 3.0, 3.0)
    """
    actions = spec.model.actions
    if action not in actions:
        close = closest_name(action, actions)
        raise SelectionError(
            "action",
            action,
            "is not an action of this spec" + (f" (did you mean {close!r}?)" if close else ""),
        )
    if (time is None) == (success is None):
        raise AnalysisError("an action what-if changes either its time or its success")
    old = actions[action]
    key, value = ("time", time) if time is not None else ("success", success)
    assert value is not None
    if key == "success" and value < 1 and not old.detection:
        raise AnalysisError(
            f"{action!r} is not a detection action: its success stays 1 (only detection "
            "actions may fail)"
        )
    try:
        new = Action.model_validate({**spec_mapping(old), key: float(value)})
    except ValidationError as exc:
        reason = "; ".join(e["msg"] for e in exc.errors())
        raise AnalysisError(f"{action}: {key} {value:g} cannot be used: {reason}") from None
    model = spec.model.model_copy(update={"actions": {**actions, action: new}})
    change = ActionChange(action, key, float(getattr(old, key)), float(value))
    return Spec(model, spec.source, spec.warnings), change


def action_whatif(
    spec: Spec,
    task_plan: str,
    action: str,
    variant: Mapping[str, bool] | None = None,
    options: EvaluationOptions | None = None,
    *,
    time: float | None = None,
    success: float | None = None,
) -> VariantWhatIf:
    """APR and money of a variant before and after one action's time or success changes.

    Parameters
    ----------
    spec : Spec
        A checked spec.
    task_plan : str
        The task plan.
    action : str
        The action that changes (it must be part of the variant).
    variant : mapping of str to bool or None
        The variant (factors not named: off).
    options : EvaluationOptions or None
        The semantics.
    time, success : float or None
        The action's new base time (s) or success rate; exactly one.

    Returns
    -------
    VariantWhatIf
        The variant's figures ``before`` and ``after``, and the change.

    Raises
    ------
    SelectionError, AnalysisError
        Unknown names; an action the variant does not use; a value that cannot be used.

    Examples
    --------
    The after-figures are those of the edited spec evaluated afresh:

    >>> from collabassess.api import load
    >>> spec = load("specs/kitting.yaml")
    >>> w = action_whatif(spec, "kitting", "Inspect", time=3.0)
    >>> changed, _ = changed_action_spec(spec, "Inspect", time=3.0)
    >>> w.after.apr == variant_figures(changed, "kitting").apr, w.after.apr > w.before.apr
    (True, True)
    """
    options = options or EvaluationOptions()
    levels = _levels(spec, task_plan, variant)
    before = _evaluated(spec, task_plan, levels, options)
    changed, change = changed_action_spec(spec, action, time=time, success=success)
    if not _uses(before, action):
        raise AnalysisError(f"action {action!r} is not part of this variant of {task_plan!r}")
    after = _evaluated(changed, task_plan, levels, options)
    econ = spec.model.economics
    return VariantWhatIf(
        task_plan,
        levels,
        options.semantics,
        econ.currency if econ else "",
        change,
        _figures(before),
        _figures(after),
    )


def _strategy_levels(
    spec: Spec, task_plan: str, strategy: str, variant: Mapping[str, bool] | None
) -> dict[str, bool]:
    plan = spec.model.task_plans.get(task_plan)
    if plan is not None and strategy in plan.apply:
        raise SelectionError(
            "strategy", strategy, f"is always on in {task_plan!r} (apply): nothing to compare"
        )
    if plan is not None and strategy not in plan.factors:
        raise SelectionError(
            "strategy",
            strategy,
            f"is not a factor of {task_plan!r} (factors: {', '.join(plan.factors) or 'none'})",
        )
    if variant and strategy in variant:
        raise SelectionError(
            "variant", strategy, "is the strategy assessed: it is compared off and on"
        )
    return _levels(spec, task_plan, variant)


def strategy_whatif(
    spec: Spec,
    task_plan: str,
    strategy: str,
    variant: Mapping[str, bool] | None = None,
    options: EvaluationOptions | None = None,
    *,
    action: str | None = None,
    time: float | None = None,
    success: float | None = None,
) -> StrategyWhatIf:
    """Strategy ``strategy`` off and on in a variant: APR, NPV and the exact break-evens.

    NPV is linear in the strategy's investment (slope -1) and running cost
    (slope -T A), so the break-evens are
    :math:`I^* = I_S + (NPV_{on} - NPV_{off})` and
    :math:`c^* = c_S + (NPV_{on} - NPV_{off}) / (T A)`.  With ``action`` (and
    its new ``time`` or ``success``), both sides use the spec with that action
    changed.

    Parameters
    ----------
    spec : Spec
        A checked spec.
    task_plan : str
        The task plan.
    strategy : str
        The strategy compared off and on (a factor of the plan).
    variant : mapping of str to bool or None
        The other factors (not named: off); must not name ``strategy``.
    options : EvaluationOptions or None
        The semantics.
    action : str or None
        An action changed on both sides.
    time, success : float or None
        The action's new base time (s) or success rate.

    Returns
    -------
    StrategyWhatIf
        ``off`` and ``on`` figures, the break-even investment and running cost
        (None without economics), and the payback of the strategy's investment.

    Raises
    ------
    SelectionError, AnalysisError
        Unknown names; a strategy that is not a factor of the plan (or always on);
        an action what-if that cannot be made.

    Examples
    --------
    >>> from collabassess.api import load
    >>> w = strategy_whatif(load("specs/kitting.yaml"), "kitting", "CAM2")
    >>> gain = w.on.npv - w.off.npv
    >>> round(w.breakeven_investment, 2) == round(w.investment + gain, 2)
    True
    >>> slope = -w.npv_per_running_cost   # T A
    >>> round(w.breakeven_running_cost_per_second, 9) == round(
    ...     w.running_cost_per_second + gain / slope, 9)
    True
    """
    options = options or EvaluationOptions()
    levels = _strategy_levels(spec, task_plan, strategy, variant)
    change = None
    if action is not None:
        base = _evaluated(spec, task_plan, levels, options)
        with_it = _evaluated(spec, task_plan, {**levels, strategy: True}, options)
        if not (_uses(base, action) or _uses(with_it, action)):
            raise AnalysisError(f"action {action!r} is not part of this variant of {task_plan!r}")
        spec, change = changed_action_spec(spec, action, time=time, success=success)
    without = _evaluated(spec, task_plan, levels, options)
    off = _figures(without)
    on = _figures(_evaluated(spec, task_plan, {**levels, strategy: True}, options))
    result = StrategyWhatIf(
        task_plan,
        strategy,
        spec.model.strategies[strategy].name,
        levels,
        options.semantics,
        "",
        off,
        on,
        spec.model.strategies[strategy].investment,
        spec.model.strategies[strategy].cost_per_second,
        None,
        None,
        None,
        None,
        change,
    )
    return _with_breakevens(spec, result, without.economic_inputs)


def _with_breakevens(
    spec: Spec, result: StrategyWhatIf, inputs: EconomicInputs | None
) -> StrategyWhatIf:
    """The result with the money of the spec: running cost, break-evens, slope."""
    econ = spec.model.economics
    chosen = spec.model.strategies[result.strategy]
    off, on = result.off, result.on
    if econ is not None and inputs is not None and off.npv is not None and on.npv is not None:
        running = strategy_running_cost(chosen, econ.seconds_per_period)
        be_invest = breakeven_investment(on.npv, off.npv, chosen.investment)
        be_running = breakeven_running_cost(on.npv, off.npv, running, inputs)
        finite = math.isfinite(be_invest) and math.isfinite(be_running)
        extra = (on.cash_flow_per_second or 0.0) - (off.cash_flow_per_second or 0.0)
        payback = discounted_payback(extra, inputs, chosen.investment)
        return dataclasses.replace(
            result,
            currency=econ.currency,
            running_cost_per_second=running,
            breakeven_investment=be_invest if finite else None,
            breakeven_running_cost_per_second=be_running if finite else None,
            npv_per_running_cost=npv_slope_per_running_cost(inputs),
            seconds_per_period=econ.seconds_per_period,
            payback_periods=float(payback[0]),
        )
    return result
