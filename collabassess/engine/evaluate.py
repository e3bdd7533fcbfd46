"""Evaluation of every task plan and strategy variant of a spec, columnar and vectorised.

Variants whose strategies change only information vectors share a structure:
the DAG is built and reduced once per distinct set of structural strategies,
and the information of all variants in that group is computed at once with
numpy (arrays of shape (variants, sub-plans)).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from collabassess.economics.cashflow import (
    EconomicInputs,
    capital_recovery_factor,
    cash_flow_per_second,
    discounted_payback,
    failure_flow_cost,
    present_value,
)
from collabassess.economics.decision import cost_per_part, strategy_money
from collabassess.engine.options import EvaluationOptions
from collabassess.engine.rework import subplan_rework
from collabassess.exception import SelectionError, SpecInvalid, StructureError
from collabassess.levels import variant_words
from collabassess.markov.chain import apr_closed_form, stationary_closed_form_batch
from collabassess.plan.checks import checked_structure
from collabassess.plan.information import variant_information
from collabassess.plan.pattern import derive_pattern, system_types
from collabassess.plan.reduce import Reduction, segment_information
from collabassess.plan.variants import (
    ResolvedPlan,
    VariantSelection,
    resolve_plan,
    select_variants,
    structural_strategies,
)
from collabassess.results import PlanSummary
from collabassess.taskspec.models import SpecModel
from collabassess.taskspec.spec import Spec

if TYPE_CHECKING:
    # The concurrent engine and the simulator load only when a plan needs them.
    from collabassess.engine.methods import ConcurrentAnswer
    from collabassess.markov.montecarlo import MonteCarloResult, TimedNetwork
    from collabassess.results import InputChances

__all__ = [
    "AnswerCache",
    "Evaluation",
    "EvaluationOptions",
    "PlanEvaluation",
    "PlanShape",
    "ShapeCache",
    "StructureGroup",
    "evaluate_plan",
    "evaluate_spec",
    "plan_economic_inputs",
    "plan_levels",
    "selected_plans",
    "variant_network",
]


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
    action_times: dict[str, NDArray[np.float64]] = field(default_factory=dict, repr=False)
    action_success: dict[str, NDArray[np.float64]] = field(default_factory=dict, repr=False)
    stationary: NDArray[np.float64] | None = None

    @property
    def subplan_count(self) -> int:
        """m, the number of equivalent sub-plans."""
        return len(self.reduction.segments)

    def stationary_distribution(self) -> NDArray[np.float64]:
        """Pi of every variant in the group, shape (variants, m + 2), by the closed form."""
        if self.stationary is None:
            self.stationary = stationary_closed_form_batch(
                self.tau, self.r, self.setup_time, self.troubleshooting_time
            )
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
    options: EvaluationOptions = field(default_factory=EvaluationOptions)
    #: Per variant row, with the concurrent semantics: its answer and how it was found.
    concurrent: list[ConcurrentAnswer] | None = None
    #: Per variant row, with ``options.monte_carlo``: the simulated APR.
    monte_carlo: list[MonteCarloResult] | None = None
    #: Per variant row, its index in the plan's variant order (all 2^k variants).
    rows: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    _locator: tuple[NDArray[np.intp], NDArray[np.intp]] | None = field(
        default=None, repr=False, compare=False
    )

    @property
    def plan_id(self) -> str:
        """The task plan's id."""
        return self.resolved.plan_id

    @property
    def factors(self) -> tuple[str, ...]:
        """The plan's factors, in column order of ``variants``."""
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
        """Variant ``row`` as factor -> on."""
        return {f: bool(v) for f, v in zip(self.factors, self.variants[row], strict=True)}


