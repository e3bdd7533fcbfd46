"""Lanes and coordination products of a task-plan variant, and structural strategy effects."""

from __future__ import annotations

import itertools
from dataclasses import dataclass

from collabassess.diagnostics import KeyPath
from collabassess.exception import StructureError

__all__ = ["PlanStructure", "StructureError", "insert_action", "remove_action", "replace_action"]


@dataclass(frozen=True)
class PlanStructure:
    """The shape of one task-plan variant.

    ``lanes`` maps each executor (a manipulator, or an agent) to its ordered
    manipulation actions; an action id found in several lanes is a joint action.
    ``coordination`` lists the coordination products (synchronisation barriers).
    """

    lanes: tuple[tuple[str, tuple[str, ...]], ...]
    coordination: tuple[tuple[str, ...], ...]

    @property
    def lane_names(self) -> tuple[str, ...]:
        """The lanes' executors, in order."""
        return tuple(name for name, _ in self.lanes)

    def actions(self) -> list[str]:
        """Every action of the variant once, in order of first appearance."""
        return list(dict.fromkeys(itertools.chain.from_iterable(seq for _, seq in self.lanes)))

    def lanes_of(self, action: str) -> list[str]:
        """The lanes that hold ``action`` (several for a joint action)."""
        return [name for name, sequence in self.lanes if action in sequence]


def _replace_lanes(
    structure: PlanStructure, lanes: dict[str, list[str]], coordination: list[list[str]]
) -> PlanStructure:
    return PlanStructure(
        lanes=tuple((name, tuple(seq)) for name, seq in lanes.items()),
        coordination=tuple(tuple(group) for group in coordination if len(group) >= 2),
    )


def insert_action(
    structure: PlanStructure, action: str, after: str, lane: str | None, path: KeyPath
) -> PlanStructure:
    """``insert`` effect: put ``action`` right after ``after`` (in ``lane`` for a joint action)."""
    lanes = {name: list(seq) for name, seq in structure.lanes}
    holders = [name for name, seq in lanes.items() if after in seq]
    if not holders:
        raise StructureError(
            (*path, "after"),
            "effect-target",
            f"cannot insert {action!r} after {after!r}: {after!r} is not in "
            "this task plan's variant",
            "name an action of the plan (or one an earlier strategy inserts)",
        )
    if lane is not None:
        if lane not in lanes:
            raise StructureError(
                (*path, "lane"),
                "effect-lane",
                f"lane {lane!r} does not exist; lanes are {', '.join(lanes)}",
                "name one of the plan's lanes",
            )
        if lane not in holders:
            raise StructureError(
                (*path, "lane"),
                "effect-lane",
                f"{after!r} is not in lane {lane!r}",
                f"{after!r} is in {', '.join(holders)}",
            )
        holders = [lane]
    elif len(holders) > 1:
        raise StructureError(
            (*path, "after"),
            "effect-lane",
            f"{after!r} is a joint action of lanes {', '.join(holders)}; "
            "say in which lane to insert",
            "add  lane: <one of them>",
        )
    for name in holders:
        sequence = lanes[name]
        if action in sequence:
            raise StructureError(
                (*path, "insert"),
                "effect-duplicate",
                f"{action!r} is already in lane {name!r}",
                "an action appears at most once per lane",
            )
        sequence.insert(sequence.index(after) + 1, action)
    return _replace_lanes(structure, lanes, [list(g) for g in structure.coordination])


def remove_action(structure: PlanStructure, action: str, path: KeyPath) -> PlanStructure:
    """``remove`` effect: take ``action`` out of every lane and coordination product."""
    lanes = {name: [a for a in seq if a != action] for name, seq in structure.lanes}
    if all(action not in seq for _, seq in structure.lanes):
        raise StructureError(
            (*path, "remove"),
            "effect-target",
            f"cannot remove {action!r}: it is not in this task plan's variant",
            "name an action of the plan",
        )
    for name, sequence in lanes.items():
        if not sequence:
            raise StructureError(
                (*path, "remove"),
                "lane-empty",
                f"removing {action!r} leaves lane {name!r} empty",
                "a lane needs at least one action",
            )
    coordination = [[a for a in group if a != action] for group in structure.coordination]
    return _replace_lanes(structure, lanes, coordination)


def replace_action(structure: PlanStructure, old: str, new: str, path: KeyPath) -> PlanStructure:
    """``replace`` effect: ``new`` takes ``old``'s place in lanes and coordination products."""
    if all(old not in seq for _, seq in structure.lanes):
        raise StructureError(
            (*path, "replace"),
            "effect-target",
            f"cannot replace {old!r}: it is not in this task plan's variant",
            "name an action of the plan",
        )
    if any(new in seq for _, seq in structure.lanes):
        raise StructureError(
            (*path, "with"),
            "effect-duplicate",
            f"{new!r} is already in the plan",
            "replace with a new action",
        )
    lanes = {name: [new if a == old else a for a in seq] for name, seq in structure.lanes}
    coordination = [[new if a == old else a for a in group] for group in structure.coordination]
    return _replace_lanes(structure, lanes, coordination)
