"""The decision, not just the rate: parts in a horizon and where the time goes, per variant.

For each evaluated variant (thesis semantics) this reads its chain parameters
off the evaluation and asks :mod:`collabassess.markov.transient` for the
products in a horizon and :mod:`collabassess.markov.shares` for the time
shares, the OEE split and the busy share of every lane executor and of every
person that robot actions are bonded to.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from collabassess.engine.evaluate import Evaluation, PlanEvaluation
from collabassess.exception import ChainError
from collabassess.levels import variant_label
from collabassess.markov.chain import ChainParameters
from collabassess.markov.shares import busy_shares, oee_split, time_shares
from collabassess.markov.transient import DEFAULT_TRUNCATION, Start, parts_in_horizon
from collabassess.results import AgentShare, VariantDecision
from collabassess.taskspec.models import SpecModel

__all__ = ["DecisionRequest", "agent_shares", "evaluation_decisions", "variant_decision"]


@dataclass(frozen=True)
class DecisionRequest:
    """What to compute: a horizon (s) with its start and target, and/or the time shares."""

    horizon: float | None = None
    start: Start = "cold"
    target: int | None = None
    shares: bool = False
    truncation: float = DEFAULT_TRUNCATION


def _params(plan: PlanEvaluation, row: int) -> ChainParameters:
    group, k = plan.group_of(row)
    return ChainParameters.of(
        group.tau[k], group.r[k], float(group.setup_time[k]), float(group.troubleshooting_time[k])
    )


def _executor_name(plan: PlanEvaluation, lane: str) -> str:
    executor = plan.resolved.executors.get(lane)
    if executor is None:
        return lane
    return f"{executor.agent}.{executor.manipulator}" if executor.manipulator else executor.agent


def agent_shares(model: SpecModel, plan: PlanEvaluation, row: int) -> dict[str, AgentShare]:
    """Busy and idle share of each lane executor and each bonded person of variant ``row``.

    A lane's time in sub-plan j is the sum of its actions' mean times there (a
    joint action counts in each of its lanes); a person's, the sum of the robot
    actions bonded to them.  Setup and troubleshooting are nobody's.
    """
    group, k = plan.group_of(row)
    where = {a: j for j, seg in enumerate(group.reduction.segments) for a in seg.actions}
    owners: dict[str, list[str]] = {}
    for lane, sequence in group.reduction.structure.lanes:
        owners.setdefault(_executor_name(plan, lane), []).extend(sequence)
    for action in where:
        bonded = model.actions[action].bonded_to
        if bonded:
            owners.setdefault(bonded, []).append(action)
    times = np.zeros((len(owners), group.subplan_count))
    for i, owned in enumerate(owners.values()):
        for action in owned:
            if action in where:
                times[i, where[action]] += float(group.action_times[action][k])
    shares = busy_shares(_params(plan, row), times)
    return dict(zip(owners, shares, strict=True))


def variant_decision(
    model: SpecModel, plan: PlanEvaluation, row: int, request: DecisionRequest
) -> VariantDecision:
    """The horizon and/or the shares of variant ``row`` of an evaluated plan.

    Raises
    ------
    ChainError
        The plan was evaluated under the concurrent semantics (these figures are
        for the thesis chain only), or a bad horizon, start or target.
    """
    if plan.options.semantics != "thesis":
        raise ChainError(
            "parts in a horizon and time shares are computed for the thesis semantics only"
        )
    params = _params(plan, row)
    variant = plan.variant_dict(row)
    horizon = None
    if request.horizon is not None:
        horizon = parts_in_horizon(
            params, request.horizon, request.start, request.target, eps=request.truncation
        )
    shares = oee = agents = None
    if request.shares:
        shares = time_shares(params)
        oee = oee_split(params, shares)
        agents = agent_shares(model, plan, row)
    return VariantDecision(
        plan.plan_id, variant, variant_label(plan.plan_id, variant), horizon, shares, oee, agents
    )


def evaluation_decisions(
    evaluation: Evaluation, request: DecisionRequest
) -> Iterator[VariantDecision]:
    """Every variant of every plan, in the order of the evaluation's results."""
    for plan in evaluation.plans:
        for row in range(len(plan.variants)):
            yield variant_decision(evaluation.spec.model, plan, row, request)
