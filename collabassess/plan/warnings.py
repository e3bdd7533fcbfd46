"""Warnings about a valid spec whose numbers may not mean what its author expects.

A warning never stops a command (exit 0; ``--strict`` makes it exit 1); an
info finding says what was assumed and never changes an exit code:

``detection-absorbed``
    A detection action that can fail (success < 1 in some variant) is not on
    a checkpoint (actions of another lane, neither before nor after it in the
    variant's DAG, run alongside it: the message names them), so it is
    absorbed into its equivalent sub-plan: under the thesis semantics its
    failure only takes effect when that sub-plan ends, and in the last
    sub-plan never.
``single-subplan``
    The whole plan is one equivalent sub-plan although it has detection
    actions that can fail: its chain has one working state, APR = r / tau,
    and no failure ever leads to troubleshooting.
``unused-action``, ``unused-agent``, ``unused-strategy``
    Defined but used by no task plan.
``no-op-strategy``
    A strategy that leaves the structure and the information of every variant
    of every plan that uses it as they are without it (decided by building
    both, not by its kinds of effect: an insert that a later effect removes
    again is a no-op).
``cv-assumed`` (info)
    A plan with parallel lanes none of whose actions gives ``cv`` or
    ``time_sd``, in a spec without ``defaults.cv``: exponential times (cv 1)
    are assumed by the concurrent semantics and the semantics-gap check.

The semantics gap (``semantics-gap``) needs the chains and is checked in
:mod:`collabassess.engine.check`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator

import numpy as np

from collabassess.diagnostics import Diagnostic, KeyPath, Severity
from collabassess.exception import StructureError
from collabassess.plan.checks import StructureVariant, level_rows, may_fail, structure_variants
from collabassess.plan.information import factors_touching, variant_information
from collabassess.plan.variants import (
    ResolvedPlan,
    build_structure,
    change_effects,
    resolve_plan,
)
from collabassess.taskspec.models import (
    ChangeEffect,
    InsertEffect,
    RemoveEffect,
    ReplaceEffect,
)
from collabassess.taskspec.spec import Spec

__all__ = [
    "ABSORBED_HINT",
    "CV_HINT",
    "NO_OP_MAX_FACTORS",
    "PlanShapes",
    "model_warnings",
    "plan_shapes",
]

ABSORBED_HINT = (
    "split the action of the other lane that spans the check into parts, with a "
    "coordination product at the check, so that it lies on every path; or evaluate with "
    "--semantics concurrent, which aborts at the failing check"
)


CV_HINT = (
    "give each action's cv or time_sd, or defaults.cv (docs/model.md, choosing a cv: "
    "measured sd / mean)"
)

#: ``no-op-strategy`` compares a strategy's information with and without it over every
#: on/off combination of the other factors touching its actions, up to this many factors
#: (beyond, it is taken to change something and is not reported).
NO_OP_MAX_FACTORS = 12


def _warning(
    spec: Spec,
    path: KeyPath,
    code: str,
    message: str,
    hint: str,
    severity: Severity = Severity.WARNING,
) -> Diagnostic:
    return dataclasses.replace(spec.diagnostic(path, code, message, hint), severity=severity)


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


def _spanning(shape: StructureVariant, action: str) -> str:
    """Which actions run alongside ``action``: those neither before nor after it, per lane."""
    graph = shape.reduction.graph
    ordered = graph.ancestors(action) | graph.descendants(action) | {action}
    parts = []
    for lane, sequence in shape.structure.lanes:
        spans = [a for a in sequence if a not in ordered]
        if spans:
            shown = spans[0] if len(spans) == 1 else f"{spans[0]} ... {spans[-1]}"
            parts.append(f"{shown} of lane {lane}")
    # A check is absorbed only when some action is neither before nor after it.
    assert parts, f"{action!r} was absorbed with nothing beside it"
    verb = "runs" if len(parts) == 1 and " ... " not in parts[0] else "run"
    return f"{' and '.join(parts)} {verb} alongside it"


def _absorbed(
    spec: Spec, resolved: ResolvedPlan, shape: StructureVariant, can_fail: set[str]
) -> list[Diagnostic]:
    out = []
    segments = shape.reduction.segments
    for action, j in shape.reduction.absorbed(lambda a: a in can_fail):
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
                f"not on a checkpoint ({_spanning(shape, action)}), so it is absorbed into "
                f"sub-plan SP{j + 1} ({segments[j].actions[0]} ... {segments[j].actions[-1]}): "
                f"{consequence}",
                ABSORBED_HINT,
            )
        )
    return out


def _single_subplan(
    spec: Spec, resolved: ResolvedPlan, shape: StructureVariant, can_fail: set[str]
) -> list[Diagnostic]:
    segments = shape.reduction.segments
    checks = [a for a in segments[0].actions if a in can_fail]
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


def _can_fail(spec: Spec, shape: StructureVariant) -> set[str]:
    """The detection actions of the shape that fail in some variant (success < 1)."""
    actions = spec.model.actions
    return may_fail(spec, shape, [a for a in shape.structure.actions() if actions[a].detection])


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


def _without(resolved: ResolvedPlan, name: str) -> ResolvedPlan:
    return dataclasses.replace(
        resolved,
        factors=tuple(f for f in resolved.factors if f != name),
        applied=tuple(f for f in resolved.applied if f != name),
    )


def _information_changes(
    spec: Spec, resolved: ResolvedPlan, shape: StructureVariant, name: str
) -> bool:
    """Whether ``name`` changes an action's information in some variant with this shape."""
    model = spec.model
    present = {*shape.structure.actions(), resolved.setup, resolved.troubleshooting}
    targets = sorted({e.change for _, e in change_effects(model, name)} & present)
    if not targets:
        return False
    free = [
        f for f in factors_touching(model, resolved, targets) if f not in shape.levels and f != name
    ]
    if len(free) > NO_OP_MAX_FACTORS:
        return True
    fixed = dict(shape.levels) | ({name: True} if name in resolved.factors else {})
    rows = level_rows(resolved, free, fixed)
    without = _without(resolved, name)
    kept = [i for i, f in enumerate(resolved.factors) if f != name]
    try:
        base = variant_information(model, without, targets, rows[:, kept], with_setup=False)
    except StructureError:  # without it a time would be negative: it changes something
        return True
    changed = variant_information(model, resolved, targets, rows, with_setup=False)
    return any(not np.array_equal(base[i][a], changed[i][a]) for i in (0, 1) for a in targets)


