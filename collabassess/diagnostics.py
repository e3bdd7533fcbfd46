"""The one finding type shared by every check, loader and renderer."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from enum import StrEnum

__all__ = [
    "Diagnostic",
    "KeyPath",
    "Severity",
    "closest_name",
    "format_path",
    "quoted",
    "undefined_action_hint",
]

KeyPath = tuple[str | int, ...]


class Severity(StrEnum):
    """How bad a finding is.

    An error stops the use of the input; a warning does not (``--strict``
    makes it exit 1); an info finding says what was assumed and never changes
    an exit code, not even with ``--strict``.
    """

    ERROR = "error"
    WARNING = "warning"
    INFO = "info"


@dataclass(frozen=True)
class Diagnostic:
    """A located finding about a user's file.

    ``line`` and ``column`` are 1-based; 0 means "the whole file" (or the whole
    line) and is left out when the finding is written.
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
        """The key path written as in the file: ``task_plans.RD.lanes.left[3]``."""
        return format_path(self.path)

    def render(self) -> str:
        """``file:line:col: path: severity[code]: message`` and the hint on the next line.

        A line or column of 0 (the whole file, the whole row) is left out.
        """
        where = (
            self.file
            + (f":{self.line}" if self.line else "")
            + (f":{self.column}" if self.line and self.column else "")
        )
        key = f" {self.dotted_path}:" if self.path else ""
        text = f"{where}:{key} {self.severity.value}[{self.code}]: {self.message}"
        if self.hint:
            text += f"\n    hint: {self.hint}"
        return text


def format_path(path: KeyPath) -> str:
    """``("actions", "GD", "time")`` -> ``actions.GD.time``; list indices in brackets."""
    out = ""
    for part in path:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out


def quoted(value: object) -> str:
    r"""A value as a message shows it: in single quotes as typed, or its repr where that is clearer.

    ``repr`` doubles every backslash, so ``C:\runs`` would read ``'C:\\runs'``
    and not paste back; a printable value without a single quote is shown
    as it is.  A value with a tab, a newline or another unprintable
    character, or with a single quote, is shown by ``repr``, which makes
    those visible.

    Examples
    --------
    >>> print(quoted("C:" + chr(92) + "runs"))
    'C:\runs'
    >>> print(quoted("on"), quoted("a" + chr(9) + "b"), quoted("it's"))
    'on' 'a\tb' "it's"
    """
    text = str(value)
    return f"'{text}'" if text.isprintable() and "'" not in text else repr(text)


def closest_name(name: str, names: Iterable[object]) -> str | None:
    """The one of ``names`` closest to ``name`` (a likely typo), or None.

    Examples
    --------
    >>> closest_name("H_Inspct", ["R_Check", "H_Inspect"]), closest_name("Weld", ["Pick"])
    ('H_Inspect', None)

    Case is the likeliest typo, so a name that differs only in case comes first:

    >>> closest_name("s4", ["S3", "S4", "s3"])
    'S4'
    """
    import difflib

    by_lower: dict[str, str] = {}
    for n in names:
        by_lower.setdefault(str(n).lower(), str(n))
    if name.lower() in by_lower:
        return by_lower[name.lower()]
    found = difflib.get_close_matches(name.lower(), list(by_lower), n=1)
    return by_lower[found[0]] if found else None


def undefined_action_hint(name: str, actions: Iterable[object]) -> str:
    """The hint for an undefined action: the closest defined one, else where to define it.

    Examples
    --------
    >>> undefined_action_hint("Plce", ["Pick", "Place"])
    "did you mean 'Place'?"
    >>> undefined_action_hint("Weld", ["Pick", "Place"])
    'define it under actions'
    """
    found = closest_name(name, actions)
    return f"did you mean {found!r}?" if found else "define it under actions"
