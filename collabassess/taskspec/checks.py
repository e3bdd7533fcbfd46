"""Semantic checks of a schema-valid spec that need no plan structure: ids, kinds, references."""

from __future__ import annotations

import re

from collabassess.diagnostics import Diagnostic, KeyPath, undefined_action_hint
from collabassess.taskspec.models import (
    MAX_CV,
    MIN_CV,
    ChangeEffect,
    Effect,
    InsertEffect,
    RemoveEffect,
    ReplaceEffect,
)
from collabassess.taskspec.spec import Spec

__all__ = ["ID_PATTERN", "sort_findings", "spec_findings"]

ID_PATTERN = re.compile(r"[A-Za-z_][A-Za-z0-9_\-]*\Z")


def _id_findings(spec: Spec) -> list[Diagnostic]:
    out = []
    model = spec.model
    for section, ids in (
        ("agents", model.agents),
        ("actions", model.actions),
        ("task_plans", model.task_plans),
        ("strategies", model.strategies),
    ):
        for name in ids:
            if not ID_PATTERN.match(name):
                out.append(
                    spec.diagnostic(
                        (section, name),
                        "bad-id",
                        f"{name!r} is not a valid id (letters, digits, '_' and '-', "
                        "starting with a letter or '_')",
                        "rename it, e.g. L_Pic_H",
                    )
                )
    return out


def _agent_findings(spec: Spec) -> list[Diagnostic]:
    out = []
    for agent_id, agent in spec.model.agents.items():
        if agent.cost_per_hour is not None and "cost_per_second" in agent.model_fields_set:
            out.append(
                spec.diagnostic(
                    ("agents", agent_id, "cost_per_hour"),
                    "cost-per-hour-and-second",
                    f"{agent_id!r} gives both cost_per_hour and cost_per_second; they say "
                    "the same thing",
                    "keep one: cost_per_second = cost_per_hour / 3600",
                )
            )
    return out


def _derived_cv_findings(spec: Spec, action_id: str) -> list[Diagnostic]:
    """A cv = time_sd / time outside [MIN_CV, MAX_CV] (0, a fixed time, is fine)."""
    action = spec.model.actions[action_id]
    if action.time_sd is None or action.cv is not None or action.time <= 0:
        return []
    cv = action.time_sd / action.time
    if cv == 0 or MIN_CV <= cv <= MAX_CV:
        return []
    return [
        spec.diagnostic(
            ("actions", action_id, "time_sd"),
            "cv-range",
            f"{action_id!r}: time_sd / time = {cv:.3g} is outside the cv range "
            f"[{MIN_CV:g}, {MAX_CV:g}] a time may have",
            "check the units of time and time_sd (both in seconds), or give time_sd: 0 "
            "for a fixed time",
        )
    ]


def _action_findings(spec: Spec) -> list[Diagnostic]:
    out = []
    model = spec.model
    for action_id, action in model.actions.items():
        path = ("actions", action_id)
        if action.cv is not None and action.time_sd is not None:
            out.append(
                spec.diagnostic(
                    (*path, "cv"),
                    "cv-and-time-sd",
                    f"{action_id!r} gives both cv and time_sd; they say the same thing",
                    "keep one: cv = time_sd / time",
                )
            )
        out += _derived_cv_findings(spec, action_id)
        if action.success < 1 and not action.detection:
            out.append(
                spec.diagnostic(
                    (*path, "success"),
                    "success-not-detection",
                    f"{action_id!r} has success {action.success:g} but is not a detection action",
                    "only detection actions carry r < 1 (their success is observable): "
                    "add  detection: true  or set  success: 1",
                )
            )
        if (
            action.rework_cost_per_second or action.rework_cost_per_failure
        ) and not action.detection:
            out.append(
                spec.diagnostic(
                    path,
                    "rework-not-detection",
                    f"{action_id!r} declares a rework cost but is not a detection action",
                    "rework costs belong on the detection action that ends the sub-plan",
                )
            )
        if action.kind != "manipulation" and action.detection:
            out.append(
                spec.diagnostic(
                    (*path, "detection"),
                    "detection-kind",
                    f"the {action.kind} action {action_id!r} cannot be a detection action",
                    "only manipulation actions are detection actions",
                )
            )
        if action.bonded_to is not None:
            agent = model.agents.get(action.bonded_to)
            if agent is None or agent.type != "human":
                out.append(
                    spec.diagnostic(
                        (*path, "bonded_to"),
                        "bonded-not-human",
                        f"bonded_to names {action.bonded_to!r}, which is "
                        + ("not defined" if agent is None else "not a human agent"),
                        "bonded_to names the person the robot action depends on",
                    )
                )
    return out


