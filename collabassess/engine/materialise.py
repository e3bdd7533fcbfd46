"""Per-variant results, ranking and dominance, made from the columnar evaluation."""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass, field, replace

import numpy as np

from collabassess.economics.cashflow import irr
from collabassess.engine.evaluate import Evaluation, PlanEvaluation, StructureGroup
from collabassess.engine.ranking import check_rank_by, rank_scores
from collabassess.levels import variant_label
from collabassess.markov.chain import (
    EXPLICIT_SOLVE_MAX_STATES,
    ChainParameters,
    generator,
    state_meanings,
    stationary_explicit,
)
from collabassess.results import (
    BestVariant,
    Dominance,
    MonteCarloSummary,
    RankedVariant,
    SubPlanResult,
    VariantResult,
)
from collabassess.units import SECONDS_PER_HOUR

__all__ = ["dominance", "evaluation_results", "ranking", "variant_results"]


def variant_results(plan: PlanEvaluation, *, explicit: bool = True) -> Iterator[VariantResult]:
    """Materialise per-variant results, in variant order.

    With ``explicit`` the generator Q of the thesis chain is built and pi
    solved from it (GTH) for chains of up to EXPLICIT_SOLVE_MAX_STATES states;
    the closed form is used beyond that, and always for the APR itself.
    """
    for row in range(len(plan.variants)):
        yield _variant_result(plan, row, explicit)


@dataclass(frozen=True)
class _ChainView:
    """The chain part of a result: thesis chain of sub-plans, or the concurrent chain."""

    states: list[str]
    state_meanings: list[str]
    stationary: list[float]
    stationary_method: str
    state_count: int
    semantics: str = "thesis"
    generator: list[list[float]] | None = None
    phase_notes: list[str] = field(default_factory=list)
    failure_flows: dict[str, float] | None = None
    method: str = "exact"
    apr_ci: tuple[float, float] | None = None


def _thesis_view(group: StructureGroup, k: int, explicit: bool) -> _ChainView:
    ids = [f"SP{j + 1}" for j in range(group.subplan_count)]
    tau, r = group.tau[k], group.r[k]
    params = ChainParameters.of(
        tau, r, float(group.setup_time[k]), float(group.troubleshooting_time[k])
    )
    if explicit and len(tau) + 2 <= EXPLICIT_SOLVE_MAX_STATES:
        q = generator(params)
        pi = stationary_explicit(q)
        return _ChainView(
            params.states,
            state_meanings(ids),
            [float(p) for p in pi],
            "explicit (GTH on Q)",
            len(tau) + 2,
            generator=q.tolist(),
        )
    pi = group.stationary_distribution()[k]
    return _ChainView(
        params.states,
        state_meanings(ids),
        [float(p) for p in pi],
        "closed form (renewal-reward)",
        len(tau) + 2,
    )


def _concurrent_view(plan: PlanEvaluation, row: int) -> _ChainView:
    assert plan.concurrent is not None
    answer = plan.concurrent[row]
    listed = answer.states is not None and answer.stationary is not None
    states = list(answer.states or []) if listed else []
    pi = [float(p) for p in answer.stationary] if answer.stationary is not None else []
    flows = dict(zip(answer.detection_actions, map(float, answer.failure_flows), strict=True))
    return _ChainView(
        states,
        list(states),
        pi,
        answer.detail,
        answer.state_count or 0,
        "concurrent",
        None,
        list(answer.phase_notes),
        flows,
        answer.method,
        answer.apr_ci,
    )


def _monte_carlo(plan: PlanEvaluation, row: int) -> MonteCarloSummary | None:
    if plan.monte_carlo is None:
        return None
    m = plan.monte_carlo[row]
    return MonteCarloSummary(m.distribution, m.episodes, m.apr, m.ci_low, m.ci_high, m.seed)


def _economics(plan: PlanEvaluation, row: int) -> dict[str, float] | None:
    if not plan.economics:
        return None
    inputs = plan.economic_inputs
    assert inputs is not None
    economics = {key: float(values[row]) for key, values in plan.economics.items()}
    with_strategies = replace(inputs, investment=economics["investment"])
    economics["internal_rate_of_return"] = irr(economics["cash_flow_per_second"], with_strategies)
    economics["system_cost_per_second"] = inputs.system_cost_per_second
    return economics


