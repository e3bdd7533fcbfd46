"""Warnings about a valid spec whose numbers may not mean what its author expects.

A warning never stops a command (exit 0; ``--strict`` makes it exit 1):

``detection-absorbed``
    A detection action is not on a checkpoint (another lane runs alongside
    it), so it is absorbed into its equivalent sub-plan: under the thesis
    semantics its failure only takes effect when that sub-plan ends, and in
    the last sub-plan never.
``single-subplan``
    The whole plan is one equivalent sub-plan although it has detection
    actions: its chain has one working state, APR = r / tau, and no failure
    ever leads to troubleshooting.
``unused-action``, ``unused-agent``, ``unused-strategy``
    Defined but used by no task plan.
``no-op-strategy``
    A strategy that changes nothing in any plan that uses it.

The semantics gap (``semantics-gap``) needs the chains and is checked in
:mod:`collabassess.engine.check`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator

import numpy as np

from collabassess.diagnostics import Diagnostic, KeyPath, Severity
from collabassess.plan.checks import StructureVariant, structure_variants
from collabassess.plan.information import variant_information
from collabassess.plan.variants import ResolvedPlan, is_structural, resolve_plan
from collabassess.taskspec.models import ChangeEffect, InsertEffect, ReplaceEffect
from collabassess.taskspec.spec import Spec

__all__ = ["ABSORBED_HINT", "PlanShapes", "model_warnings", "plan_shapes"]

ABSORBED_HINT = (
    "split the action of the other lane that spans the check into parts, with a "
    "coordination product at the check, so that it lies on every path; or evaluate with "
    "--semantics concurrent, which aborts at the failing check"
)


def _warning(spec: Spec, path: KeyPath, code: str, message: str, hint: str) -> Diagnostic:
    return dataclasses.replace(
        spec.diagnostic(path, code, message, hint), severity=Severity.WARNING
    )


#: Every task plan with its distinct structures.
PlanShapes = list[tuple[ResolvedPlan, list[StructureVariant]]]


def plan_shapes(spec: Spec) -> Iterator[tuple[ResolvedPlan, list[StructureVariant]]]:
    """Every task plan with its distinct structures (for a spec whose checks passed)."""
    for plan_id in spec.model.task_plans:
        resolved = resolve_plan(spec.model, plan_id)
        yield resolved, list(structure_variants(spec, resolved))


def _lane_position(resolved: ResolvedPlan, action: str) -> KeyPath:
    plan = resolved.plan
    for lane, sequence in resolved.base.lanes:
        if action in sequence:
            index = sequence.index(action)
            if plan.sequence is not None:
                return ("task_plans", resolved.plan_id, "sequence", index)
            return ("task_plans", resolved.plan_id, "lanes", lane, index)
    return ("actions", action)


def _with(shape: StructureVariant) -> str:
    on = [s for s in shape.enabled if s in shape.levels]
    return f" (with {', '.join(on)} on)" if on else ""


def _absorbed(spec: Spec, resolved: ResolvedPlan, shape: StructureVariant) -> list[Diagnostic]:
    out = []
    detection = spec.model.actions
    segments = shape.reduction.segments
    for action, j in shape.reduction.absorbed(lambda a: detection[a].detection):
        others = [lane for lane, seq in shape.structure.lanes if action not in seq]
        alongside = (
            f"lane {', '.join(others)} runs alongside it"
            if others
            else "a parallel branch runs alongside it"
        )
        consequence = (
            f"under the thesis semantics its failure only takes effect when SP{j + 1} ends"
        )
        if j == len(segments) - 1:
            consequence += (
                f", and SP{j + 1} is the last sub-plan, so a failed check never "
                "leads to troubleshooting (it only lowers r: the APR rewards "
                "strategies that save time more than ones that avoid failures)"
            )
        out.append(
            _warning(
                spec,
                _lane_position(resolved, action),
                "detection-absorbed",
                f"detection action {action!r} of task plan {resolved.plan_id!r}{_with(shape)} is "
                f"not on a checkpoint ({alongside}), so it is absorbed into sub-plan SP{j + 1} "
                f"({segments[j].actions[0]} ... {segments[j].actions[-1]}): {consequence}",
                ABSORBED_HINT,
            )
        )
    return out


def _single_subplan(
    spec: Spec, resolved: ResolvedPlan, shape: StructureVariant
) -> list[Diagnostic]:
    segments = shape.reduction.segments
    checks = [a for a in segments[0].actions if spec.model.actions[a].detection]
    if len(segments) != 1 or not checks:
        return []
    return [
        _warning(
            spec,
            ("task_plans", resolved.plan_id),
            "single-subplan",
            f"task plan {resolved.plan_id!r}{_with(shape)} is a single equivalent sub-plan "
            f"although it has detection actions ({', '.join(checks)}): its chain has one "
            "working state, APR = r / tau, and no failure ever leads to troubleshooting",
            ABSORBED_HINT,
        )
    ]


def _used(
    spec: Spec, shapes: list[tuple[ResolvedPlan, list[StructureVariant]]]
) -> tuple[set[str], set[str], set[str]]:
    """Actions, agents and strategies that some task plan uses."""
    actions: set[str] = set()
    agents: set[str] = set()
    strategies: set[str] = set()
    for resolved, variants in shapes:
        strategies |= set(resolved.strategy_order)
        agents |= set(resolved.agent_ids)
        actions |= {resolved.setup, resolved.troubleshooting}
        for shape in variants:
            actions |= set(shape.structure.actions())
    for name in strategies:
        for effect in spec.model.strategies[name].effects:
            if isinstance(effect, InsertEffect):
                actions.add(effect.insert)
            elif isinstance(effect, ReplaceEffect):
                actions.add(effect.with_)
    agents |= {spec.model.actions[a].bonded_to or "" for a in actions} - {""}
    return actions, agents, strategies


def _unused(
    spec: Spec, shapes: list[tuple[ResolvedPlan, list[StructureVariant]]]
) -> list[Diagnostic]:
    actions, agents, strategies = _used(spec, shapes)
    model = spec.model
    out = [
        _warning(
            spec,
            ("actions", a),
            "unused-action",
            f"action {a!r} is defined but no task plan uses it",
            "put it in a lane, insert it with a strategy, or delete it",
        )
        for a in model.actions
        if a not in actions
    ]
    out += [
        _warning(
            spec,
            ("agents", a),
            "unused-agent",
            f"agent {a!r} is defined but no task plan uses it",
            "name it in a task plan's agent/agents, or delete it",
        )
        for a in model.agents
        if a not in agents
    ]
    out += [
        _warning(
            spec,
            ("strategies", s),
            "unused-strategy",
            f"strategy {s!r} is defined but no task plan lists it in factors or apply",
            "add it to a task plan's factors, or delete it",
        )
        for s in model.strategies
        if s not in strategies
    ]
    return out


def _changes_something(
    spec: Spec, resolved: ResolvedPlan, shape: StructureVariant, name: str
) -> bool:
    """Whether strategy ``name`` (information effects only) changes an action here."""
    model = spec.model
    actions = shape.structure.actions()
    without = dataclasses.replace(
        resolved,
        factors=tuple(f for f in resolved.factors if f != name),
        applied=tuple(f for f in resolved.applied if f != name),
    )
    with_it = dataclasses.replace(
        resolved, factors=(*without.factors, name), applied=without.applied
    )
    row = np.array([[shape.levels.get(f, False) for f in without.factors]], dtype=bool)
    on = np.concatenate([row, np.ones((1, 1), dtype=bool)], axis=1)
    base = variant_information(model, without, actions, row)
    changed = variant_information(model, with_it, actions, on)
    return any(not np.array_equal(base[i][a], changed[i][a]) for i in (0, 1) for a in base[0])


def _no_op(
    spec: Spec, shapes: list[tuple[ResolvedPlan, list[StructureVariant]]]
) -> list[Diagnostic]:
    out = []
    for name, strategy in spec.model.strategies.items():
        users = [(r, v) for r, v in shapes if name in r.strategy_order]
        if not users or any(is_structural(e) for e in strategy.effects):
            continue
        if not strategy.effects and (
            strategy.investment or strategy.cost_per_second or strategy.cost_per_period
        ):
            continue  # money only: it changes the cash flow, not the chain
        if not any(_changes_something(spec, r, shape, name) for r, v in users for shape in v):
            targets = sorted({e.change for e in strategy.effects if isinstance(e, ChangeEffect)})
            out.append(
                _warning(
                    spec,
                    ("strategies", name),
                    "no-op-strategy",
                    f"strategy {name!r} changes nothing in the task plans that use it "
                    f"({', '.join(r.plan_id for r, _ in users)})",
                    f"its effects touch {', '.join(targets) or 'no action'}: check the action ids "
                    "and the values (a change to the value an action already has does nothing)",
                )
            )
    return out


def model_warnings(spec: Spec, shapes: PlanShapes | None = None) -> list[Diagnostic]:
    """Every warning of this module for a spec whose checks found no error.

    ``shapes`` are the spec's :func:`plan_shapes` when the caller has them already.
    """
    shapes = list(plan_shapes(spec)) if shapes is None else shapes
    out: list[Diagnostic] = []
    seen: set[tuple[str, str]] = set()
    for resolved, variants in shapes:
        for shape in variants:
            for finding in _absorbed(spec, resolved, shape) + _single_subplan(
                spec, resolved, shape
            ):
                key = (finding.code, finding.dotted_path)
                if key not in seen:
                    seen.add(key)
                    out.append(finding)
    return out + _unused(spec, shapes) + _no_op(spec, shapes)
