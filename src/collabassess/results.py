"""Typed results of an evaluation, their ranking and dominance, as plain data for renderers."""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from collabassess.engine import Evaluation, PlanEvaluation
from collabassess.markov.chain import (
    EXPLICIT_SOLVE_MAX_STATES,
    ChainParameters,
    generator,
    state_meanings,
    stationary_explicit,
)
from collabassess.markov.summary import ChainTotals

SECONDS_PER_HOUR = 3600.0
#: Above this many variants, JSON omits Q and takes pi from the closed form.
DETAILED_VARIANTS = 1000


@dataclass(frozen=True)
class SubPlanResult:
    """An equivalent sub-plan: its actions, time t (s) and success rate r."""

    id: str
    actions: list[str]
    time: float
    success: float
    rework_cost_per_second: float = 0.0
    rework_cost_per_failure: float = 0.0


@dataclass(frozen=True)
class VariantResult(ChainTotals):
    """One task plan under one strategy variant: chain, stationary distribution, APR, money."""

    task_plan: str
    variant: dict[str, bool]
    applied: list[str]
    pattern: str
    systems: dict[str, str]
    subplans: list[SubPlanResult]
    setup_time: float
    troubleshooting_time: float
    states: list[str]
    state_meanings: list[str]
    stationary: list[float]
    stationary_method: str
    apr: float
    economics: dict[str, float] | None = None
    generator: list[list[float]] | None = field(default=None, repr=False)

    @property
    def apr_per_hour(self) -> float:
        return self.apr * SECONDS_PER_HOUR

    @property
    def label(self) -> str:
        if not self.variant:
            return self.task_plan
        on = [f for f, v in self.variant.items() if v]
        return f"{self.task_plan}[{','.join(on) if on else 'none'}]"

    def to_dict(self, *, with_generator: bool = False) -> dict[str, Any]:
        out = asdict(self)
        out.pop("generator")
        if with_generator and self.generator is not None:
            out["generator"] = self.generator
        out["apr_per_hour"] = self.apr_per_hour
        out["success"] = self.success
        out["total_time"] = self.total_time
        return out


def _float(value: Any) -> float:
    return float(value)


def variant_results(plan: PlanEvaluation, *, explicit: bool = True) -> Iterator[VariantResult]:
    """Materialise per-variant results.

    With ``explicit`` the generator Q is built and pi solved from it (GTH) for
    chains of up to EXPLICIT_SOLVE_MAX_STATES states; the closed form is used
    beyond that, and always for the APR itself.
    """
    econ_keys = list(plan.economics)
    for row in range(len(plan.variants)):
        group, k = plan.group_of(row)
        ids = [f"SP{j + 1}" for j in range(group.subplan_count)]
        tau, r = group.tau[k], group.r[k]
        params = ChainParameters.of(tau, r, float(group.setup_time[k]),
                                    float(group.troubleshooting_time[k]))
        q = None
        if explicit and len(tau) + 2 <= EXPLICIT_SOLVE_MAX_STATES:
            q = generator(params)
            pi = stationary_explicit(q)
            method = "explicit (GTH on Q)"
        else:
            pi = group.stationary_distribution()[k]
            method = "closed form (renewal-reward)"
        subplans = [
            SubPlanResult(ids[j], list(seg.actions), _float(tau[j]), _float(r[j]),
                          _float(group.rework_per_second[k, j]),
                          _float(group.rework_per_failure[k, j]))
            for j, seg in enumerate(group.reduction.segments)
        ]
        economics = None
        if econ_keys:
            economics = {key: _float(plan.economics[key][row]) for key in econ_keys}
            inputs = plan.economic_inputs
            assert inputs is not None
            from collabassess.economics.cashflow import irr

            economics["internal_rate_of_return"] = irr(economics["cash_flow_per_second"], inputs)
            economics["system_cost_per_second"] = inputs.system_cost_per_second
            economics["investment"] = inputs.investment
        yield VariantResult(
            task_plan=plan.plan_id,
            variant=plan.variant_dict(row),
            applied=list(plan.resolved.applied),
            pattern=group.pattern,
            systems=dict(group.systems),
            subplans=subplans,
            setup_time=_float(group.setup_time[k]),
            troubleshooting_time=_float(group.troubleshooting_time[k]),
            states=params.states,
            state_meanings=state_meanings(ids),
            stationary=[_float(p) for p in pi],
            stationary_method=method,
            apr=_float(plan.apr[row]),
            economics=economics,
            generator=q.tolist() if q is not None else None,
        )


@dataclass(frozen=True)
class RankedVariant:
    rank: int
    task_plan: str
    variant: dict[str, bool]
    apr: float


def ranking(evaluation: Evaluation) -> list[RankedVariant]:
    """All variants of all plans by APR, best first (ties keep spec order)."""
    rows = [(plan.plan_id, plan.variant_dict(i), float(plan.apr[i]))
            for plan in evaluation.plans for i in range(len(plan.variants))]
    order = sorted(range(len(rows)), key=lambda i: -rows[i][2])
    return [RankedVariant(rank + 1, *rows[i]) for rank, i in enumerate(order)]


def dominance(evaluation: Evaluation) -> dict[str, Any]:
    """Best APR of each configuration (task plan) and its ratio to each other's best.

    ``ratio_to_best`` is best APR of the overall best plan divided by the plan's
    best: how many times more products the leading configuration makes.
    """
    best: dict[str, dict[str, Any]] = {}
    for plan in evaluation.plans:
        i = int(np.argmax(plan.apr))
        best[plan.plan_id] = {"apr": float(plan.apr[i]), "variant": plan.variant_dict(i)}
    top = max((float(b["apr"]) for b in best.values()), default=0.0)
    ratio = {k: (top / v["apr"] if v["apr"] > 0 else math.inf) for k, v in best.items()}
    leader = max(best, key=lambda k: float(best[k]["apr"])) if best else None
    return {"best": best, "leader": leader, "ratio_to_best": ratio}


def evaluation_to_dict(evaluation: Evaluation, *, with_generator: bool = False,
                       explicit: bool = True) -> dict[str, Any]:
    """The JSON document of ``evaluate --format json`` (DESIGN §3.3 keys and more)."""
    task = evaluation.spec.model.task
    econ = evaluation.spec.model.economics
    total = sum(len(plan.variants) for plan in evaluation.plans)
    if total > DETAILED_VARIANTS:
        # A sweep: per-variant generators would dwarf the answer; the closed form gives pi.
        with_generator = explicit = False
    return {
        "spec": evaluation.spec.file,
        "task": task.model_dump(),
        "units": {"time": "s", "apr": "1/s", "apr_per_hour": "1/h",
                  "money": econ.currency if econ else "",
                  "cash_flow_per_second": f"{econ.currency or 'currency'}/s" if econ else ""},
        "detail": ("full: generator Q and pi solved from it per variant" if explicit else
                   f"sweep of {total} variants: pi from the closed form, Q omitted "
                   "(export one variant with `export --to prism`)"),
        "results": [v.to_dict(with_generator=with_generator)
                    for plan in evaluation.plans
                    for v in variant_results(plan, explicit=explicit)],
        "ranking": [asdict(r) for r in ranking(evaluation)],
        "dominance": dominance(evaluation),
    }