def _strategy_findings(spec: Spec) -> list[Diagnostic]:
    """Per strategy effect: a change that changes nothing or conflicts, and undefined actions."""
    out = []
    model = spec.model
    for name, strategy in model.strategies.items():
        for index, effect in enumerate(strategy.effects):
            path = ("strategies", name, "effects", index)
            if isinstance(effect, ChangeEffect):
                out += _change_findings(spec, path, effect)
            for key, action_id in _effect_targets(effect):
                if action_id not in model.actions:
                    out.append(
                        spec.diagnostic(
                            (*path, key),
                            "ref-action",
                            f"action {action_id!r} is not defined",
                            undefined_action_hint(action_id, model.actions),
                        )
                    )
    return out


def _effect_targets(effect: Effect) -> list[tuple[str, str]]:
    """The (key, action id) pairs an effect refers to."""
    if isinstance(effect, ChangeEffect):
        return [("change", effect.change)]
    if isinstance(effect, InsertEffect):
        return [("insert", effect.insert), ("after", effect.after)]
    if isinstance(effect, RemoveEffect):
        return [("remove", effect.remove)]
    if isinstance(effect, ReplaceEffect):
        return [("replace", effect.replace), ("with", effect.with_)]
    return []


def _change_findings(spec: Spec, path: KeyPath, effect: ChangeEffect) -> list[Diagnostic]:
    """Empty changes, a time both set and adjusted, a success < 1 on a non-detection action."""
    out: list[Diagnostic] = []
    if all(
        v is None
        for v in (
            effect.time,
            effect.time_delta,
            effect.time_scale,
            effect.success,
            effect.failure_scale,
        )
    ):
        out.append(
            spec.diagnostic(
                path,
                "effect-empty",
                f"this change of {effect.change!r} changes nothing",
                "add time, time_delta, time_scale, success or failure_scale",
            )
        )
    if effect.time is not None and (effect.time_delta is not None or effect.time_scale is not None):
        out.append(
            spec.diagnostic(
                path,
                "effect-conflict",
                "time sets the time; time_delta and time_scale adjust it: use one or the other",
                "keep either time, or time_scale/time_delta",
            )
        )
    target = spec.model.actions.get(effect.change)
    if (
        target is not None
        and effect.success is not None
        and effect.success < 1
        and not target.detection
    ):
        out.append(
            spec.diagnostic(
                (*path, "success"),
                "success-not-detection",
                f"{effect.change!r} is not a detection action; its success stays 1",
                "make it a detection action, or drop success from this effect",
            )
        )
    return out


def spec_findings(spec: Spec) -> list[Diagnostic]:
    """Findings that need no plan structure (ids, kinds, references), sorted by position."""
    findings = (
        _id_findings(spec)
        + _agent_findings(spec)
        + _action_findings(spec)
        + _strategy_findings(spec)
    )
    return sort_findings(findings)


def sort_findings(findings: list[Diagnostic]) -> list[Diagnostic]:
    """One finding per place and message, in file order."""
    unique = {(d.line, d.column, d.code, d.message): d for d in findings}
    return sorted(unique.values(), key=lambda d: (d.line, d.column, d.code))
