"""Structural checks of every task plan, per distinct set of structural strategies.

A spec with k factors has 2^k variants, but only the strategies that insert,
remove or replace actions change a plan's shape.  The shape is built and
reduced once per distinct set of those; information bounds (a time that a
change makes negative or zero, a failure probability above 1) are checked
per action over the few factors that touch it.  So checking never costs a
sweep: a spec whose 20 factors only change information has one structure.
"""

from __future__ import annotations

import functools
import itertools
from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from collabassess.diagnostics import Diagnostic
from collabassess.exception import StructureError
from collabassess.levels import variant_words
from collabassess.plan.information import factors_touching, variant_information
from collabassess.plan.pattern import derive_pattern
from collabassess.plan.reduce import Reduction, reduce_structure
from collabassess.plan.structure import PlanStructure
from collabassess.plan.variants import (
    ResolvedPlan,
    build_structure,
    resolve_plan,
    structural_strategies,
)
from collabassess.taskspec.spec import Spec

__all__ = [
    "StructureVariant",
    "check_lanes_end",
    "checked_structure",
    "level_rows",
    "may_fail",
    "plan_findings",
    "structure_variants",
]


@dataclass(frozen=True)
class StructureVariant:
    """One distinct shape of a task plan: the structural factors on, and its reduction."""

    resolved: ResolvedPlan
    levels: dict[str, bool]  # structural factors -> on/off
    enabled: tuple[str, ...]  # structural strategies applied (apply + factors on)
    structure: PlanStructure
    reduction: Reduction
    pattern: str


def structure_variants(spec: Spec, resolved: ResolvedPlan) -> Iterator[StructureVariant]:
    """Every distinct structure of a resolved plan, structural factors "off" first.

    Raises
    ------
    StructureError
        The first structure that cannot be built or reduced (located by key path).
    """
    model = spec.model
    structural = structural_strategies(model, resolved.strategy_order)
    applied = tuple(s for s in structural if s in resolved.applied)
    factors = [f for f in resolved.factors if f in structural]
    for combo in itertools.product((False, True), repeat=len(factors)):
        enabled = applied + tuple(f for f, on in zip(factors, combo, strict=True) if on)
        structure, reduction = checked_structure(spec, resolved, enabled)
        yield StructureVariant(
            resolved,
            dict(zip(factors, combo, strict=True)),
            enabled,
            structure,
            reduction,
            derive_pattern(model, resolved, structure),
        )


def checked_structure(
    spec: Spec, resolved: ResolvedPlan, enabled: tuple[str, ...]
) -> tuple[PlanStructure, Reduction]:
    """The structure with the structural strategies ``enabled``, checked and reduced.

    The check and the evaluation of a spec both need each structure's
    reduction; it is computed once (see :func:`_reduced`).

    Raises
    ------
    StructureError
        A lane ending with a detection action, or a structure that cannot be
        reduced (located under ``task_plans.<plan>``).
    """
    model = spec.model
    structure = build_structure(model, resolved, enabled)
    check_lanes_end(spec, resolved, structure, enabled)
    detections = tuple(a for a in structure.actions() if model.actions[a].detection)
    try:
        return structure, _reduced(structure, detections)
    except StructureError as exc:
        raise StructureError(
            ("task_plans", resolved.plan_id, *exc.path), exc.code, exc.message, exc.hint
        ) from None


@functools.lru_cache(maxsize=64)
def _reduced(structure: PlanStructure, detections: tuple[str, ...]) -> Reduction:
    """The reduction of a structure whose detection actions are ``detections``.

    A reduction depends on nothing else, so it is kept for the next caller
    (nobody changes one: its graph is only read).
    """
    detection = frozenset(detections)
    return reduce_structure(structure, detection.__contains__)


