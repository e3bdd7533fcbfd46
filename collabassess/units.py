"""Unit constants shared by the model, the data path and the renderers."""

import math
import re

from collabassess.exception import ParameterError

__all__ = ["COLUMN_UNITS", "DURATION_UNITS", "SECONDS_PER_HOUR", "parse_duration", "with_unit"]

#: APR is in products per second; reports also give products per hour.
SECONDS_PER_HOUR = 3600.0

#: Units of the columns collabassess writes (a response column in a plot is labelled with it).
COLUMN_UNITS = {
    "apr": "1/s",
    "apr_per_hour": "1/h",
    "throughput": "1/s",
    "time": "s",
    "total_time": "s",
    "teaching_time": "s",
    "cash_flow_per_second": "currency/s",
}


def with_unit(column: str) -> str:
    """``apr (1/s)``; the column alone when its unit is not known."""
    unit = COLUMN_UNITS.get(column)
    return f"{column} ({unit})" if unit else column


#: Suffixes of a duration and their length in seconds.
DURATION_UNITS = {"s": 1.0, "min": 60.0, "h": 3600.0}
_DURATION = re.compile(r"^\s*([0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?)\s*(s|min|h)?\s*$")


def parse_duration(text: str) -> float:
    """Seconds in ``8h``, ``90min``, ``45s`` or a bare number of seconds.

    Raises
    ------
    ParameterError
        (a ValueError) Not a number with an optional ``s``, ``min`` or ``h``
        suffix, or not finite and > 0.
    """
    match = _DURATION.match(text)
    if match is None:
        raise ParameterError(
            f"{text!r} is not a duration: give a number with s, min or h (8h, 90min, 3600s)"
        )
    seconds = float(match.group(1)) * DURATION_UNITS[match.group(2) or "s"]
    if not (math.isfinite(seconds) and seconds > 0):
        raise ParameterError(f"{text!r}: a duration must be finite and > 0")
    return seconds
