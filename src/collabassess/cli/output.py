"""Writing results: stdout, or a file written atomically and never overwritten silently."""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from collabassess.fileio import OutputExists, write_atomic

__all__ = ["OutputExists", "emit", "emit_result", "write_atomic"]


def emit(text: str, output: Path | None, *, force: bool) -> None:
    if output is None:
        sys.stdout.write(text)
    else:
        write_atomic(output, text, force=force)


def emit_result(result: Any, as_json: bool, text: Callable[[Any], str], output: Path | None,
                *, force: bool) -> None:
    """Write a result with a ``to_dict`` as JSON, or through its text renderer."""
    from collabassess.report.analysis import clean_json

    emit(clean_json(result.to_dict()) if as_json else text(result), output, force=force)