def check_lanes_end(
    spec: Spec, resolved: ResolvedPlan, structure: PlanStructure, enabled: tuple[str, ...]
) -> None:
    """Raise ``detection-last`` when a lane ends with a detection action nothing follows.

    A lane may end at a joint check, or at a check in a coordination product,
    while another lane carries on after it: its outcome decides what that lane
    does next.
    """
    for lane, sequence in structure.lanes:
        last = sequence[-1]
        if spec.model.actions[last].detection and not _followed(structure, last):
            path = (
                ("task_plans", resolved.plan_id, "sequence")
                if resolved.plan.sequence is not None
                else ("task_plans", resolved.plan_id, "lanes", lane)
            )
            by = f" (after strategies {', '.join(enabled)})" if enabled else ""
            # A single sequence has no lane names of its own: say "the sequence".
            where = "the sequence" if resolved.plan.sequence is not None else f"lane {lane!r}"
            raise StructureError(
                (*path, len(sequence) - 1) if not enabled else path,
                "detection-last",
                f"{where} ends with the detection action {last!r}{by}",
                "a plan's last action must not be a detection action: its "
                "outcome could not change what happens next",
            )


def _followed(structure: PlanStructure, action: str) -> bool:
    """Whether an action comes after ``action`` in some lane, or after its product.

    The members of a coordination product finish together, so an action after
    any member follows them all.
    """
    together = {action}.union(*(g for g in structure.coordination if action in g))
    return any(
        sequence.index(member) < len(sequence) - 1
        for _, sequence in structure.lanes
        for member in together
        if member in sequence
    )


def level_rows(
    resolved: ResolvedPlan, free: Sequence[str], fixed: dict[str, bool]
) -> NDArray[np.bool_]:
    """Every on/off combination of ``free``; ``fixed`` as given; other factors off.

    One row per combination, one column per factor of ``resolved``.
    """
    rows = np.zeros((1 << len(free), len(resolved.factors)), dtype=bool)
    column = {f: i for i, f in enumerate(resolved.factors)}
    for name, on in fixed.items():
        rows[:, column[name]] = on
    for bit, name in enumerate(free):
        rows[:, column[name]] = (np.arange(1 << len(free)) >> (len(free) - 1 - bit)) & 1
    return rows


def _information_bounds(spec: Spec, shape: StructureVariant) -> None:
    """Raise the first information finding of any variant that has this shape."""
    model, resolved = spec.model, shape.resolved
    free_of = {
        a: tuple(f for f in factors_touching(model, resolved, [a]) if f not in shape.levels)
        for a in [*shape.structure.actions(), resolved.setup, resolved.troubleshooting]
    }
    try:
        can_be_zero = _zero_times_together(spec, shape, free_of)
    except StructureError:
        can_be_zero = _zero_times_in_order(spec, shape, free_of)  # raises the first, in order
    for label, action in (("setup", resolved.setup), ("troubleshooting", resolved.troubleshooting)):
        if can_be_zero[action]:
            raise StructureError(
                ("actions", action, "time"),
                "time-zero",
                f"a strategy sets the {label} time to 0 s",
                "keep it > 0",
            )
    for j, segment in enumerate(shape.reduction.segments):
        if all(can_be_zero[a] for a in segment.actions):
            _zero_subplan(spec, shape, j, free_of)


def _zero_times_together(
    spec: Spec, shape: StructureVariant, free_of: dict[str, tuple[str, ...]]
) -> dict[str, bool]:
    """Whether some variant gives each action a zero time, in batches (see :func:`_batches`).

    Raises
    ------
    StructureError
        Some finding, not necessarily the first: the caller then asks
        :func:`_zero_times_in_order`, which names the first.
    """
    can_be_zero: dict[str, bool] = {}
    for actions, times, _ in _batches(spec, shape, free_of):
        stacked = np.stack([times[a] for a in actions])
        can_be_zero.update(dict.fromkeys(actions, False))
        can_be_zero.update((actions[i], True) for i in np.flatnonzero(np.any(stacked <= 0, axis=1)))
    return can_be_zero


def _batches(
    spec: Spec, shape: StructureVariant, free_of: dict[str, tuple[str, ...]]
) -> Iterator[tuple[list[str], dict[str, NDArray[np.float64]], dict[str, NDArray[np.float64]]]]:
    """The information of the actions, one batch per set of free factors.

    Actions with the same free factors share their variant rows and are
    computed together: an action's information depends on its own changes only.
    """
    by_free: dict[tuple[str, ...], list[str]] = {}
    for action, free in free_of.items():
        by_free.setdefault(free, []).append(action)
    for free, actions in by_free.items():
        rows = level_rows(shape.resolved, free, shape.levels)
        times, succ = variant_information(
            spec.model, shape.resolved, actions, rows, with_setup=False
        )
        yield actions, times, succ