def _variant_result(plan: PlanEvaluation, row: int, explicit: bool) -> VariantResult:
    group, k = plan.group_of(row)
    ids = [f"SP{j + 1}" for j in range(group.subplan_count)]
    tau, r = group.tau[k], group.r[k]
    subplans = [
        SubPlanResult(
            ids[j],
            list(seg.actions),
            float(tau[j]),
            float(r[j]),
            float(group.rework_per_second[k, j]),
            float(group.rework_per_failure[k, j]),
        )
        for j, seg in enumerate(group.reduction.segments)
    ]
    variant = plan.variant_dict(row)
    apr = float(plan.apr[row])
    setup, trouble = float(group.setup_time[k]), float(group.troubleshooting_time[k])
    chain = (
        _concurrent_view(plan, row)
        if plan.concurrent is not None
        else _thesis_view(group, k, explicit)
    )
    return VariantResult(
        task_plan=plan.plan_id,
        variant=variant,
        applied=list(plan.resolved.applied),
        pattern=group.pattern,
        systems=dict(group.systems),
        subplans=subplans,
        setup_time=setup,
        troubleshooting_time=trouble,
        states=chain.states,
        state_meanings=chain.state_meanings,
        stationary=chain.stationary,
        stationary_method=chain.stationary_method,
        apr=apr,
        apr_per_hour=apr * SECONDS_PER_HOUR,
        success=math.prod(s.success for s in subplans),
        total_time=sum(s.time for s in subplans) + setup + trouble,
        label=variant_label(plan.plan_id, variant),
        economics=_economics(plan, row),
        generator=chain.generator,
        semantics=chain.semantics,
        state_count=chain.state_count,
        phase_notes=chain.phase_notes,
        failure_flows=chain.failure_flows,
        monte_carlo=_monte_carlo(plan, row),
        method=chain.method,
        method_detail=(
            chain.stationary_method
            if chain.semantics == "concurrent"
            else f"exact: the closed form of the thesis chain of {chain.state_count} states "
            f"(pi: {chain.stationary_method})"
        ),
        apr_ci=chain.apr_ci,
    )


def evaluation_results(evaluation: Evaluation, *, explicit: bool = True) -> Iterator[VariantResult]:
    """Every variant of every plan, plan by plan."""
    for plan in evaluation.plans:
        yield from variant_results(plan, explicit=explicit)


def _money_of(plan: PlanEvaluation, row: int, column: str) -> float | None:
    values = plan.economics.get(column)
    return None if values is None else float(values[row])


def ranking(evaluation: Evaluation, rank_by: str | None = None) -> list[RankedVariant]:
    """The variants of all plans, best first by ``rank_by`` (ties keep spec order).

    ``rank_by`` defaults to ``evaluation.rank_by`` (APR unless told otherwise):
    APR or NPV high to low, cost per part or discounted payback low to high,
    the ones without a value (never pays back; APR = 0) last.  From a sweep,
    the ``evaluation.top`` best over all plans: every plan holds its own best
    ``top`` by the same key, so these ranks are exact.

    Raises
    ------
    SelectionError
        An unknown key, or a money key for a spec without economics.
    """
    by = rank_by or evaluation.rank_by
    check_rank_by(evaluation.spec, by)
    keyed = [
        (-float(score), p, i)
        for p, plan in enumerate(evaluation.plans)
        for i, score in enumerate(rank_scores(plan, by))
    ]
    keyed.sort()
    if evaluation.top is not None:
        keyed = keyed[: evaluation.top]
    out = []
    for rank, (_, p, i) in enumerate(keyed):
        plan = evaluation.plans[p]
        out.append(
            RankedVariant(
                rank + 1,
                plan.plan_id,
                plan.variant_dict(i),
                float(plan.apr[i]),
                _money_of(plan, i, "net_present_value"),
                _money_of(plan, i, "cost_per_part"),
                _money_of(plan, i, "discounted_payback_periods"),
            )
        )
    return out


def dominance(evaluation: Evaluation, rank_by: str | None = None) -> Dominance:
    """Best variant of each configuration (task plan) by ``rank_by``, and APR ratios.

    The leader is the configuration whose best variant ranks first (ties: spec
    order); ``ratio_to_best[p]`` = APR of the leader's best / APR of plan p's
    best: how many times more products the leading configuration makes.
    """
    by = rank_by or evaluation.rank_by
    check_rank_by(evaluation.spec, by)
    best: dict[str, BestVariant] = {}
    score: dict[str, float] = {}
    for plan in evaluation.plans:
        scores = rank_scores(plan, by)
        i = int(np.argmax(scores))
        score[plan.plan_id] = float(scores[i])
        best[plan.plan_id] = BestVariant(
            float(plan.apr[i]), plan.variant_dict(i), _money_of(plan, i, "net_present_value")
        )
    leader = max(score, key=lambda k: score[k]) if score else None
    top = best[leader].apr if leader is not None else 0.0
    ratio = {k: (top / v.apr if v.apr > 0 else math.inf) for k, v in best.items()}
    return Dominance(best, leader, ratio, by)
