"""The one finding type shared by every check, loader and renderer."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from enum import StrEnum
from typing import Any

KeyPath = tuple[str | int, ...]


class Severity(StrEnum):
    ERROR = "error"
    WARNING = "warning"


@dataclass(frozen=True)
class Diagnostic:
    """A located finding about a user's file.

    ``line`` and ``column`` are 1-based; 0 means "the whole file".
    ``code`` is stable across versions so that CI scripts may filter on it.
    """

    file: str
    line: int
    column: int
    path: KeyPath
    code: str
    message: str
    hint: str = ""
    severity: Severity = Severity.ERROR

    @property
    def dotted_path(self) -> str:
        return format_path(self.path)

    def to_dict(self) -> dict[str, Any]:
        return {
            "file": self.file,
            "line": self.line,
            "column": self.column,
            "path": self.dotted_path,
            "severity": self.severity.value,
            "code": self.code,
            "message": self.message,
            "hint": self.hint,
        }

    def render(self) -> str:
        where = f"{self.file}:{self.line}:{self.column}"
        key = f" {self.dotted_path}:" if self.path else ""
        text = f"{where}:{key} {self.severity.value}[{self.code}]: {self.message}"
        if self.hint:
            text += f"\n    hint: {self.hint}"
        return text


def format_path(path: KeyPath) -> str:
    out = ""
    for part in path:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out


class CollabassessError(Exception):
    """Base of every error the library raises on purpose."""


class InputError(CollabassessError):
    """The input cannot be used; carries the located diagnostics."""

    def __init__(self, diagnostics: Sequence[Diagnostic]):
        self.diagnostics = list(diagnostics)
        super().__init__("\n".join(d.render() for d in self.diagnostics))


class SpecInvalid(InputError):
    """The file was read, but the spec has findings (validation errors)."""


class SpecUnusable(InputError):
    """The file could not be read as a YAML mapping at all."""


def has_errors(diagnostics: Iterable[Diagnostic]) -> bool:
    return any(d.severity is Severity.ERROR for d in diagnostics)
