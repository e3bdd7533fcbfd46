"""Evaluation of every task plan and strategy variant of a spec, columnar and vectorised.

Variants whose strategies change only information vectors share a structure:
the DAG is built and reduced once per distinct set of structural strategies,
and the information of all variants in that group is computed at once with
numpy (arrays of shape (variants, sub-plans)).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from collabassess.diagnostics import Diagnostic, SpecInvalid
from collabassess.economics.cashflow import (
    EconomicInputs,
    annuity_factor,
    capital_recovery_factor,
    cash_flow_per_second,
    discounted_payback,
    failure_flow_cost,
)
from collabassess.levels import parse_level
from collabassess.markov.chain import apr_closed_form, stationary_closed_form_batch
from collabassess.plan.pattern import derive_pattern, system_types
from collabassess.plan.reduce import Reduction, reduce_structure, segment_information
from collabassess.plan.structure import PlanStructure, StructureError
from collabassess.plan.variants import (
    ResolvedPlan,
    build_structure,
    change_effects,
    resolve_plan,
    structural_strategies,
    variant_matrix,
)
from collabassess.spec.load import Spec

if TYPE_CHECKING:
    from collabassess.results import VariantResult

Information = tuple[dict[str, NDArray[np.float64]], dict[str, NDArray[np.float64]]]


@dataclass
class StructureGroup:
    """Variants sharing one structure, with their chain parameters and APR."""

    structural: tuple[str, ...]
    rows: NDArray[np.intp]
    reduction: Reduction
    pattern: str
    systems: dict[str, str]
    tau: NDArray[np.float64]
    r: NDArray[np.float64]
    setup_time: NDArray[np.float64]
    troubleshooting_time: NDArray[np.float64]
    rework_per_second: NDArray[np.float64]
    rework_per_failure: NDArray[np.float64]
    apr: NDArray[np.float64]
    stationary: NDArray[np.float64] | None = None

    @property
    def subplan_count(self) -> int:
        return len(self.reduction.segments)

    def stationary_distribution(self) -> NDArray[np.float64]:
        if self.stationary is None:
            self.stationary = stationary_closed_form_batch(
                self.tau, self.r, self.setup_time, self.troubleshooting_time)
        return self.stationary


@dataclass
class PlanEvaluation:
    """Every variant of one task plan; arrays are indexed by variant row."""

    resolved: ResolvedPlan
    variants: NDArray[np.bool_]
    groups: list[StructureGroup]
    apr: NDArray[np.float64]
    economics: dict[str, NDArray[np.float64]] = field(default_factory=dict)
    economic_inputs: EconomicInputs | None = None
    _locator: tuple[NDArray[np.intp], NDArray[np.intp]] | None = field(
        default=None, repr=False, compare=False)

    @property
    def plan_id(self) -> str:
        return self.resolved.plan_id

    @property
    def factors(self) -> tuple[str, ...]:
        return self.resolved.factors

    def group_of(self, row: int) -> tuple[StructureGroup, int]:
        """The structure group holding variant ``row`` and the row's index inside it."""
        if self._locator is None:
            group_index = np.empty(len(self.variants), dtype=np.intp)
            position = np.empty(len(self.variants), dtype=np.intp)
            for g, group in enumerate(self.groups):
                group_index[group.rows] = g
                position[group.rows] = np.arange(len(group.rows))
            self._locator = (group_index, position)
        group_index, position = self._locator
        return self.groups[int(group_index[row])], int(position[row])

    def variant_dict(self, row: int) -> dict[str, bool]:
        return {f: bool(v) for f, v in zip(self.factors, self.variants[row], strict=True)}


def _plan_economics(spec: Spec, resolved: ResolvedPlan) -> EconomicInputs | None:
    econ = spec.model.economics
    if econ is None:
        return None
    # People whose robot actions are bonded to them work (and cost) during the task too.
    bonded = {spec.model.actions[a].bonded_to for a in resolved.base.actions()}
    ids = list(dict.fromkeys([*resolved.agent_ids, *sorted(b for b in bonded if b)]))
    agents = [spec.model.agents[a] for a in ids]
    return EconomicInputs(
        profit_per_product=econ.profit_per_product,
        system_cost_per_second=sum(a.cost_per_second for a in agents),
        investment=sum(a.investment for a in agents),
        interest_rate=econ.interest_rate,
        periods=econ.periods,
        seconds_per_period=econ.seconds_per_period,
        currency=econ.currency,
    )


