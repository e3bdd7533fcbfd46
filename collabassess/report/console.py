"""The rich console the text tables are drawn on: a width, colour or none."""

from __future__ import annotations

import io
from dataclasses import dataclass
from typing import Any

__all__ = ["DEFAULT_WIDTH", "TableStyle", "print_titled", "table_console"]

#: Width of the text tables written to a file (or when nobody says otherwise).
DEFAULT_WIDTH = 120


@dataclass(frozen=True)
class TableStyle:
    """How wide the tables may be (columns) and whether headers and titles are bold."""

    width: int = DEFAULT_WIDTH
    colour: bool = False


def table_console(style: TableStyle) -> Any:
    """A rich Console recording into a string (read it with ``.file.getvalue()``)."""
    from rich.console import Console

    return Console(
        file=io.StringIO(),
        width=style.width,
        color_system="standard" if style.colour else None,
        force_terminal=style.colour,
        no_color=not style.colour,
        highlight=False,
        # Labels such as kitting[none] are data, not markup: rich would drop "[none]".
        markup=False,
    )


def print_titled(console: Any, title: str, table: Any) -> None:
    """``table`` under ``title`` on a line of its own, wrapped only at the console's width.

    A rich table's own title is wrapped to the table's width, which cuts the
    title of a narrow table mid-phrase.
    """
    from rich.text import Text

    console.print(Text(title))
    console.print(table)
