"""Writing results: stdout, or a file written atomically and never overwritten silently."""

from __future__ import annotations

import os
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

from collabassess.diagnostics import CollabassessError


class OutputExists(CollabassessError):
    """The output file exists and --force was not given."""


def write_atomic(path: Path, text: str, *, force: bool) -> None:
    """Write via a temporary file in the same folder and rename it into place."""
    if path.exists() and not force:
        raise OutputExists(f"{path} exists; pass --force to overwrite it")
    if path.is_dir():
        raise OutputExists(f"{path} is a folder; name a file")
    folder = path.parent if str(path.parent) else Path(".")
    folder.mkdir(parents=True, exist_ok=True)
    fd, temp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=folder)
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as handle:
            handle.write(text)
        os.replace(temp, path)
    except BaseException:
        Path(temp).unlink(missing_ok=True)
        raise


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