@dataclass(frozen=True)
class VariantModel:
    """One variant of a task plan: its structure, reduction and nominal information."""

    resolved: ResolvedPlan
    structure: PlanStructure
    reduction: Reduction
    times: dict[str, float]
    successes: dict[str, float]


def variant_model(spec: Spec, task_plan: str, variant: Mapping[str, bool]) -> VariantModel:
    """Resolve, build and reduce one variant (factors not named are off).

    Raises
    ------
    SpecInvalid
        A located finding about the variant's structure.
    """
    model = spec.model
    try:
        resolved = resolve_plan(model, task_plan)
        enabled = resolved.applied + tuple(f for f in resolved.factors if variant.get(f))
        structure = build_structure(model, resolved, enabled)
        reduction = reduce_structure(structure, lambda a: model.actions[a].detection)
    except StructureError as exc:
        raise SpecInvalid([spec.diagnostic(exc.path, exc.code, exc.message, exc.hint)]) from None
    row = np.array([[bool(variant.get(f, False)) for f in resolved.factors]],
                   dtype=bool).reshape(1, -1)
    times, successes = variant_information(spec, resolved, structure.actions(), row)
    return VariantModel(resolved, structure, reduction,
                        {a: float(v[0]) for a, v in times.items()},
                        {a: float(v[0]) for a, v in successes.items()})


def parse_variant_filter(text: str) -> dict[str, bool]:
    """``SA=on,SB=off`` -> {"SA": True, "SB": False}; raise ValueError with the fix."""
    out: dict[str, bool] = {}
    for part in filter(None, (p.strip() for p in text.split(","))):
        name, sep, value = part.partition("=")
        level = parse_level(value) if sep else None
        if level is None:
            raise ValueError(f"cannot read {part!r}: write FACTOR=on or FACTOR=off")
        out[name.strip()] = level
    return out


def variant_information(spec: Spec, resolved: ResolvedPlan, actions: list[str],
                 variants: NDArray[np.bool_]) -> Information:
    """Times and success rates per action for a batch of variants (change effects applied)."""
    n = variants.shape[0]
    model = spec.model
    ids = [*actions, resolved.setup, resolved.troubleshooting]
    times = {a: np.full(n, model.actions[a].time) for a in ids}
    succ = {a: np.full(n, model.actions[a].success) for a in ids}
    factor_column = {f: i for i, f in enumerate(resolved.factors)}
    for name in resolved.strategy_order:
        mask = variants[:, factor_column[name]] if name in factor_column else np.ones(n, bool)
        if not mask.any():
            continue
        for index, effect in change_effects(model, name):
            target = effect.change
            if target not in times:
                continue
            t = times[target]
            if effect.time is not None:
                t = np.where(mask, effect.time, t)
            if effect.time_scale is not None:
                t = np.where(mask, t * effect.time_scale, t)
            if effect.time_delta is not None:
                t = np.where(mask, t + effect.time_delta, t)
            if np.any(t < 0):
                raise StructureError(("strategies", name, "effects", index, "time_delta"),
                                     "negative-time",
                                     f"this change makes the time of {target!r} negative "
                                     f"({float(t.min()):g} s)", "use a smaller time_delta")
            times[target] = t
            s = succ[target]
            if effect.success is not None:
                s = np.where(mask, effect.success, s)
            if effect.failure_scale is not None:
                s = np.where(mask, 1.0 - (1.0 - s) * effect.failure_scale, s)
                if np.any(s < 0):
                    raise StructureError(("strategies", name, "effects", index, "failure_scale"),
                                         "success-range",
                                         f"this failure_scale makes the failure probability of "
                                         f"{target!r} exceed 1", "use a smaller failure_scale")
            succ[target] = s
    return times, succ


