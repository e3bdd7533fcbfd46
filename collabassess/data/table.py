"""Reading user CSV files with located errors (file, row, column)."""

from __future__ import annotations

import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from collabassess.diagnostics import Diagnostic, Severity, closest_name, quoted
from collabassess.exception import DataError, ParameterTypeError

if TYPE_CHECKING:
    import pandas as pd

__all__ = [
    "LINE",
    "MAX_MAGNITUDE",
    "MIN_MAGNITUDE",
    "CsvSource",
    "CsvText",
    "DataError",
    "apply_where",
    "data_error",
    "data_finding",
    "numeric_column",
    "read_table",
    "refuse_short_rows",
    "source_of",
]

#: Values of a numeric column beyond this magnitude are refused (their squares overflow).
MAX_MAGNITUDE = 1e150
#: ... and below which (other than 0) their squares underflow, so a column would look constant.
MIN_MAGNITUDE = 1e-150
#: Column added to every loaded table: the 1-based line of the row in its file.
LINE = "__line__"


@dataclass(frozen=True)
class CsvText:
    """CSV content held in memory, with the name findings and outputs give it."""

    name: str
    text: str


@dataclass(frozen=True)
class CsvSource:
    """A CSV file's name and header, so that findings can give the column's number."""

    name: str
    header: tuple[str, ...]

    def __str__(self) -> str:
        return self.name

    def column_number(self, column: str | None) -> int:
        """1-based number of ``column`` in the header; 0 when it is not there."""
        return self.header.index(column) + 1 if column in self.header else 0


def data_error(
    file: str | CsvSource, line: int, column: str | None, code: str, message: str, hint: str = ""
) -> DataError:
    """A located finding: file, line (1-based, 1 = header), column (1-based) and its name."""
    return DataError([data_finding(file, line, column, code, message, hint)])


def data_finding(
    file: str | CsvSource,
    line: int,
    column: str | None,
    code: str,
    message: str,
    hint: str = "",
    severity: Severity = Severity.ERROR,
) -> Diagnostic:
    """The finding of :func:`data_error`, of any ``severity``."""
    path: tuple[str, ...] = (column,) if column else ()
    number = file.column_number(column) if isinstance(file, CsvSource) else 0
    return Diagnostic(str(file), line, number, path, code, message, hint, severity)


@dataclass
class _Records:
    """A CSV's header and rows, each row with the line it starts on."""

    header: list[str]
    header_line: int
    rows: list[list[str]]
    lines: list[int]
    #: The line and field count of each row shorter than the header (padded with empty cells).
    short: dict[int, int] = field(default_factory=dict)


def _records(name: str, stream: Iterable[str]) -> _Records:
    """Parse CSV records, numbering each by the file line it starts on.

    Blank lines are skipped, and a quoted field may span lines, so a row's
    line is counted from the reader, not from its position among the rows.
    A row with fewer fields than the header is padded with empty cells (and
    refused by :func:`read_table` where a needed column is among those it
    lacks); one with more is refused.
    """
    import csv

    reader = csv.reader(stream, skipinitialspace=True)
    found = _Records([], 0, [], [])
    end = 0
    try:
        for record in reader:
            start, end = end + 1, reader.line_num
            if not record or (len(record) == 1 and not record[0].strip()):
                continue  # a blank line
            if not found.header_line:
                found.header, found.header_line = [c.strip() for c in record], start
                continue
            if len(record) > len(found.header):
                raise data_error(
                    name,
                    start,
                    None,
                    "csv-syntax",
                    f"not valid CSV: the row has {len(record)} fields, the header "
                    f"{len(found.header)}",
                    _field_count_hint(found.header, record),
                )
            if len(record) < len(found.header):
                found.short[start] = len(record)
            found.rows.append(record + [""] * (len(found.header) - len(record)))
            found.lines.append(start)
    except csv.Error as exc:
        raise data_error(
            name,
            reader.line_num,
            None,
            "csv-syntax",
            f"not valid CSV: {exc}",
            "close every quoted field; remove NUL characters",
        ) from None
    return found


def _columns_hint(missing: str, present: list[str]) -> str:
    """The columns there are, the closest to the missing one first (a typo, a case slip)."""
    close = closest_name(missing, present)
    said = f"columns present: {', '.join(present)}"
    return f"did you mean {close!r}? {said}" if close else said


def _semicolon_hint(header: list[str]) -> str:
    """The fix for a header of one field holding ``;`` (a semicolon export), else ``""``."""
    if len(header) == 1 and ";" in header[0]:
        return (
            "the header is one field with ';' in it: the file is separated by semicolons "
            "(a spreadsheet's export with decimal commas); save it as comma-separated, "
            "with a point as the decimal separator"
        )
    return ""


