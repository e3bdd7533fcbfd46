"""Task plans resolved against their agents, and their 2^k strategy variants."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from collabassess.diagnostics import KeyPath, closest_name, undefined_action_hint
from collabassess.exception import LimitError, StructureError
from collabassess.plan.structure import (
    PlanStructure,
    insert_action,
    remove_action,
    replace_action,
)
from collabassess.taskspec.models import (
    ChangeEffect,
    InsertEffect,
    RemoveEffect,
    ReplaceEffect,
    SpecModel,
    TaskPlan,
)

__all__ = [
    "MAX_FACTORS",
    "Executor",
    "ResolvedPlan",
    "VariantSelection",
    "build_structure",
    "change_effects",
    "is_structural",
    "resolve_plan",
    "select_variants",
    "structural_strategies",
    "variant_matrix",
    "variant_rows_matrix",
]


@dataclass(frozen=True)
class Executor:
    """Who runs a lane: an agent and, for a robot, one of its manipulators."""

    agent: str
    manipulator: str | None


@dataclass(frozen=True)
class ResolvedPlan:
    """A task plan with its defaults filled in and its lanes' executors known."""

    plan_id: str
    plan: TaskPlan
    base: PlanStructure
    executors: dict[str, Executor]
    setup: str
    troubleshooting: str
    factors: tuple[str, ...]
    applied: tuple[str, ...]

    @property
    def strategy_order(self) -> tuple[str, ...]:
        """Strategies apply in this order: ``apply`` first, then ``factors``."""
        return self.applied + self.factors

    @property
    def agent_ids(self) -> list[str]:
        """The plan's agents, as listed."""
        return [self.plan.agent] if self.plan.agent else list(self.plan.agents or [])


def _lane_action_hint(member: str, lane_actions: Iterable[str]) -> str:
    """The fix for a coordinated action no lane holds: the closest one that a lane does."""
    close = closest_name(member, lane_actions)
    fix = "coordinate actions that the lanes contain"
    return f"did you mean {close!r}? {fix}" if close else fix


def _plan_path(plan_id: str, *rest: str | int) -> KeyPath:
    return ("task_plans", plan_id, *rest)


def _default_action(spec: SpecModel, plan_id: str, kind: str, given: str | None) -> str:
    key = "setup" if kind == "setup" else "troubleshooting"
    if given is not None:
        action = spec.actions.get(given)
        if action is None:
            raise StructureError(
                _plan_path(plan_id, key),
                "ref-action",
                f"{key} action {given!r} is not defined",
                f"define it under actions with  kind: {kind}",
            )
        if action.kind != kind:
            raise StructureError(
                _plan_path(plan_id, key),
                "action-kind",
                f"{given!r} is a {action.kind} action, not a {kind} action",
                f"set  kind: {kind}  on it or name another action",
            )
        return given
    candidates = [a for a, act in spec.actions.items() if act.kind == kind]
    if len(candidates) != 1:
        problem = "no" if not candidates else f"{len(candidates)} ({', '.join(candidates)})"
        raise StructureError(
            _plan_path(plan_id),
            f"{key}-unresolved",
            f"the plan names no {key} action and the spec has {problem} actions of kind {kind}",
            f"add  {key}: <action id>  to the plan",
        )
    return candidates[0]


def resolve_plan(spec: SpecModel, plan_id: str) -> ResolvedPlan:
    """Fill defaults and check who executes each lane; raise located StructureError."""
    plan = spec.task_plans[plan_id]
    _check_plan_shape(plan_id, plan)
    agent_ids = _agent_ids(spec, plan_id, plan)
    lanes = _lanes(plan_id, plan, agent_ids)
    executors: dict[str, Executor] = {}
    for lane in lanes:
        executors[lane] = _executor(
            spec, plan_id, plan, agent_ids, lane, single_sequence=plan.sequence is not None
        )
    for lane, sequence in lanes.items():
        _check_lane(spec, plan_id, plan, lane, sequence)
    base = PlanStructure(
        tuple((k, tuple(v)) for k, v in lanes.items()), tuple(tuple(g) for g in plan.coordination)
    )
    _check_coordination(plan_id, base)
    setup, trouble = _setup_and_troubleshooting(spec, plan_id, plan)
    _check_strategy_names(spec, plan_id, plan)
    return ResolvedPlan(
        plan_id, plan, base, executors, setup, trouble, tuple(plan.factors), tuple(plan.apply)
    )


