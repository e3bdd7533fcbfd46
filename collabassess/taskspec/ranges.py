"""The inputs of a spec given as ranges (``{value, low, high[, distribution]}``).

Kept apart from the uncertainty engine (``collabassess.engine.inputs``, which
re-exports these names) so that a command that only mentions the ranges, such
as a sweep's note suggesting ``--input-draws``, loads none of that engine.
"""

from __future__ import annotations

from dataclasses import dataclass

from pydantic import BaseModel

from collabassess.taskspec.models import RANGE_SUFFIX, InputRange, SpecModel, ranged_fields

__all__ = ["RangedInput", "ranged_inputs"]

#: The collections of the spec whose entries may hold ranged inputs.
_COLLECTIONS = ("agents", "actions", "strategies")


@dataclass(frozen=True)
class RangedInput:
    """One input given as a range, at ``path`` (e.g. ``("actions", "Inspect", "success")``)."""

    path: tuple[str | int, ...]
    range: InputRange

    @property
    def name(self) -> str:
        """The input's key path: ``actions.Inspect.success``, ``strategies.S.effects[0].time``."""
        return "".join(f"[{p}]" if isinstance(p, int) else f".{p}" for p in self.path)[1:]


def _ranged_in(entry: BaseModel, path: tuple[str | int, ...]) -> list[RangedInput]:
    """The ranged inputs of one spec entry (and of a strategy's change effects)."""
    found = [
        RangedInput((*path, f), r)
        for f in ranged_fields(type(entry))
        if (r := getattr(entry, f + RANGE_SUFFIX)) is not None
    ]
    for index, effect in enumerate(getattr(entry, "effects", [])):
        found += _ranged_in(effect, (*path, "effects", index))
    return found


def ranged_inputs(model: SpecModel) -> list[RangedInput]:
    """Every input of ``model`` given as a range, in spec order.

    Examples
    --------
    >>> from collabassess.api import load
    >>> from collabassess.resources import bundled_spec_path
    >>> ranged_inputs(load(bundled_spec_path()).model)
    []
    """
    found = []
    for collection in _COLLECTIONS:
        for key, entry in getattr(model, collection).items():
            found += _ranged_in(entry, (collection, key))
    if model.economics is not None:
        found += _ranged_in(model.economics, ("economics",))
    return found
