"""Reading user CSV files with located errors (file, row, column)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from collabassess.diagnostics import Diagnostic, InputError

if TYPE_CHECKING:
    import pandas as pd

#: Column added to every loaded table: the 1-based line of the row in its file.
LINE = "__line__"


class DataError(InputError):
    """A CSV that cannot be used; every diagnostic names file, row (line) and column."""


def data_error(file: str, line: int, column: str | None, code: str, message: str,
               hint: str = "") -> DataError:
    path: tuple[str, ...] = (column,) if column else ()
    return DataError([Diagnostic(file, line, 0, path, code, message, hint)])


def read_table(path: str | Path, required: Sequence[str] = ()) -> pd.DataFrame:
    """Read a CSV as text columns, with the source line of each row in ``__line__``."""
    import pandas as pd

    name = str(path)
    try:
        frame = pd.read_csv(path, dtype=str, keep_default_na=False, skipinitialspace=True,
                            encoding="utf-8")
    except FileNotFoundError:
        raise data_error(name, 0, None, "unreadable", "the file does not exist",
                         "check the path") from None
    except UnicodeDecodeError:
        raise data_error(name, 0, None, "not-utf8", "the file is not UTF-8 text",
                         "save it as UTF-8 CSV") from None
    except pd.errors.EmptyDataError:
        raise data_error(name, 1, None, "empty-file", "the file is empty",
                         "write a header row and one row per observation") from None
    except pd.errors.ParserError as exc:
        raise data_error(name, 0, None, "csv-syntax", f"not valid CSV: {exc}",
                         "every row needs as many fields as the header") from None
    except OSError as exc:
        raise data_error(name, 0, None, "unreadable", f"cannot read the file: {exc}",
                         "check the path and permissions") from None
    frame.columns = [str(c).strip() for c in frame.columns]
    missing = [c for c in required if c not in frame.columns]
    if missing:
        raise data_error(name, 1, missing[0], "missing-column",
                         f"the header has no column {', '.join(repr(m) for m in missing)}",
                         f"columns present: {', '.join(frame.columns)}")
    frame[LINE] = range(2, len(frame) + 2)
    return frame


def apply_where(frame: pd.DataFrame, conditions: Sequence[str], file: str) -> pd.DataFrame:
    """Keep the rows where every ``COL=VALUE`` holds (text equality, or equal numbers)."""
    for condition in conditions:
        column, sep, value = condition.partition("=")
        column, value = column.strip(), value.strip()
        if not sep or not column:
            raise data_error(file, 0, None, "bad-where", f"cannot read --where {condition!r}",
                             "write --where COLUMN=VALUE")
        if column not in frame.columns:
            raise data_error(file, 1, column, "missing-column",
                             f"--where names {column!r}, which is not a column",
                             f"columns: {', '.join(c for c in frame.columns if c != LINE)}")
        frame = frame[frame[column].map(lambda cell, v=value: _same(cell, v))]
    return frame


def _same(cell: str, value: str) -> bool:
    if cell.strip() == value:
        return True
    try:
        return float(cell) == float(value)
    except ValueError:
        return False


def numeric_column(frame: pd.DataFrame, column: str, file: str, *,
                   non_negative: bool = False) -> list[float]:
    """The column as floats; the first bad cell is reported with its line."""
    import math

    values = []
    for cell, line in zip(frame[column], frame[LINE], strict=True):
        try:
            value = float(cell)
        except ValueError:
            raise data_error(file, int(line), column, "not-a-number",
                             f"{cell!r} is not a number", "write a plain number") from None
        if not math.isfinite(value):
            raise data_error(file, int(line), column, "not-finite",
                             f"{cell!r} is not a finite number", "write a finite number")
        if non_negative and value < 0:
            raise data_error(file, int(line), column, "negative",
                             f"{cell!r} is negative", "times are >= 0 s")
        values.append(value)
    return values
