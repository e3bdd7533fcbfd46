"""Two-level factor values as people write them, and variants as people read them.

Levels may be written 1/0, +/-, true/false, on/off, yes/no (any case).
"""

from __future__ import annotations

from collections.abc import Mapping

from collabassess.exception import ParameterError

__all__ = [
    "level_word",
    "parse_level",
    "parse_variant_text",
    "strategies_label",
    "strategies_on",
    "variant_label",
    "variant_words",
]

_ON = {"1", "+", "true", "on", "yes", "+1", "t", "y"}
_OFF = {"0", "-", "\u2212", "false", "off", "no", "-1", "f", "n"}


def parse_level(value: object) -> bool | None:
    """True for "on", False for "off", None for anything else.

    Examples
    --------
    >>> parse_level("on"), parse_level("-"), parse_level("1.0"), parse_level("maybe")
    (True, False, True, None)
    """
    if isinstance(value, bool):
        return value
    text = str(value).strip().lower()
    if text.endswith(".0"):
        text = text[:-2]
    if text in _ON:
        return True
    if text in _OFF:
        return False
    return None


def level_word(on: bool) -> str:
    """``"on"`` or ``"off"``."""
    return "on" if on else "off"


def variant_words(variant: Mapping[str, bool], sep: str = ",") -> str:
    """``{"SA": True, "SB": False}`` -> ``SA=on,SB=off``.

    Examples
    --------
    >>> variant_words({"SA": True, "SB": False})
    'SA=on,SB=off'
    """
    return sep.join(f"{f}={level_word(v)}" for f, v in variant.items())


def strategies_on(variant: Mapping[str, bool]) -> list[str]:
    """The factors that are on, in the variant's order."""
    return [f for f, v in variant.items() if v]


def strategies_label(variant: Mapping[str, bool], sep: str = ",") -> str:
    """The strategies on, as tables show them: ``none`` (all factors off), ``-`` (no factors).

    Examples
    --------
    >>> strategies_label({"SA": True, "SB": True}), strategies_label({"SA": False})
    ('SA,SB', 'none')
    >>> strategies_label({})
    '-'
    """
    return sep.join(strategies_on(variant)) or ("none" if variant else "-")


def variant_label(task_plan: str, variant: Mapping[str, bool]) -> str:
    """``RD-T1[SA,SC]``; ``RD-T1[none]`` when every factor is off; the plan alone without factors.

    Examples
    --------
    >>> variant_label("RD-T1", {"SA": True, "SB": False}), variant_label("P", {})
    ('RD-T1[SA]', 'P')
    """
    if not variant:
        return task_plan
    return f"{task_plan}[{','.join(strategies_on(variant)) or 'none'}]"


def parse_variant_text(text: str) -> dict[str, bool]:
    """``SA=on,SB=off`` -> ``{"SA": True, "SB": False}``; ValueError with the fix.

    Examples
    --------
    >>> parse_variant_text("SA=on, SB=0")
    {'SA': True, 'SB': False}
    """
    out: dict[str, bool] = {}
    for part in filter(None, (p.strip() for p in text.split(","))):
        name, sep, value = part.partition("=")
        level = parse_level(value) if sep else None
        if level is None:
            raise ParameterError(f"cannot read {part!r}: write FACTOR=on or FACTOR=off")
        out[name.strip()] = level
    return out