def _check_plan_shape(plan_id: str, plan: TaskPlan) -> None:
    """A plan names exactly one of agent/agents and exactly one of lanes/sequence."""
    if (plan.agent is None) == (plan.agents is None):
        raise StructureError(
            _plan_path(plan_id),
            "plan-agent",
            "a task plan names either  agent: ID  or  agents: [IDs]",
            "keep exactly one of the two",
        )
    if (plan.lanes is None) == (plan.sequence is None):
        raise StructureError(
            _plan_path(plan_id),
            "plan-lanes",
            "a task plan has either  lanes:  or  sequence:",
            "use  sequence: [...]  for one lane, lanes: {name: [...]} else",
        )


def _agent_ids(spec: SpecModel, plan_id: str, plan: TaskPlan) -> list[str]:
    """The plan's agents, each defined in the spec and listed once."""
    agent_ids = [plan.agent] if plan.agent else list(plan.agents or [])
    for index, agent_id in enumerate(agent_ids):
        if agent_id not in spec.agents:
            where = (
                _plan_path(plan_id, "agent") if plan.agent else _plan_path(plan_id, "agents", index)
            )
            raise StructureError(
                where,
                "ref-agent",
                f"agent {agent_id!r} is not defined",
                f"defined agents: {', '.join(spec.agents)}",
            )
    if plan.agents is not None and len(set(plan.agents)) != len(plan.agents):
        raise StructureError(
            _plan_path(plan_id, "agents"),
            "duplicate",
            "an agent is listed twice",
            "list each agent once",
        )
    return agent_ids


def _lanes(plan_id: str, plan: TaskPlan, agent_ids: list[str]) -> dict[str, list[str]]:
    """The plan's lanes by name; a single ``sequence`` is one lane named after its agent."""
    lanes = (
        dict(plan.lanes)
        if plan.lanes is not None
        else {agent_ids[0] if plan.agent else "main": list(plan.sequence or [])}
    )
    if plan.sequence is not None and plan.agents is not None and len(agent_ids) != 1:
        raise StructureError(
            _plan_path(plan_id, "sequence"),
            "plan-lanes",
            "a single sequence needs a single agent",
            "use lanes keyed by agent for several agents",
        )
    return lanes


def _setup_and_troubleshooting(spec: SpecModel, plan_id: str, plan: TaskPlan) -> tuple[str, str]:
    """The plan's setup and troubleshooting actions (defaults filled), each with a time > 0 s."""
    setup = _default_action(spec, plan_id, "setup", plan.setup)
    trouble = _default_action(spec, plan_id, "troubleshooting", plan.troubleshooting)
    for key, action_id in (("setup", setup), ("troubleshooting", trouble)):
        if spec.actions[action_id].time <= 0:
            raise StructureError(
                ("actions", action_id, "time"),
                "time-zero",
                f"the {key} action {action_id!r} needs a time > 0 s "
                "(its CTMC state leaves at rate 1/t)",
                "give it its measured mean time",
            )
    return setup, trouble


def _check_lane(
    spec: SpecModel, plan_id: str, plan: TaskPlan, lane: str, sequence: list[str]
) -> None:
    """A lane holds defined manipulation actions, each once."""
    lane_path = (
        _plan_path(plan_id, "sequence")
        if plan.sequence is not None
        else _plan_path(plan_id, "lanes", lane)
    )
    if not sequence:
        raise StructureError(
            lane_path,
            "lane-empty",
            f"lane {lane!r} has no action",
            "a lane needs at least one action",
        )
    seen: set[str] = set()
    for index, action_id in enumerate(sequence):
        action = spec.actions.get(action_id)
        if action is None:
            close = undefined_action_hint(action_id, spec.actions)
            raise StructureError(
                (*lane_path, index), "ref-action", f"action {action_id!r} is not defined", close
            )
        if action.kind != "manipulation":
            raise StructureError(
                (*lane_path, index),
                "action-kind",
                f"{action_id!r} is a {action.kind} action; lanes hold manipulation actions",
                f"the plan's {action.kind} action is named by its "
                f"{'setup' if action.kind == 'setup' else 'troubleshooting'}"
                " key",
            )
        if action_id in seen:
            raise StructureError(
                (*lane_path, index),
                "lane-repeat",
                f"{action_id!r} appears twice in lane {lane!r}",
                "give the second occurrence its own action id",
            )
        seen.add(action_id)


