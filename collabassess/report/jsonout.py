"""JSON text of results: one stamped envelope, non-finite numbers as null.

Every JSON document the tool writes opens with the same three keys, put
there by :func:`json_document` alone:

- ``format``: ``"collabassess/<kind>"``, the kind of document (its schema is
  ``collabassess schema <kind>``);
- ``format_version``: an integer raised whenever a key is renamed or
  removed or its meaning changes (adding a key does not raise it);
- ``warnings``: the spec's warnings (the findings of ``validate`` with
  severity warning), an empty list where no spec is read.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable
from typing import Any

from collabassess.diagnostics import Diagnostic
from collabassess.exception import ParameterError

__all__ = [
    "ENVELOPE_KEYS",
    "FORMAT_VERSION",
    "diagnostic_dict",
    "json_document",
    "json_ready",
    "json_text",
    "stamped",
]

#: The version of every output document's keys (see the module docstring).
FORMAT_VERSION = 1

#: The keys :func:`stamped` puts first in every document.
ENVELOPE_KEYS = frozenset({"format", "format_version", "warnings"})


def diagnostic_dict(d: Diagnostic) -> dict[str, Any]:
    """A finding as JSON-ready data (``diagnostics[i]`` of ``validate``, ``warnings[i]``)."""
    return {
        "file": d.file,
        "line": d.line,
        "column": d.column,
        "path": d.dotted_path,
        "severity": d.severity.value,
        "code": d.code,
        "message": d.message,
        "hint": d.hint,
    }


def json_ready(value: Any) -> Any:
    """``value`` with NaN and infinities as None, tuples as lists and keys as text."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {str(k): json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_ready(v) for v in value]
    return value


def json_text(value: Any) -> str:
    """Indented JSON of ``value`` (see :func:`json_ready`), with a final newline."""
    return json.dumps(json_ready(value), indent=2, allow_nan=False) + "\n"


def stamped(kind: str, body: dict[str, Any], warnings: Iterable[Diagnostic] = ()) -> dict[str, Any]:
    """``body`` behind the envelope: ``format``, ``format_version`` and ``warnings`` first.

    Parameters
    ----------
    kind
        The document's kind, e.g. ``"evaluate"`` (one of
        :data:`collabassess.report.schemas.OUTPUT_KINDS`).
    body
        The document's own keys.
    warnings
        The spec's warnings to list (none where no spec is read).

    Examples
    --------
    >>> stamped("ttest", {"p": 0.5})
    {'format': 'collabassess/ttest', 'format_version': 1, 'warnings': [], 'p': 0.5}
    """
    clash = ENVELOPE_KEYS & set(body)
    if clash:
        raise ParameterError(
            f"a document's own keys cannot be {sorted(clash)}: the envelope's", parameter="body"
        )
    envelope: dict[str, Any] = {
        "format": f"collabassess/{kind}",
        "format_version": FORMAT_VERSION,
        "warnings": [diagnostic_dict(w) for w in warnings],
    }
    return envelope | body


def json_document(kind: str, body: dict[str, Any], warnings: Iterable[Diagnostic] = ()) -> str:
    """The JSON text of a stamped document (see :func:`stamped`)."""
    return json_text(stamped(kind, body, warnings))