def evaluate_plan(spec: Spec, plan_id: str,
                  variant_filter: Mapping[str, bool] | None = None) -> PlanEvaluation:
    """Evaluate every (or the selected) 2^k variant of a task plan.

    Raises
    ------
    SpecInvalid
        A located finding that only shows up on a variant (cycle, empty or
        zero-time sub-plan, a bad effect).
    """
    if not variant_filter and plan_id in spec.checked_evaluations:
        cached: PlanEvaluation = spec.checked_evaluations[plan_id]
        return cached
    model = spec.model
    try:
        resolved = resolve_plan(model, plan_id)
        variants = variant_matrix(len(resolved.factors))
        if variant_filter:
            keep = np.ones(len(variants), dtype=bool)
            for name, level in variant_filter.items():
                if name in resolved.factors:
                    keep &= variants[:, resolved.factors.index(name)] == level
            variants = variants[keep]
        structural = structural_strategies(model, resolved.strategy_order)
        applied_structural = tuple(s for s in structural if s in resolved.applied)
        factor_structural = [resolved.factors.index(s) for s in structural
                             if s in resolved.factors]
        keys = variants[:, factor_structural] if factor_structural else np.zeros(
            (len(variants), 0), dtype=bool)
        unique, inverse = np.unique(keys, axis=0, return_inverse=True) if len(keys) else (
            keys, np.zeros(0, dtype=np.intp))
        inverse = np.asarray(inverse).reshape(-1)
        groups: list[StructureGroup] = []
        apr = np.zeros(len(variants))
        econ_inputs = _plan_economics(spec, resolved)
        for g, key in enumerate(unique):
            rows = np.flatnonzero(inverse == g)
            enabled = applied_structural + tuple(
                resolved.factors[c] for c, on in zip(factor_structural, key, strict=True) if on)
            group = _evaluate_group(spec, resolved, enabled, variants[rows], rows)
            apr[rows] = group.apr
            groups.append(group)
    except StructureError as exc:
        raise SpecInvalid([spec.diagnostic(exc.path, exc.code, exc.message, exc.hint)]) from None
    evaluation = PlanEvaluation(resolved, variants, groups, apr, economic_inputs=econ_inputs)
    if econ_inputs is not None:
        evaluation.economics = _economics(evaluation, econ_inputs)
    return evaluation


def _evaluate_group(spec: Spec, resolved: ResolvedPlan, enabled: tuple[str, ...],
                    variants: NDArray[np.bool_], rows: NDArray[np.intp]) -> StructureGroup:
    model = spec.model
    structure = build_structure(model, resolved, enabled)
    for lane, sequence in structure.lanes:
        last = sequence[-1]
        if model.actions[last].detection:
            path = (("task_plans", resolved.plan_id, "sequence")
                    if resolved.plan.sequence is not None else
                    ("task_plans", resolved.plan_id, "lanes", lane))
            by = f" (after strategies {', '.join(enabled)})" if enabled else ""
            raise StructureError((*path, len(sequence) - 1) if not enabled else path,
                                 "detection-last",
                                 f"lane {lane!r} ends with the detection action {last!r}{by}",
                                 "a plan's last action must not be a detection action: its "
                                 "outcome could not change what happens next")
    try:
        reduction = reduce_structure(structure, lambda a: model.actions[a].detection)
    except StructureError as exc:
        raise StructureError(("task_plans", resolved.plan_id, *exc.path), exc.code,
                             exc.message, exc.hint) from None
    times, succ = variant_information(spec, resolved, structure.actions(), variants)
    tau, r = segment_information(reduction, times, succ)
    zero = np.argwhere(tau <= 0)
    if zero.size:
        row, j = zero[0]
        which = ", ".join(reduction.segments[j].actions)
        raise StructureError(("task_plans", resolved.plan_id), "subplan-zero-time",
                             f"sub-plan SP{j + 1} ({which}) takes 0 s"
                             + _variant_words(resolved, variants[row]),
                             "its CTMC state would leave at an infinite rate: give one of its "
                             "actions a time > 0")
    setup = times[resolved.setup]
    trouble = times[resolved.troubleshooting]
    for label, values, action in (("setup", setup, resolved.setup),
                                  ("troubleshooting", trouble, resolved.troubleshooting)):
        if np.any(values <= 0):
            raise StructureError(("actions", action, "time"), "time-zero",
                                 f"a strategy sets the {label} time to 0 s", "keep it > 0")
    rework_s = np.array([[sum(model.actions[a].rework_cost_per_second for a in seg.actions
                              if model.actions[a].detection) for seg in reduction.segments]])
    rework_f = np.array([[sum(model.actions[a].rework_cost_per_failure for a in seg.actions
                              if model.actions[a].detection) for seg in reduction.segments]])
    return StructureGroup(
        structural=enabled, rows=rows, reduction=reduction,
        pattern=derive_pattern(model, resolved, structure),
        systems=system_types(model, resolved, structure),
        tau=tau, r=r, setup_time=setup, troubleshooting_time=trouble,
        rework_per_second=np.broadcast_to(rework_s, tau.shape),
        rework_per_failure=np.broadcast_to(rework_f, tau.shape),
        apr=apr_closed_form(tau, r, setup, trouble),
    )


