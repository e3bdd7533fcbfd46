"""Two-level factor values as people write them: 1/0, +/-, true/false, on/off, yes/no."""

from __future__ import annotations

_ON = {"1", "+", "true", "on", "yes", "+1", "t", "y"}
_OFF = {"0", "-", "\u2212", "false", "off", "no", "-1", "f", "n"}


def parse_level(value: object) -> bool | None:
    """True for "on", False for "off", None for anything else."""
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