def plan_economic_inputs(spec: Spec, resolved: ResolvedPlan) -> EconomicInputs | None:
    """Money of a task plan: its agents' costs and investment, and the spec's economics."""
    econ = spec.model.economics
    if econ is None:
        return None
    # People whose robot actions are bonded to them work (and cost) during the task too.
    bonded = {spec.model.actions[a].bonded_to for a in resolved.base.actions()}
    ids = list(dict.fromkeys([*resolved.agent_ids, *sorted(b for b in bonded if b)]))
    agents = [spec.model.agents[a] for a in ids]
    return EconomicInputs(
        profit_per_product=econ.profit_per_product,
        system_cost_per_second=sum(a.running_cost_per_second for a in agents),
        investment=sum(a.investment for a in agents),
        interest_rate=econ.interest_rate,
        periods=econ.periods,
        seconds_per_period=econ.seconds_per_period,
        currency=econ.currency,
    )


@dataclass(frozen=True)
class PlanShape:
    """What one set of structural strategies makes of a plan: built, reduced, described."""

    reduction: Reduction
    pattern: str
    systems: dict[str, str]
    actions: tuple[str, ...]


#: Plan shapes by (plan id, enabled structural strategies): a sweep evaluated in
#: chunks builds and reduces each structure once, not once per chunk.
ShapeCache = dict[tuple[str, tuple[str, ...]], PlanShape]


def evaluate_plan(
    spec: Spec,
    plan_id: str,
    variant_filter: Mapping[str, bool] | None = None,
    options: EvaluationOptions | None = None,
    *,
    rows: NDArray[np.int64] | None = None,
    shapes: ShapeCache | None = None,
    answers: AnswerCache | None = None,
) -> PlanEvaluation:
    """Evaluate every (or the selected) 2^k variant of a task plan.

    ``rows`` evaluates only those variants (indices in the plan's variant
    order, see :class:`~collabassess.plan.variants.VariantSelection`); a sweep
    passes one chunk at a time, with a ``shapes`` cache shared by its chunks
    and an ``answers`` cache of concurrent answers (so that the variants it
    shows in full are not answered a second time).

    Under the thesis semantics (the default) the APR comes from the closed
    form for all variants at once; under the concurrent one, each variant is
    answered by ``options.method`` (see :mod:`collabassess.engine.methods`).

    Raises
    ------
    SpecInvalid
        A located finding that only shows up on a variant (cycle, empty or
        zero-time sub-plan, a bad effect).
    """
    try:
        resolved = resolve_plan(spec.model, plan_id)
        if rows is None:
            selection = select_variants(resolved.factors, dict(variant_filter or {}))
            rows = selection.rows(0, selection.count)
        variants = _levels_of(resolved, rows)
        groups = _groups(spec, resolved, variants, shapes if shapes is not None else {})
    except StructureError as exc:
        raise SpecInvalid([spec.diagnostic(exc.path, exc.code, exc.message, exc.hint)]) from None
    apr = np.zeros(len(variants))
    for group in groups:
        apr[group.rows] = group.apr
    options = options or EvaluationOptions()
    econ_inputs = plan_economic_inputs(spec, resolved)
    evaluation = PlanEvaluation(
        resolved, variants, groups, apr, economic_inputs=econ_inputs, options=options, rows=rows
    )
    if options.semantics == "concurrent" or options.monte_carlo:
        _per_variant(spec, evaluation, answers)
    if econ_inputs is not None:
        evaluation.economics = _economics(spec, evaluation, econ_inputs)
    return evaluation


def _levels_of(resolved: ResolvedPlan, rows: NDArray[np.int64]) -> NDArray[np.bool_]:
    """The factor levels of a plan's variant ``rows``."""
    return VariantSelection(len(resolved.factors)).matrix(rows)