def _variant_words(resolved: ResolvedPlan, row: NDArray[np.bool_]) -> str:
    if not resolved.factors:
        return ""
    parts = [f"{f}={'on' if v else 'off'}" for f, v in zip(resolved.factors, row, strict=True)]
    return " in variant " + ",".join(parts)


def _economics(evaluation: PlanEvaluation, inputs: EconomicInputs) -> dict[str, NDArray]:
    n = len(evaluation.apr)
    flow = np.zeros(n)
    for group in evaluation.groups:
        failure_cost = failure_flow_cost(group.stationary_distribution(), group.tau, group.r,
                                         group.rework_per_failure)
        flow[group.rows] = cash_flow_per_second(group.apr, group.r, group.rework_per_second,
                                                failure_cost, inputs)
    factor = annuity_factor(inputs.interest_rate, inputs.periods)
    pv = flow * inputs.seconds_per_period * factor
    return {
        "cash_flow_per_second": flow,
        "cash_flow_per_period": flow * inputs.seconds_per_period,
        "present_value": pv,
        "net_present_value": pv - inputs.investment,
        "discounted_payback_periods": discounted_payback(flow, inputs),
        "capital_recovery_factor": np.full(n, capital_recovery_factor(
            inputs.interest_rate, inputs.periods)),
    }


@dataclass
class Evaluation:
    """The evaluation of a spec: one :class:`PlanEvaluation` per task plan."""

    spec: Spec
    plans: list[PlanEvaluation]

    def results(self) -> list[VariantResult]:
        """Every variant of every plan as a typed result (chain, pi, APR, economics)."""
        from collabassess.results import variant_results

        return [v for plan in self.plans for v in variant_results(plan)]

    def to_dict(self) -> dict[str, Any]:
        """The JSON document of ``evaluate --format json``."""
        from collabassess.results import evaluation_to_dict

        return evaluation_to_dict(self)


def evaluate_spec(spec: Spec, task_plans: list[str] | None = None,
                  variant_filter: Mapping[str, bool] | None = None) -> Evaluation:
    """Evaluate the spec's task plans (all, or those named)."""
    names = task_plans if task_plans else list(spec.model.task_plans)
    unknown = [n for n in names if n not in spec.model.task_plans]
    if unknown:
        raise SpecInvalid([Diagnostic(spec.file, 0, 0, (), "unknown-task-plan",
                                      f"no task plan {unknown[0]!r} in this spec",
                                      f"task plans: {', '.join(spec.model.task_plans)}")])
    if variant_filter:
        known = {f for n in names for f in spec.model.task_plans[n].factors}
        bad = [f for f in variant_filter if f not in known]
        if bad:
            raise SpecInvalid([Diagnostic(spec.file, 0, 0, (), "unknown-factor",
                                          f"{bad[0]!r} is not a factor of the selected plans",
                                          f"factors: {', '.join(sorted(known)) or 'none'}")])
    return Evaluation(spec, [evaluate_plan(spec, n, variant_filter) for n in names])