def _changes_something(
    spec: Spec, resolved: ResolvedPlan, shapes: list[StructureVariant], name: str
) -> bool:
    """Whether strategy ``name`` changes a structure or an information of this plan.

    Each structure with the strategy on is built again without it and the two
    compared; then the information of the actions it changes, with and without.
    """
    without = _without(resolved, name)
    for shape in shapes:
        if not shape.levels.get(name, True):
            continue  # a structural factor that is off here: its "on" twin is compared
        try:
            structure = build_structure(
                spec.model, without, tuple(s for s in shape.enabled if s != name)
            )
        except StructureError:  # other effects need what it inserts
            return True
        if structure != shape.structure or _information_changes(spec, resolved, shape, name):
            return True
    return False


def _targets(spec: Spec, name: str) -> list[str]:
    out: set[str] = set()
    for effect in spec.model.strategies[name].effects:
        if isinstance(effect, ChangeEffect):
            out.add(effect.change)
        elif isinstance(effect, InsertEffect):
            out.add(effect.insert)
        elif isinstance(effect, RemoveEffect):
            out.add(effect.remove)
        elif isinstance(effect, ReplaceEffect):
            out |= {effect.replace, effect.with_}
    return sorted(out)


def _no_op(
    spec: Spec, shapes: list[tuple[ResolvedPlan, list[StructureVariant]]]
) -> list[Diagnostic]:
    out = []
    for name in spec.model.strategies:
        users = [(r, v) for r, v in shapes if name in r.strategy_order]
        if not users or any(_changes_something(spec, r, v, name) for r, v in users):
            continue
        strategy = spec.model.strategies[name]
        if not strategy.effects and (
            strategy.investment or strategy.cost_per_second or strategy.cost_per_period
        ):
            continue  # money only: it changes the cash flow, not the chain
        out.append(
            _warning(
                spec,
                ("strategies", name),
                "no-op-strategy",
                f"strategy {name!r} changes nothing in the task plans that use it "
                f"({', '.join(r.plan_id for r, _ in users)}): every variant has the same "
                "structure and information with it as without it",
                f"its effects touch {', '.join(_targets(spec, name)) or 'no action'}: check the "
                "action ids and the values (a change to the value an action already has, or an "
                "insert that a later effect removes again, does nothing)",
            )
        )
    return out


def _gives_cv(spec: Spec) -> set[str]:
    return {
        a
        for a, info in spec.model.actions.items()
        if info.cv is not None or info.time_sd is not None
    }


def _cv_assumed(
    spec: Spec, shapes: list[tuple[ResolvedPlan, list[StructureVariant]]]
) -> list[Diagnostic]:
    """``cv-assumed`` (info) for each plan with parallel lanes and no cv anywhere."""
    defaults = spec.model.defaults
    if defaults is not None and "cv" in defaults.model_fields_set:
        return []
    given = _gives_cv(spec)
    out = []
    for resolved, variants in shapes:
        lanes = max((len(v.structure.lanes) for v in variants), default=0)
        used = {resolved.setup, resolved.troubleshooting}
        used |= {a for v in variants for a in v.structure.actions()}
        if lanes < 2 or used & given:
            continue
        out.append(
            _warning(
                spec,
                ("task_plans", resolved.plan_id),
                "cv-assumed",
                f"task plan {resolved.plan_id!r} has {lanes} parallel lanes and none of its "
                "actions gives cv or time_sd: exponential times (cv 1) assumed for the "
                "concurrent semantics and the semantics-gap check",
                CV_HINT,
                Severity.INFO,
            )
        )
    return out


def model_warnings(spec: Spec, shapes: PlanShapes | None = None) -> list[Diagnostic]:
    """Every warning (and info finding) of this module for a spec whose checks found no error.

    ``shapes`` are the spec's :func:`plan_shapes` when the caller has them already.
    """
    shapes = list(plan_shapes(spec)) if shapes is None else shapes
    out: list[Diagnostic] = []
    seen: set[tuple[str, str]] = set()
    for resolved, variants in shapes:
        for shape in variants:
            can_fail = _can_fail(spec, shape)
            for finding in _absorbed(spec, resolved, shape, can_fail) + _single_subplan(
                spec, resolved, shape, can_fail
            ):
                key = (finding.code, finding.dotted_path)
                if key not in seen:
                    seen.add(key)
                    out.append(finding)
    return out + _unused(spec, shapes) + _no_op(spec, shapes) + _cv_assumed(spec, shapes)