def _groups(
    spec: Spec, resolved: ResolvedPlan, variants: NDArray[np.bool_], shapes: ShapeCache
) -> list[StructureGroup]:
    """The variants split by structure, each group evaluated at once."""
    structural = structural_strategies(spec.model, resolved.strategy_order)
    applied_structural = tuple(s for s in structural if s in resolved.applied)
    factor_structural = [resolved.factors.index(s) for s in structural if s in resolved.factors]
    keys = variants[:, factor_structural]
    unique, inverse = (
        np.unique(keys, axis=0, return_inverse=True)
        if len(keys)
        else (keys, np.zeros(0, dtype=np.intp))
    )
    inverse = np.asarray(inverse).reshape(-1)
    groups = []
    for g, key in enumerate(unique):
        rows = np.flatnonzero(inverse == g) if len(unique) > 1 else np.arange(len(variants))
        enabled = applied_structural + tuple(
            resolved.factors[c] for c, on in zip(factor_structural, key, strict=True) if on
        )
        cache_key = (resolved.plan_id, enabled)
        if cache_key not in shapes:
            shapes[cache_key] = _shape(spec, resolved, enabled)
        groups.append(_evaluate_group(spec, resolved, shapes[cache_key], enabled, variants, rows))
    return groups


def variant_network(
    plan: PlanEvaluation, group: StructureGroup, k: int, model: SpecModel
) -> TimedNetwork:
    """The timed action network of variant ``k`` of a structure group (concurrent semantics)."""
    from collabassess.engine.concurrent import timed_network

    times = {a: float(v[k]) for a, v in group.action_times.items()}
    successes = {a: float(v[k]) for a, v in group.action_success.items()}
    return timed_network(
        model,
        group.reduction,
        times,
        successes,
        plan.resolved.setup,
        plan.resolved.troubleshooting,
        plan.options.cv,
    )


#: Answers already found, by (task plan, variant row): a sweep answers each variant once.
AnswerCache = dict[tuple[str, int], "ConcurrentAnswer"]


def _per_variant(spec: Spec, plan: PlanEvaluation, answers: AnswerCache | None) -> None:
    """Answer each variant under the concurrent semantics and/or simulate it beside."""
    from collabassess.engine.concurrent import monte_carlo_variant
    from collabassess.engine.methods import answer_variant

    rows = len(plan.variants)
    concurrent: list[ConcurrentAnswer | None] = [None] * rows
    simulated: list[MonteCarloResult | None] = [None] * rows
    for group in plan.groups:
        for k, row in enumerate(group.rows):
            net = variant_network(plan, group, k, spec.model)
            if plan.options.semantics == "concurrent":
                key = (plan.plan_id, int(plan.rows[row]))
                answer = answers.get(key) if answers is not None else None
                if answer is None:
                    answer = answer_variant(net, plan.options, where=_where(plan, int(row)))
                if answers is not None and answer.solver != "product-chain":
                    # Small chains are solved again in milliseconds; keeping their
                    # states and pi for every variant of a sweep would cost memory.
                    answers[key] = answer
                concurrent[row] = answer
                plan.apr[row] = answer.apr
            if plan.options.monte_carlo:
                simulated[row] = monte_carlo_variant(
                    net, plan.options, plan.plan_id, plan.variant_dict(int(row))
                )
    if plan.options.semantics == "concurrent":
        plan.concurrent = [c for c in concurrent if c is not None]
    if plan.options.monte_carlo:
        plan.monte_carlo = [m for m in simulated if m is not None]


def _where(plan: PlanEvaluation, row: int) -> str:
    """The variant in words, for a refusal: task plan 'P', variant SA on, SB off."""
    words = variant_words(plan.variant_dict(row)) if plan.factors else ""
    return f"task plan {plan.plan_id!r}" + (f", variant {words}" if words else "")


def _shape(spec: Spec, resolved: ResolvedPlan, enabled: tuple[str, ...]) -> PlanShape:
    model = spec.model
    structure, reduction = checked_structure(spec, resolved, enabled)
    return PlanShape(
        reduction=reduction,
        pattern=derive_pattern(model, resolved, structure),
        systems=system_types(model, resolved, structure),
        actions=tuple(structure.actions()),
    )