def _executor(
    spec: SpecModel,
    plan_id: str,
    plan: TaskPlan,
    agent_ids: list[str],
    lane: str,
    *,
    single_sequence: bool,
) -> Executor:
    path = (
        _plan_path(plan_id, "sequence") if single_sequence else _plan_path(plan_id, "lanes", lane)
    )
    if plan.agent is not None:
        agent = spec.agents[plan.agent]
        if single_sequence:
            manipulator = agent.manipulators[0] if len(agent.manipulators) == 1 else None
            return Executor(plan.agent, manipulator)
        if agent.type == "robot":
            if lane in agent.manipulators:
                return Executor(plan.agent, lane)
            raise StructureError(
                path,
                "lane-executor",
                f"lane {lane!r} is not a manipulator of agent {plan.agent!r}",
                f"its manipulators: {', '.join(agent.manipulators) or 'none'}",
            )
        if lane == plan.agent:
            return Executor(plan.agent, None)
        raise StructureError(
            path,
            "lane-executor",
            f"agent {plan.agent!r} is a person: its one lane is named {plan.agent!r}",
            f"rename the lane to {plan.agent!r}",
        )
    agent_id, _, manipulator = lane.partition(".")
    if agent_id not in agent_ids:
        raise StructureError(
            path,
            "lane-executor",
            f"lane {lane!r} is not one of the plan's agents ({', '.join(agent_ids)})",
            "key lanes by agent id, or agent.manipulator",
        )
    agent = spec.agents[agent_id]
    if manipulator:
        if manipulator not in agent.manipulators:
            raise StructureError(
                path,
                "lane-executor",
                f"{manipulator!r} is not a manipulator of {agent_id!r}",
                f"its manipulators: {', '.join(agent.manipulators) or 'none'}",
            )
        return Executor(agent_id, manipulator)
    if agent.type == "robot" and len(agent.manipulators) == 1:
        return Executor(agent_id, agent.manipulators[0])
    return Executor(agent_id, None)


def _check_coordination(plan_id: str, structure: PlanStructure) -> None:
    used: dict[str, int] = {}
    for index, group in enumerate(structure.coordination):
        path = _plan_path(plan_id, "coordination", index)
        if len(group) < 2:
            raise StructureError(
                path,
                "coordination-size",
                "a coordination product needs at least 2 actions",
                "list the actions (in different lanes) that finish together",
            )
        lanes_seen: dict[str, str] = {}
        for member in group:
            holders = structure.lanes_of(member)
            if not holders:
                raise StructureError(
                    path,
                    "ref-action",
                    f"{member!r} is not in any lane of this plan",
                    _lane_action_hint(member, structure.actions()),
                )
            if member in used:
                raise StructureError(
                    path,
                    "coordination-overlap",
                    f"{member!r} is already in coordination product {used[member]}",
                    "merge the two products into one",
                )
            used[member] = index
            for lane in holders:
                if lane in lanes_seen:
                    raise StructureError(
                        path,
                        "coordination-lanes",
                        f"{member!r} and {lanes_seen[lane]!r} are both in lane "
                        f"{lane!r}; a coordination product spans lanes",
                        "coordinate actions of different lanes",
                    )
                lanes_seen[lane] = member


def _check_strategy_names(spec: SpecModel, plan_id: str, plan: TaskPlan) -> None:
    seen: set[str] = set()
    for key in ("apply", "factors"):
        for index, name in enumerate(getattr(plan, key)):
            if name not in spec.strategies:
                raise StructureError(
                    _plan_path(plan_id, key, index),
                    "ref-strategy",
                    f"strategy {name!r} is not defined",
                    f"defined strategies: {', '.join(spec.strategies) or 'none'}",
                )
            if name in seen:
                raise StructureError(
                    _plan_path(plan_id, key, index),
                    "duplicate",
                    f"strategy {name!r} is listed twice in apply/factors",
                    "a strategy is either always on (apply) or a factor",
                )
            seen.add(name)


#: Factors a plan may have: 2^40 variants is far beyond any machine or cluster; the
#: limits that matter are the sweep's, checked before it starts.
MAX_FACTORS = 40


def variant_rows_matrix(factor_count: int, rows: NDArray[np.int64]) -> NDArray[np.bool_]:
    """The on/off levels of variant ``rows`` (indices in variant order), (len(rows), k).

    Variant order puts the first factor slowest and "on" first (the thesis's
    label order): row i has factor j on when bit (k - 1 - j) of i is 0.
    """
    shifts = np.arange(factor_count - 1, -1, -1, dtype=np.int64)
    levels: NDArray[np.bool_] = ((rows[:, None] >> shifts[None, :]) & 1) == 0
    return levels


def variant_matrix(factor_count: int) -> NDArray[np.bool_]:
    """All 2^k on/off rows, first factor slowest and "on" first (thesis label order)."""
    if factor_count > 24:
        raise LimitError(f"{factor_count} factors give 2^{factor_count} variants; at most 24")
    if factor_count == 0:
        return np.ones((1, 0), dtype=bool)
    return variant_rows_matrix(factor_count, np.arange(1 << factor_count, dtype=np.int64))