def _field_count_hint(header: list[str], record: list[str]) -> str:
    """The fix for a row longer than the header: a semicolon export, a decimal comma, or else.

    A header of one field holding ``;`` is a semicolon-separated file; a row of
    one field too many with two neighbouring whole numbers is most likely a
    number written with a decimal comma (``2,876`` read as 2 and 876).
    """
    semicolons = _semicolon_hint(header)
    if semicolons:
        return semicolons
    cells = [cell.strip() for cell in record]
    split = [
        i for i in range(len(cells) - 1) if _WHOLE.fullmatch(cells[i]) and cells[i + 1].isdigit()
    ]
    if len(record) == len(header) + 1 and split:
        # Where several pairs could be one number, the one under a 'time' column first.
        at = next((i for i in split if header[i].strip().lower() == "time"), split[0])
        whole, decimals = cells[at], cells[at + 1]
        return (
            f"a decimal comma? {whole},{decimals} is read as two fields: write "
            f"{whole}.{decimals}, or put the number in quotes"
        )
    return "every row needs as many fields as the header"


#: A whole number, as the part of a number before a decimal comma.
_WHOLE = re.compile(r"[-+]?\d+")
#: A cell holding a number written with a decimal comma (``5,29``).
_DECIMAL_COMMA = re.compile(r"\s*[-+]?\d+,\d+\s*")


def _duplicate_header(name: str, records: _Records) -> None:
    seen: set[str] = set()
    for number, column in enumerate(records.header, start=1):
        if column in seen:
            raise DataError(
                [
                    Diagnostic(
                        name,
                        records.header_line,
                        number,
                        (column,),
                        "duplicate-column",
                        f"the header names the column {quoted(column)} twice",
                        "rename or remove one of them: which one the analyses use would be a guess",
                    )
                ]
            )
        seen.add(column)


def _read_records(path: str | Path | CsvText, name: str) -> _Records:
    import io

    if isinstance(path, CsvText):
        return _records(name, io.StringIO(path.text, newline=""))
    try:
        with open(path, encoding="utf-8-sig", newline="") as stream:
            return _records(name, stream)
    except FileNotFoundError:
        raise data_error(
            name, 0, None, "unreadable", "the file does not exist", "check the path"
        ) from None
    except UnicodeDecodeError:
        raise data_error(
            name, 0, None, "not-utf8", "the file is not UTF-8 text", "save it as UTF-8 CSV"
        ) from None
    except OSError as exc:
        raise data_error(
            name,
            0,
            None,
            "unreadable",
            f"cannot read the file: {exc}",
            "check the path and permissions",
        ) from None


def read_table(
    path: str | Path | CsvText, required: Sequence[str] = (), *, filtered_later: bool = False
) -> pd.DataFrame:
    """Read a CSV (a file, or text in memory) as text columns, each row's line in ``__line__``.

    Lines are those of the file: blank lines and quoted fields that span
    lines are counted.  A header that names a column twice is refused, and
    so is a row that ends before a ``required`` column (an empty field is
    written as nothing between two commas; a row may leave out other
    trailing fields, which read as empty).  With ``filtered_later`` that
    check waits for :func:`refuse_short_rows` on the rows a filter keeps.
    """
    import pandas as pd

    name = path.name if isinstance(path, CsvText) else str(path)
    if name.lower().endswith((".yaml", ".yml")):
        raise data_error(
            name,
            0,
            None,
            "not-csv",
            "this is a YAML file, not a CSV table",
            "give the CSV of the runs here (a spec is the command's first argument)",
        )
    records = _read_records(path, name)
    if not records.header_line:
        raise data_error(
            name,
            1,
            None,
            "empty-file",
            "the file is empty",
            "write a header row and one row per observation",
        )
    _duplicate_header(name, records)
    frame = pd.DataFrame(records.rows, columns=records.header, dtype=str)
    source = CsvSource(name, tuple(frame.columns))
    missing = [c for c in required if c not in frame.columns]
    if missing:
        raise data_error(
            source,
            records.header_line,
            missing[0],
            "missing-column",
            f"the header has no column {', '.join(repr(m) for m in missing)}",
            _semicolon_hint(records.header) or _columns_hint(missing[0], list(frame.columns)),
        )
    frame[LINE] = records.lines
    frame.attrs["source"] = source
    frame.attrs[_SHORT_ROWS] = (records.header, records.short)
    if not filtered_later:
        refuse_short_rows(frame, required)
    return frame


#: A frame's header and its rows shorter than it (line -> field count), for refuse_short_rows.
_SHORT_ROWS = "short_rows"