def _evaluate_group(
    spec: Spec,
    resolved: ResolvedPlan,
    shape: PlanShape,
    enabled: tuple[str, ...],
    all_variants: NDArray[np.bool_],
    rows: NDArray[np.intp],
) -> StructureGroup:
    variants = all_variants[rows] if len(rows) != len(all_variants) else all_variants
    reduction = shape.reduction
    times, succ = variant_information(spec.model, resolved, list(shape.actions), variants)
    tau, r = segment_information(reduction, times, succ)
    zero = np.argwhere(tau <= 0)
    if zero.size:
        row, j = zero[0]
        which = ", ".join(reduction.segments[j].actions)
        raise StructureError(
            ("task_plans", resolved.plan_id),
            "subplan-zero-time",
            f"sub-plan SP{j + 1} ({which}) takes 0 s" + _variant_words(resolved, variants[row]),
            "its CTMC state would leave at an infinite rate: give one of its actions a time > 0",
        )
    setup = times[resolved.setup]
    trouble = times[resolved.troubleshooting]
    for label, values, action in (
        ("setup", setup, resolved.setup),
        ("troubleshooting", trouble, resolved.troubleshooting),
    ):
        if np.any(values <= 0):
            raise StructureError(
                ("actions", action, "time"),
                "time-zero",
                f"a strategy sets the {label} time to 0 s",
                "keep it > 0",
            )
    return StructureGroup(
        structural=enabled,
        rows=rows,
        reduction=reduction,
        pattern=shape.pattern,
        systems=shape.systems,
        tau=tau,
        r=r,
        setup_time=setup,
        troubleshooting_time=trouble,
        rework_per_second=subplan_rework(
            spec.model, reduction, succ, "rework_cost_per_second", len(variants)
        ),
        rework_per_failure=subplan_rework(
            spec.model, reduction, succ, "rework_cost_per_failure", len(variants)
        ),
        apr=apr_closed_form(tau, r, setup, trouble),
        action_times=times,
        action_success=succ,
    )


def _variant_words(resolved: ResolvedPlan, row: NDArray[np.bool_]) -> str:
    if not resolved.factors:
        return ""
    return " in variant " + variant_words(dict(zip(resolved.factors, map(bool, row), strict=True)))