def _zero_times_in_order(
    spec: Spec, shape: StructureVariant, free_of: dict[str, tuple[str, ...]]
) -> dict[str, bool]:
    """As :func:`_zero_times_together`, one action at a time: the first finding is raised."""
    model, resolved = spec.model, shape.resolved
    can_be_zero: dict[str, bool] = {}
    for action, free in free_of.items():
        rows = level_rows(resolved, free, shape.levels)
        times, _ = variant_information(
            model,
            resolved,
            [action],
            rows,
            with_setup=action in (resolved.setup, resolved.troubleshooting),
        )
        can_be_zero[action] = bool(np.any(times[action] <= 0))
    return can_be_zero


def may_fail(spec: Spec, shape: StructureVariant, actions: Sequence[str]) -> set[str]:
    """Those of ``actions`` to which some variant with this shape gives a success below 1.

    The variants differ only in the factors whose change effects touch an
    action (the structural ones are fixed by the shape), so those are all
    that is enumerated, as for the information bounds.
    """
    model, resolved = spec.model, shape.resolved
    free_of = {
        a: tuple(f for f in factors_touching(model, resolved, [a]) if f not in shape.levels)
        for a in actions
    }
    failing: set[str] = set()
    for batch, _, succ in _batches(spec, shape, free_of):
        stacked = np.stack([succ[a] for a in batch])
        failing.update(batch[i] for i in np.flatnonzero(np.any(stacked < 1, axis=1)))
    return failing


def _zero_subplan(
    spec: Spec, shape: StructureVariant, j: int, free_of: dict[str, tuple[str, ...]]
) -> None:
    resolved = shape.resolved
    segment = shape.reduction.segments[j]
    free = tuple(dict.fromkeys(f for a in segment.actions for f in free_of[a]))
    rows = level_rows(resolved, free, shape.levels)
    times, _ = variant_information(spec.model, resolved, segment.actions, rows, with_setup=False)
    stacked = np.stack([times[a] for a in segment.actions], axis=1)
    zero = np.flatnonzero(segment.time(stacked) <= 0)
    if zero.size:
        row = rows[zero[0]]
        words = ""
        if resolved.factors:
            words = " in variant " + variant_words(
                dict(zip(resolved.factors, map(bool, row), strict=True))
            )
        raise StructureError(
            ("task_plans", resolved.plan_id),
            "subplan-zero-time",
            f"sub-plan SP{j + 1} ({', '.join(segment.actions)}) takes 0 s" + words,
            "its CTMC state would leave at an infinite rate: give one of its actions a time > 0",
        )


def _pattern_finding(spec: Spec, resolved: ResolvedPlan, patterns: set[str]) -> list[Diagnostic]:
    declared = resolved.plan.pattern
    derived = sorted(patterns)
    if declared is None or derived == [declared]:
        return []
    return [
        spec.diagnostic(
            ("task_plans", resolved.plan_id, "pattern"),
            "pattern-mismatch",
            f"declared pattern {declared!r}, but the plan is {' / '.join(derived)}",
            "the pattern is derived from who performs the actions: fix the lanes, "
            "bonded_to, or the declaration",
        )
    ]


def plan_findings(
    spec: Spec, shapes: list[tuple[ResolvedPlan, list[StructureVariant]]] | None = None
) -> list[Diagnostic]:
    """Structural findings of every task plan: the first error of each plan, and the patterns.

    Checks, per distinct structure: lanes that end with a detection action,
    cycles between lanes, empty sub-plans, and information bounds of every
    variant with that structure (negative or zero times, failure above 1).
    Each plan without an error has its structures appended to ``shapes``
    (so the warnings need not build and reduce them again).
    """
    out: list[Diagnostic] = []
    for plan_id in spec.model.task_plans:
        try:
            resolved = resolve_plan(spec.model, plan_id)
            patterns = set()
            structures = []
            for shape in structure_variants(spec, resolved):
                _information_bounds(spec, shape)
                patterns.add(shape.pattern)
                structures.append(shape)
        except StructureError as exc:
            out.append(spec.diagnostic(exc.path, exc.code, exc.message, exc.hint))
            continue
        if shapes is not None:
            shapes.append((resolved, structures))
        out += _pattern_finding(spec, resolved, patterns)
    return out