@dataclass(frozen=True)
class VariantSelection:
    """The variants of a plan kept by fixing some factors, enumerated lazily in variant order.

    ``fixed`` maps factor columns to their level; the other factors vary.
    Entry n of the selection is the variant whose free factors' bits spell n.
    """

    factor_count: int
    fixed: tuple[tuple[int, bool], ...] = ()

    @property
    def count(self) -> int:
        """How many variants the selection holds."""
        return 1 << (self.factor_count - len(self.fixed))

    def rows(self, start: int, stop: int) -> NDArray[np.int64]:
        """Variant-order row indices of selection entries start ... stop - 1."""
        entries = np.arange(start, min(stop, self.count), dtype=np.int64)
        fixed = dict(self.fixed)
        rows = np.zeros(len(entries), dtype=np.int64)
        bit = 0  # the free factors, last first, take the selection's bits from the lowest
        for column in range(self.factor_count - 1, -1, -1):
            place = self.factor_count - 1 - column
            if column in fixed:
                rows |= np.int64(0 if fixed[column] else 1) << place
            else:
                rows |= ((entries >> bit) & 1) << place
                bit += 1
        return rows

    def matrix(self, rows: NDArray[np.int64]) -> NDArray[np.bool_]:
        """The levels of ``rows`` (see :func:`variant_rows_matrix`)."""
        if self.factor_count == 0:
            return np.ones((len(rows), 0), dtype=bool)
        return variant_rows_matrix(self.factor_count, rows)


def select_variants(factors: tuple[str, ...], levels: dict[str, bool] | None) -> VariantSelection:
    """The selection of a plan's variants with the named factors at ``levels``.

    Names that are not factors of the plan are ignored (another plan may have them).
    """
    if len(factors) > MAX_FACTORS:
        raise LimitError(f"{len(factors)} factors; at most {MAX_FACTORS}")
    fixed = tuple(
        (factors.index(name), bool(level))
        for name, level in (levels or {}).items()
        if name in factors
    )
    return VariantSelection(len(factors), tuple(sorted(fixed)))


def is_structural(effect: object) -> bool:
    """Whether an effect changes the plan's shape (insert, remove, replace)."""
    return isinstance(effect, (InsertEffect, RemoveEffect, ReplaceEffect))


def structural_strategies(spec: SpecModel, names: tuple[str, ...]) -> tuple[str, ...]:
    """Those of ``names`` that change the plan's shape."""
    return tuple(n for n in names if any(is_structural(e) for e in spec.strategies[n].effects))


def build_structure(
    spec: SpecModel, resolved: ResolvedPlan, enabled: tuple[str, ...]
) -> PlanStructure:
    """Apply the structural effects of the enabled strategies, in strategy order.

    A ``effect-target`` error names the strategies on, as ``detection-last`` does:
    whether an action is there depends on the variant.
    """
    try:
        return _applied(spec, resolved, enabled)
    except StructureError as exc:
        if exc.code != "effect-target":
            raise
        on = ", ".join(n for n in resolved.strategy_order if n in enabled)
        raise StructureError(
            exc.path, exc.code, f"{exc.message} (with strategies {on} on)", exc.hint
        ) from None


def _applied(spec: SpecModel, resolved: ResolvedPlan, enabled: tuple[str, ...]) -> PlanStructure:
    structure = resolved.base
    for name in resolved.strategy_order:
        if name not in enabled:
            continue
        for index, effect in enumerate(spec.strategies[name].effects):
            path: KeyPath = ("strategies", name, "effects", index)
            if isinstance(effect, InsertEffect):
                _require_action(spec, effect.insert, (*path, "insert"))
                structure = insert_action(structure, effect.insert, effect.after, effect.lane, path)
            elif isinstance(effect, RemoveEffect):
                structure = remove_action(structure, effect.remove, path)
            elif isinstance(effect, ReplaceEffect):
                _require_action(spec, effect.with_, (*path, "with"))
                structure = replace_action(structure, effect.replace, effect.with_, path)
    return structure


def _require_action(spec: SpecModel, action_id: str, path: KeyPath) -> None:
    action = spec.actions.get(action_id)
    if action is None:
        raise StructureError(
            path,
            "ref-action",
            f"action {action_id!r} is not defined",
            undefined_action_hint(action_id, spec.actions),
        )
    if action.kind != "manipulation":
        raise StructureError(
            path,
            "action-kind",
            f"{action_id!r} is a {action.kind} action; only manipulation actions go into lanes",
            "name a manipulation action",
        )


def change_effects(spec: SpecModel, name: str) -> list[tuple[int, ChangeEffect]]:
    """(index, effect) of the change effects of strategy ``name``."""
    return [
        (i, e) for i, e in enumerate(spec.strategies[name].effects) if isinstance(e, ChangeEffect)
    ]