def refuse_short_rows(frame: pd.DataFrame, required: Sequence[str]) -> None:
    """A kept row that ends before a column the command needs: a missing field, not an empty one.

    Short rows are padded with empty cells (a writer may leave out trailing
    empty fields), but only where the command does not read the cell: an
    empty value is written as nothing between two commas.  Only the rows of
    ``frame`` count (those a filter kept).
    """
    header, short = frame.attrs.get(_SHORT_ROWS, ([], {}))
    needed = sorted(header.index(c) for c in required if c in header)
    kept = set(frame[LINE].tolist()) if short else set()
    for line, width in short.items():
        absent = [header[i] for i in needed if i >= width]
        if absent and line in kept:
            raise data_error(
                source_of(frame),
                line,
                absent[0],
                "short-row",
                f"the row ends after {width} of the header's {len(header)} fields: "
                f"it has no {', '.join(repr(c) for c in absent)}",
                "write every field of the row (an empty one as nothing between two commas)",
            )


def source_of(frame: pd.DataFrame) -> CsvSource:
    """The CsvSource of a frame made by :func:`read_table`."""
    source = frame.attrs.get("source")
    if not isinstance(source, CsvSource):
        raise ParameterTypeError("the frame was not read by read_table", parameter="frame")
    return source


def apply_where(
    frame: pd.DataFrame, conditions: Sequence[str], file: str | CsvSource
) -> pd.DataFrame:
    """Keep the rows where every ``COL=VALUE`` holds (text equality, or equal numbers)."""
    for condition in conditions:
        column, sep, value = condition.partition("=")
        column, value = column.strip(), value.strip()
        if not sep or not column:
            raise data_error(
                file,
                0,
                None,
                "bad-where",
                f"cannot read where={condition!r}",
                "write where='COLUMN=VALUE'",
            )
        if column not in frame.columns:
            raise data_error(
                file,
                1,
                column,
                "missing-column",
                f"where={condition!r} names {quoted(column)}, which is not a column",
                f"columns: {', '.join(c for c in frame.columns if c != LINE)}",
            )
        if frame.empty:
            continue
        keep = [_same(cell, value) for cell in frame[column]]
        if not any(keep):
            raise _keeps_nothing(file, condition, column, list(frame[column]))
        frame = frame[keep]
    return frame


def _keeps_nothing(
    file: str | CsvSource, condition: str, column: str, cells: list[str]
) -> DataError:
    """A condition that no row meets: blamed on itself, with the values the column has."""
    values = list(dict.fromkeys(str(c).strip() for c in cells))
    shown = ", ".join(values[:10]) + (f" and {len(values) - 10} more" if len(values) > 10 else "")
    return data_error(
        file,
        1,
        column,
        "where-keeps-nothing",
        f"where={condition!r} keeps no row: {quoted(column)} has {shown}",
        "values are compared as written (case matters) or as equal numbers",
    )


def _same(cell: str, value: str) -> bool:
    if cell.strip() == value:
        return True
    try:
        return float(cell) == float(value)
    except ValueError:
        return False


def _number_hint(cell: str) -> str:
    """The fix for a cell that is no number; a decimal comma (``5,29``) is named."""
    if _DECIMAL_COMMA.fullmatch(cell):
        return f"write a point as the decimal separator: {cell.strip().replace(',', '.')}"
    return "write a plain number"


def numeric_column(
    frame: pd.DataFrame, column: str, file: str | CsvSource, *, non_negative: bool = False
) -> list[float]:
    """The column as floats; the first bad cell is reported with its line."""
    import math

    values = []
    for cell, line in zip(frame[column], frame[LINE], strict=True):
        try:
            value = float(cell)
        except ValueError:
            raise data_error(
                file,
                int(line),
                column,
                "not-a-number",
                f"{quoted(cell)} is not a number",
                _number_hint(str(cell)),
            ) from None
        if not math.isfinite(value):
            raise data_error(
                file,
                int(line),
                column,
                "not-finite",
                f"{quoted(cell)} is not a finite number",
                "write a finite number",
            )
        if non_negative and value < 0:
            raise data_error(
                file,
                int(line),
                column,
                "negative",
                f"{quoted(cell)} is negative",
                "times are >= 0 s",
            )
        if abs(value) > MAX_MAGNITUDE:
            raise data_error(
                file,
                int(line),
                column,
                "too-large",
                f"{quoted(cell)} is too large: sums of squares of values above {MAX_MAGNITUDE:g} "
                "overflow",
                "rescale the column (another unit)",
            )
        if 0 < abs(value) < MIN_MAGNITUDE:
            raise data_error(
                file,
                int(line),
                column,
                "too-small",
                f"{quoted(cell)} is too small: squares of values below {MIN_MAGNITUDE:g} "
                "underflow to 0, so the column's spread would read as none",
                "rescale the column (another unit)",
            )
        values.append(value)
    return values