def _flows(
    spec: Spec, evaluation: PlanEvaluation, inputs: EconomicInputs
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Per variant: the cash flow F before strategy costs, and the expected rework per s."""
    n = len(evaluation.apr)
    flow, rework = np.zeros(n), np.zeros(n)
    # With no income and no system cost, F is minus the rework cost per second.
    no_income = dataclasses.replace(inputs, profit_per_product=0.0, system_cost_per_second=0.0)
    if evaluation.concurrent is not None:
        from collabassess.engine.concurrent import concurrent_economics

        flow = np.array(
            [concurrent_economics(spec.model, answer, inputs) for answer in evaluation.concurrent]
        )
        rework = -np.array(
            [concurrent_economics(spec.model, c, no_income) for c in evaluation.concurrent]
        )
    for group in evaluation.groups if evaluation.concurrent is None else ():
        failure_cost = failure_flow_cost(
            group.stationary_distribution(), group.tau, group.r, group.rework_per_failure
        )
        flow[group.rows] = cash_flow_per_second(
            group.apr, group.r, group.rework_per_second, failure_cost, inputs
        )
        rework[group.rows] = -cash_flow_per_second(
            group.apr, group.r, group.rework_per_second, failure_cost, no_income
        )
    return flow, rework


def _economics(
    spec: Spec, evaluation: PlanEvaluation, inputs: EconomicInputs
) -> dict[str, NDArray[np.float64]]:
    n = len(evaluation.apr)
    flow, rework = _flows(spec, evaluation, inputs)
    # Strategies that are on add their running cost to C_r and their investment to I.
    money = strategy_money(
        spec.model.strategies,
        evaluation.factors,
        evaluation.resolved.applied,
        evaluation.variants,
        inputs.seconds_per_period,
    )
    flow = flow - money.cost_per_second
    investment = inputs.investment + money.investment
    pv = present_value(flow, inputs)
    running = inputs.system_cost_per_second + money.cost_per_second + rework
    return {
        "cash_flow_per_second": flow,
        "cash_flow_per_period": flow * inputs.seconds_per_period,
        "present_value": pv,
        "net_present_value": pv - investment,
        "discounted_payback_periods": discounted_payback(flow, inputs, investment),
        "capital_recovery_factor": np.full(
            n, capital_recovery_factor(inputs.interest_rate, inputs.periods)
        ),
        "strategy_cost_per_second": money.cost_per_second,
        "strategy_investment": money.investment,
        "investment": investment,
        "cost_per_part": cost_per_part(running, evaluation.apr, investment, inputs),
    }


@dataclass
class Evaluation:
    """The evaluation of a spec: one :class:`PlanEvaluation` per task plan.

    From a sweep (:func:`collabassess.engine.sweep.sweep_spec`) each plan
    holds only the variants shown (its ``top`` best); ``summaries`` says what
    was seen of all of them.
    """

    spec: Spec
    plans: list[PlanEvaluation]
    options: EvaluationOptions = field(default_factory=EvaluationOptions)
    summaries: dict[str, PlanSummary] = field(default_factory=dict)
    #: The ranking lists this many variants (None: all of them).
    top: int | None = None
    #: What ranking and dominance order by (:data:`collabassess.engine.ranking.RANK_BY`).
    rank_by: str = "apr"
    #: Over joint draws of the ranged inputs (``evaluate --input-draws``), how sure each
    #: variant's place is; None for a nominal answer alone.
    input_chances: InputChances | None = None


def selected_plans(
    spec: Spec, task_plans: list[str] | None, variant_filter: Mapping[str, bool] | None
) -> list[str]:
    """The task plans to evaluate (all when none are named), after checking the names.

    Raises
    ------
    SelectionError
        ``task_plans`` names a plan the spec does not have, or ``variant_filter`` a
        factor that none of the selected plans has.
    """
    names = task_plans if task_plans else list(spec.model.task_plans)
    for name in names:
        if name not in spec.model.task_plans:
            raise SelectionError(
                "task_plan",
                name,
                "is not a task plan of this spec; it has " + ", ".join(spec.model.task_plans),
            )
    if variant_filter:
        known = {f for n in names for f in spec.model.task_plans[n].factors}
        for factor in variant_filter:
            if factor not in known:
                raise SelectionError(
                    "variant",
                    factor,
                    "is not a factor of the selected task plans; factors: "
                    + (", ".join(sorted(known)) or "none"),
                )
    return names


def plan_levels(
    spec: Spec, plan_id: str, variant_filter: Mapping[str, bool] | None, unnamed_off: bool
) -> dict[str, bool]:
    """The factor levels that select a plan's variants (every factor's with ``unnamed_off``)."""
    chosen = dict(variant_filter or {})
    if unnamed_off:
        chosen = {f: chosen.get(f, False) for f in spec.model.task_plans[plan_id].factors}
    return chosen


def evaluate_spec(
    spec: Spec,
    task_plans: list[str] | None = None,
    variant_filter: Mapping[str, bool] | None = None,
    options: EvaluationOptions | None = None,
    *,
    unnamed_off: bool = False,
) -> Evaluation:
    """Evaluate the spec's task plans (all, or those named), every variant in memory.

    ``variant_filter`` keeps the variants with the named factor levels; with
    ``unnamed_off`` the factors it does not name are off too (one variant per
    plan).  For large sweeps use :func:`collabassess.engine.sweep.sweep_spec`,
    which keeps memory bounded.

    ``options`` chooses the semantics (thesis by default), the cv override,
    the state limit and a Monte Carlo estimate (:class:`EvaluationOptions`).

    Raises
    ------
    SelectionError
        ``task_plans`` names a plan the spec does not have, or ``variant_filter`` a
        factor that none of the selected plans has.
    SpecInvalid
        A located finding that only shows up on a variant (for a spec that was
        not checked first).
    """
    names = selected_plans(spec, task_plans, variant_filter)
    options = options or EvaluationOptions()
    plans = [
        evaluate_plan(
            spec, name, plan_levels(spec, name, variant_filter, unnamed_off) or None, options
        )
        for name in names
    ]
    return Evaluation(spec, plans, options)
