"""Reading an experiment's factor columns: levels, natural units, centre points.

A factor column holds what the experimenter wrote: 0/1, -1/+1, on/off, low/high,
4/6 (A), 150/160 (degrees), 1/2/3 (material) ... Each factor is read as one of
three kinds, and the notes name the kind of every factor.

- A **two-level factor** (two distinct values) is coded -1 (low) and +1
  (high).  The low level is the smaller number; for words, the "off" word of a
  known pair (off/on, no/yes, false/true, -/+, low/high), else the first in
  alphabetical order (said in the notes); ``--levels A=low:high`` decides
  explicitly.
- A **centre point** is a run with every factor at the midpoint of its two
  levels (0 in coded units, the numeric midpoint -- 5 between 4 and 6 -- or
  ``0`` next to symbolic levels such as ``-``/``+`` or ``low``/``high``), in a
  design whose factors (two or more) are all two-level.  Centre points are coded 0 and give
  the curvature and pure-error terms.  A midpoint anywhere else (in a run
  whose other factors are not all at theirs, or beside a factor of more than
  two levels) makes that factor a factor of three levels: it is never merged
  into the low level, and never read as a centre point.
- Three or more distinct values make a **categorical factor** (general full
  factorial), levels in their natural order (numbers by value, text with
  numbers by those numbers: T15, T70, T125).
- ``continuous`` factors (numbers only) enter as one linear column coded
  x = (value - midpoint) / half-range, whatever their number of levels;
  ``categorical`` factors are categorical even with two levels.
- With ``--levels A=low:high`` a value that is neither level nor the
  midpoint is refused, naming the row, the column and the value.

All functions work on lists of text and raise :class:`DesignError` with the
index of the offending row; the CSV layer turns that into a located message.
"""

from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

# DesignError is re-exported: it belongs to the one family in collabassess.exception.
from collabassess.diagnostics import quoted
from collabassess.exception import AnalysisError, DesignError
from collabassess.levels import parse_level

__all__ = [
    "Design",
    "DesignError",
    "FactorCoding",
    "average_subsamples",
    "code_design",
    "natural_key",
    "natural_order",
    "one_spelling_per_level",
    "parse_levels_option",
]

_WORD_PAIRS = {("low", "high"), ("lo", "hi"), ("min", "max"), ("minus", "plus")}
_SYMBOLS = {("-", "+"), ("\u2212", "+"), ("-1", "+1")}
#: What a centre point is written as next to symbolic levels.
_SYMBOLIC_MIDDLE = "0"

TWO_LEVEL, CATEGORICAL, CONTINUOUS = "two-level", "categorical", "continuous"


def natural_key(text: str) -> tuple[tuple[int, float, str], ...]:
    """Sort key that orders numbers by value, inside text too (T15 < T70 < T125).

    Parameters
    ----------
    text : str
        A level as written.

    Returns
    -------
    tuple
        A key: a number sorts by its value; other text by its runs of digits
        (by value) and the rest (as text).

    Examples
    --------
    >>> sorted(["T125", "T15", "T70"], key=natural_key)
    ['T15', 'T70', 'T125']
    >>> sorted(["2", "0.5", "1"], key=natural_key)
    ['0.5', '1', '2']
    """
    whole = _number(text)
    if whole is not None:
        return ((0, whole, ""),)
    parts = re.findall(r"\d+(?:\.\d+)?|\D+", text)
    return tuple(
        (0, float(p), "") if re.fullmatch(r"\d+(?:\.\d+)?", p) else (1, 0.0, p.lower())
        for p in parts
    )


def natural_order(distinct: Sequence[str]) -> tuple[str, ...]:
    """Levels in their natural order: by number when every level holds one, else as first seen.

    Parameters
    ----------
    distinct : sequence of str
        The distinct levels, as first seen.

    Returns
    -------
    tuple of str
        The levels in order.

    Examples
    --------
    >>> natural_order(["T125", "T15", "T70"]), natural_order(["L", "M", "H"])
    (('T15', 'T70', 'T125'), ('L', 'M', 'H'))
    """
    if all(re.search(r"\d", v) for v in distinct):
        return tuple(sorted(distinct, key=natural_key))
    return tuple(distinct)


@dataclass(frozen=True)
class FactorCoding:
    """How one factor's values were read.

    Attributes
    ----------
    name : str
        The factor.
    levels : tuple of str
        The values as written: (low, high) for a two-level factor, all levels
        (in natural order) otherwise.
    numeric : tuple of float or None
        The levels as numbers, when they are.
    how : str
        How the levels were recognised ("numbers", "on/off words", "words",
        "given", "levels").
    centre : float or None
        The midpoint (as a number) when the design has centre points.
    kind : str
        ``"two-level"``, ``"categorical"`` or ``"continuous"``.
    middle : str or None
        The text of a symbolic midpoint (``0`` next to ``-``/``+``).

    Examples
    --------
    Coded units: midpoint (4 + 6) / 2 = 5, one unit = (6 - 4) / 2 = 1.

    >>> coding = FactorCoding("T", ("4", "6"), (4.0, 6.0), "numbers")
    >>> coding.midpoint, coding.half_range, coding.reading
    (5.0, 1.0, 'two-level (4 low, 6 high)')
    """

    name: str
    levels: tuple[str, ...]
    numeric: tuple[float, ...] | None
    how: str
    centre: float | None = None
    kind: str = TWO_LEVEL
    middle: str | None = None

    @property
    def two_level(self) -> bool:
        """Whether the factor has two levels (plus, perhaps, centre points)."""
        return self.kind == TWO_LEVEL

    @property
    def column(self) -> bool:
        """Whether the factor enters the model as one coded column (not categorical)."""
        return self.kind != CATEGORICAL

    @property
    def midpoint(self) -> float | None:
        """The numeric midpoint of the extreme levels, if they are numbers."""
        if self.kind == CATEGORICAL or self.numeric is None:
            return None
        return (self.numeric[0] + self.numeric[-1]) / 2

    @property
    def half_range(self) -> float | None:
        """Half the distance between the extreme levels (one coded unit), if numeric."""
        if self.kind == CATEGORICAL or self.numeric is None:
            return None
        return (self.numeric[-1] - self.numeric[0]) / 2

    @property
    def reading(self) -> str:
        """How the factor was read, in words (for the notes)."""
        if self.kind == CATEGORICAL:
            return f"categorical, {len(self.levels)} levels ({', '.join(self.levels)})"
        if self.kind == CONTINUOUS:
            return (
                f"continuous, one linear column over {self.levels[0]}..{self.levels[-1]} "
                f"({len(self.levels)} levels)"
            )
        centre = " with centre points" if self.centre is not None or self.middle else ""
        return f"two-level ({self.levels[0]} low, {self.levels[1]} high){centre}"


@dataclass(frozen=True)
class Design:
    """The coded design: one row per run.

    Attributes
    ----------
    codings : tuple of FactorCoding
        How each factor was read, in column order.
    coded : ndarray, shape (runs, k)
        -1 / 0 / +1 for a two-level factor (0 at centre points),
        (value - midpoint) / half-range for a continuous one and NaN for a
        categorical one, whose levels are in ``labels[j]``.
    labels : tuple of tuple of str
        Each factor's values as written, run by run.
    centre : ndarray of bool, shape (runs,)
        The centre-point runs.
    notes : list of str
        How the factors were read, in words.

    Examples
    --------
    >>> design = code_design({"A": ["4", "6", "4", "6", "5"], "B": ["-", "-", "+", "+", "0"]},
    ...                      ["A", "B"])
    >>> design.coded.tolist()
    [[-1.0, -1.0], [1.0, -1.0], [-1.0, 1.0], [1.0, 1.0], [0.0, 0.0]]
    >>> design.centre.tolist(), design.factors, design.all_two_level
    ([False, False, False, False, True], ('A', 'B'), True)
    """

    codings: tuple[FactorCoding, ...]
    coded: NDArray[np.float64]
    labels: tuple[tuple[str, ...], ...]
    centre: NDArray[np.bool_]
    notes: list[str] = field(default_factory=list)

    @property
    def factors(self) -> tuple[str, ...]:
        """The factor names, in column order."""
        return tuple(c.name for c in self.codings)

    @property
    def all_two_level(self) -> bool:
        """Whether every factor has two levels."""
        return all(c.two_level for c in self.codings)


def parse_levels_option(texts: Sequence[str]) -> dict[str, tuple[str, str]]:
    """``["A=4:6", "B=low:high"]`` -> ``{"A": ("4", "6"), "B": ("low", "high")}``.

    Parameters
    ----------
    texts : sequence of str
        ``--levels`` values, each ``FACTOR=LOW:HIGH``.

    Returns
    -------
    dict of str to tuple of (str, str)
        (low, high) per factor.

    Raises
    ------
    AnalysisError
        A text not of that form, or two equal levels.

    Examples
    --------
    >>> parse_levels_option(["A=4:6", "B=low:high"])
    {'A': ('4', '6'), 'B': ('low', 'high')}
    """
    out: dict[str, tuple[str, str]] = {}
    for text in texts:
        name, sep, pair = text.partition("=")
        low, colon, high = pair.partition(":")
        if not sep or not colon or not name.strip() or not low.strip() or not high.strip():
            raise AnalysisError(
                f"levels={text!r}: write FACTOR=LOW:HIGH, e.g. A=4:6", parameter="levels"
            )
        if low.strip() == high.strip():
            raise AnalysisError(f"levels={text!r}: the two levels must differ", parameter="levels")
        out[name.strip()] = (low.strip(), high.strip())
    return out


def _number(text: str) -> float | None:
    try:
        value = float(text)
    except ValueError:
        return None
    return value if math.isfinite(value) else None


def _same(a: float, b: float) -> bool:
    return math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-12)


def _symbolic_pair(distinct: list[str]) -> tuple[str, str] | None:
    """(low, high) when two values are a known pair of symbols or words, else None."""
    lowered = tuple(v.lower() for v in distinct)
    for low_word, high_word in _WORD_PAIRS | _SYMBOLS:
        if set(lowered) == {low_word, high_word}:
            return distinct[lowered.index(low_word)], distinct[lowered.index(high_word)]
    return None


def _two_levels(name: str, distinct: list[str], notes: list[str]) -> FactorCoding:
    numbers = [n for n in map(_number, distinct) if n is not None]
    if len(numbers) == len(distinct):
        pairs = sorted(zip(numbers, distinct, strict=True))
        return FactorCoding(name, (pairs[0][1], pairs[1][1]), (pairs[0][0], pairs[1][0]), "numbers")
    flags = [parse_level(v) for v in distinct]
    if None not in flags and flags[0] != flags[1]:
        low, high = (distinct[0], distinct[1]) if flags[1] else (distinct[1], distinct[0])
        return FactorCoding(name, (low, high), None, "on/off words")
    pair = _symbolic_pair(distinct)
    if pair is not None:
        return FactorCoding(name, pair, None, "words")
    low, high = sorted(distinct)
    notes.append(
        f"{name}: {quoted(low)} taken as the low level and {quoted(high)} as the high one "
        f"(alphabetical); say otherwise with --levels {name}=LOW:HIGH"
    )
    return FactorCoding(name, (low, high), None, "words")


def _given(name: str, pair: tuple[str, str], values: list[str]) -> FactorCoding:
    low, high = pair
    low_number, high_number = _number(low), _number(high)
    numeric = (
        (low_number, high_number) if low_number is not None and high_number is not None else None
    )
    symbolic = _symbolic_pair([low, high]) is not None
    coding = FactorCoding(
        name, (low, high), numeric, "given", middle=_SYMBOLIC_MIDDLE if symbolic else None
    )
    midpoint = coding.midpoint
    for row, value in enumerate(values):
        if value in (low, high) or (symbolic and value == _SYMBOLIC_MIDDLE):
            continue
        number = _number(value)
        if numeric is not None and number is not None:
            if _same(number, numeric[0]) or _same(number, numeric[1]):
                continue
            if midpoint is not None and _same(number, midpoint):
                continue
        where = f" or the midpoint {midpoint:g}" if midpoint is not None else ""
        where = f" or the midpoint {_SYMBOLIC_MIDDLE}" if symbolic else where
        raise DesignError(
            row,
            name,
            "bad-level",
            f"{quoted(value)} is neither level of {name} ({low}, {high}){where}",
            f"fix the value, or the levels given with levels='{name}=LOW:HIGH'",
        )
    return coding


def _coded_two_level(coding: FactorCoding, values: list[str]) -> NDArray[np.float64]:
    """-1 / +1 for the levels, NaN for a midpoint (decided later)."""
    out = np.empty(len(values))
    low, high = coding.levels
    for row, value in enumerate(values):
        if value == low:
            out[row] = -1.0
        elif value == high:
            out[row] = 1.0
        elif value == coding.middle:
            out[row] = math.nan
        else:
            number = _number(value)
            assert coding.numeric is not None and number is not None
            if _same(number, coding.numeric[0]):
                out[row] = -1.0
            elif _same(number, coding.numeric[1]):
                out[row] = 1.0
            else:
                out[row] = math.nan  # the midpoint
    return out


def _with_middle(name: str, distinct: list[str], notes: list[str]) -> FactorCoding | None:
    """Two levels and their midpoint (three equally spaced numbers, or ``-``/``0``/``+``)."""
    numbers = [_number(v) for v in distinct]
    if None not in numbers:
        low, middle, high = sorted(n for n in numbers if n is not None)
        if not _same(middle, (low + high) / 2):
            return None
        ends = [v for v, n in zip(distinct, numbers, strict=True) if n in (low, high)]
        return dataclasses.replace(_two_levels(name, ends, notes), centre=middle)
    ends = [v for v in distinct if v != _SYMBOLIC_MIDDLE]
    pair = _symbolic_pair(ends) if len(ends) == 2 else None
    if pair is None:
        return None
    return FactorCoding(name, pair, None, "words", middle=_SYMBOLIC_MIDDLE)


def _many_levels(name: str, distinct: list[str], continuous: bool) -> FactorCoding:
    """A factor of three or more levels: categorical, or one linear column if continuous."""
    ordered = natural_order(distinct)
    if not continuous:
        return FactorCoding(name, ordered, None, "levels", kind=CATEGORICAL)
    values = _numbers_for_continuous(name, ordered)
    return FactorCoding(name, ordered, values, "numbers", kind=CONTINUOUS)


def _numbers_for_continuous(name: str, distinct: Sequence[str]) -> tuple[float, ...]:
    numbers = [_number(v) for v in distinct]
    if None in numbers:
        words = ", ".join(v for v, n in zip(distinct, numbers, strict=True) if n is None)
        raise AnalysisError(
            f"continuous={name!r}: {name} has values that are not numbers ({words}); "
            f"a continuous factor needs numbers (or read it as categorical)",
            parameter="continuous",
        )
    return tuple(n for n in numbers if n is not None)


def one_spelling_per_level(name: str, values: list[str], notes: list[str]) -> list[str]:
    """A column of on/off levels spelled more than two ways, as its two levels.

    ``on``, ``On``, ``1`` and ``yes`` are one level (as the experiment CSV
    reads them): a column whose every value is such a level, with more than
    two spellings of two levels, is rewritten to the first spelling of each,
    and a note says so.  Otherwise the values are returned as they are (two
    spellings are the two levels already).

    Parameters
    ----------
    name : str
        The column, for the note.
    values : list of str
        The column's values, row by row.
    notes : list of str
        Where the note is appended (when the values are rewritten).

    Returns
    -------
    list of str
        The values, each level in its first spelling.

    Examples
    --------
    >>> notes = []
    >>> one_spelling_per_level("SA", ["off", "1", "on"], notes), notes
    (['off', '1', '1'], ["SA: 'off', '1', 'on' read as two levels, 'off' and '1'"])
    """
    distinct = list(dict.fromkeys(values))
    flags = [parse_level(v) for v in distinct]
    symbols = {"-", "+"} & set(distinct)  # with - and +, a 0 is the centre point
    numbers = all(_number(v) is not None for v in distinct)  # -1, 0, 1: three levels
    if len(distinct) <= 2 or symbols or numbers or None in flags or len(set(flags)) != 2:
        return values
    first = {flag: distinct[flags.index(flag)] for flag in (True, False)}
    notes.append(
        f"{name}: {', '.join(quoted(v) for v in distinct)} read as two levels, "
        f"{quoted(first[False])} and {quoted(first[True])}"
    )
    return [first[bool(parse_level(v))] for v in values]


def _candidate(name: str, values: list[str], notes: list[str], kind: str | None) -> FactorCoding:
    """A factor's coding from its values alone (midpoints not yet judged)."""
    distinct = sorted(dict.fromkeys(values), key=values.index)
    if len(distinct) < 2:
        raise DesignError(
            0,
            name,
            "one-level",
            f"factor {quoted(name)} takes one value ({quoted(distinct[0])}) in the data: "
            "a factorial design needs at least two levels",
            "leave it out of factors='A,B,...', or check the rows that where='COLUMN=VALUE' keeps",
        )
    if kind == CATEGORICAL:
        return FactorCoding(name, natural_order(distinct), None, "levels", kind=CATEGORICAL)
    if kind == CONTINUOUS:
        _numbers_for_continuous(name, distinct)
    if len(distinct) == 2:
        return _two_levels(name, distinct, notes)
    middle = _with_middle(name, distinct, notes) if len(distinct) == 3 else None
    return middle or _many_levels(name, distinct, kind == CONTINUOUS)


def _factors(factors: Sequence[str]) -> str:
    """The factors as the keyword names them: ``factors='A,B'`` (the CLI's ``--factors A,B``)."""
    return f"factors={','.join(factors)!r}"


def _kinds(
    factors: Sequence[str], categorical: Sequence[str], continuous: Sequence[str], given: Any
) -> dict[str, str]:
    """The kinds the user asked for, checked against the factors and each other."""
    asked: dict[str, str] = {}
    for option, names, kind in (
        ("categorical", categorical, CATEGORICAL),
        ("continuous", continuous, CONTINUOUS),
    ):
        for name in names:
            if name not in factors:
                raise AnalysisError(
                    f"{option}={name!r} names a column that is not one of {_factors(factors)}",
                    parameter=option,
                )
            if asked.get(name, kind) != kind:
                raise AnalysisError(
                    f"{name!r} is given both as categorical={name!r} and as continuous={name!r}",
                    parameter=option,
                )
            if kind == CATEGORICAL and name in given:
                raise AnalysisError(
                    f"levels='{name}=...' gives two levels, but {name} is given as "
                    f"categorical={name!r}",
                    parameter="levels",
                )
            asked[name] = kind
    return asked


def code_design(
    columns: Mapping[str, list[str]],
    factors: Sequence[str],
    given: Mapping[str, tuple[str, str]] | None = None,
    *,
    categorical: Sequence[str] = (),
    continuous: Sequence[str] = (),
) -> Design:
    r"""Code the factor columns (values as written, one list per factor, same length).

    A factor of two values is two-level (-1 / +1: numbers by value, on/off
    words, known word pairs, else alphabetical); three equally spaced numbers
    (or ``-``/``0``/``+``) are two levels and centre points; more levels are
    categorical, or one linear column :math:`(x - mid) / half\,range` when
    ``continuous``.

    Parameters
    ----------
    columns : mapping of str to list of str
        The values of each factor, as written.
    factors : sequence of str
        The factor names, in the order the model takes them.
    given : mapping of str to (str, str), or None
        ``{factor: (low, high)}`` from ``--levels``.
    categorical, continuous : sequence of str
        Factors read as categorical (even with two levels) or as one linear
        column (numbers of any count of levels).

    Returns
    -------
    Design
        The coded design.

    Raises
    ------
    DesignError
        A factor with one value, or a value outside the levels given.
    AnalysisError
        ``given``, ``categorical`` or ``continuous`` names a factor that is not
        among ``factors``, or a factor is named in two of them.

    Examples
    --------
    >>> design = code_design({"m": ["1", "2", "3", "2"], "t": ["15", "70", "125", "15"]},
    ...                      ["m", "t"])
    >>> [c.kind for c in design.codings], design.codings[1].levels
    (['categorical', 'categorical'], ('15', '70', '125'))
    >>> t = code_design({"t": ["15", "70", "125", "15"]}, ["t"], continuous=["t"])
    >>> [round(float(v), 6) for v in t.coded[:, 0]]   # (x - 70) / 55
    [-1.0, 0.0, 1.0, -1.0]
    """
    given = dict(given or {})
    unknown = [name for name in given if name not in factors]
    if unknown:
        raise AnalysisError(
            f"levels='{unknown[0]}=...' names a column that is not one of {_factors(factors)}",
            parameter="levels",
        )
    kinds = _kinds(factors, categorical, continuous, given)
    notes: list[str] = []
    values = {f: [str(v).strip() for v in columns[f]] for f in factors}
    for f in factors:
        if f not in given and f not in kinds:
            values[f] = one_spelling_per_level(f, values[f], notes)
    codings = [
        _given(f, given[f], values[f])
        if f in given
        else _candidate(f, values[f], notes, kinds.get(f))
        for f in factors
    ]
    runs = len(values[factors[0]]) if factors else 0
    coded = np.full((runs, len(factors)), np.nan)
    for j, coding in enumerate(codings):
        if coding.two_level:
            coded[:, j] = _coded_two_level(coding, values[factors[j]])
        elif coding.kind == CONTINUOUS:
            coded[:, j] = _coded_continuous(coding, values[factors[j]])
    centre = _centre_runs(codings, coded, values, notes, kinds)
    two_level = np.array([c.two_level for c in codings], dtype=bool)
    coded[np.ix_(centre, two_level)] = 0.0
    codings = _with_centre(codings, bool(centre.any()), int(centre.sum()), notes)
    labels = tuple(tuple(values[f]) for f in factors)
    return Design(tuple(codings), coded, labels, centre, notes)


def _with_centre(
    codings: list[FactorCoding], any_centre: bool, count: int, notes: list[str]
) -> list[FactorCoding]:
    """The two-level codings told whether the design has centre points; the notes said."""
    codings = [
        dataclasses.replace(
            c,
            centre=c.midpoint if any_centre else None,
            middle=c.middle if any_centre else None,
        )
        if c.two_level
        else c
        for c in codings
    ]
    if any_centre:
        notes.append(f"{count} centre point(s): every factor at its midpoint")
    notes.append(
        "factors read as: "
        + "; ".join(f"{c.name} {c.reading}" for c in codings)
        + " (change with --categorical or --continuous)"
    )
    return codings


def _coded_continuous(coding: FactorCoding, values: list[str]) -> NDArray[np.float64]:
    """The coded value (value - midpoint) / half-range: -1 and +1 at the extreme levels."""
    assert coding.midpoint is not None and coding.half_range is not None
    numbers = np.array([float(v) for v in values])
    return (numbers - coding.midpoint) / coding.half_range


def _centre_runs(
    codings: list[FactorCoding],
    coded: NDArray[np.float64],
    values: Mapping[str, list[str]],
    notes: list[str],
    kinds: Mapping[str, str],
) -> NDArray[np.bool_]:
    """The runs with every factor at its midpoint, in a design of two-level factors only.

    A factor at its midpoint in any other run (or beside a factor of more
    levels) becomes a factor of three levels (or, with levels given, is
    refused); that can change which runs are centre points, so this repeats
    until nothing changes.
    """
    while True:
        two_level = np.array([c.two_level for c in codings], dtype=bool)
        at_middle = np.isnan(coded) & two_level[None, :]
        # One factor alone at three equally spaced levels is a one-way layout, not a
        # 2^1 design with centre points: the centre-point reading needs two factors.
        every = bool(two_level.all()) and len(codings) > 1
        centre: NDArray[np.bool_] = (
            at_middle.all(axis=1) if every else np.zeros(len(coded), dtype=bool)
        )
        stray = at_middle & ~centre[:, None]
        columns = np.flatnonzero(stray.any(axis=0))
        if not len(columns):
            return centre
        other = next((c.name for c in codings if not c.two_level), None)
        why = (
            "a centre point needs at least two factors"
            if len(codings) == 1
            else "appears with other factors away from theirs"
            if other is None
            else f"a centre point needs every factor two-level, and {other} is not"
        )
        for j in columns:
            coding = codings[j]
            row = int(np.flatnonzero(stray[:, j])[0])
            middle = values[coding.name][row]
            if coding.how == "given":
                raise DesignError(
                    row,
                    coding.name,
                    "stray-midpoint",
                    f"{quoted(middle)} is the midpoint of {coding.name} but {why}: a centre point "
                    "has every factor at its midpoint",
                    f"fix the run, or drop levels='{coding.name}=...' to analyse "
                    f"{coding.name} as a three-level factor",
                )
            distinct = list(dict.fromkeys(values[coding.name]))
            codings[j] = _many_levels(coding.name, distinct, kinds.get(coding.name) == CONTINUOUS)
            coded[:, j] = (
                _coded_continuous(codings[j], values[coding.name])
                if codings[j].kind == CONTINUOUS
                else np.nan
            )
            notes.append(
                f"{coding.name}: {middle} is its midpoint but {why}, so {coding.name} "
                "is a three-level factor"
            )


def average_subsamples(
    y: NDArray[np.float64], units: Sequence[str], columns: Mapping[str, list[str]]
) -> tuple[NDArray[np.float64], dict[str, list[str]], list[int], int]:
    """Average the response over the rows of each unit (several measurements of one run).

    A unit whose rows disagree on a column (a factor level, the block) is
    refused: its rows are not subsamples of one run.

    Parameters
    ----------
    y : ndarray, shape (rows,)
        The response of each row.
    units : sequence of str
        The unit (run) of each row.
    columns : mapping of str to list of str
        The other columns (factors, block), row by row.

    Returns
    -------
    averaged : ndarray, shape (units,)
        The mean response of each unit, in the order first seen.
    kept : dict of str to list of str
        The columns of each unit's first row.
    first : list of int
        Those rows' indices.
    count : int
        The number of units.

    Raises
    ------
    DesignError
        A unit whose rows disagree on a column.

    Examples
    --------
    >>> import numpy as np
    >>> average_subsamples(np.array([1.0, 3.0, 5.0]), ["u1", "u1", "u2"],
    ...                    {"A": ["on", "on", "off"]})
    (array([2., 5.]), {'A': ['on', 'off']}, [0, 2], 2)
    """
    order: dict[str, list[int]] = {}
    for row, unit in enumerate(units):
        order.setdefault(str(unit).strip(), []).append(row)
    first = [rows[0] for rows in order.values()]
    for name, column in columns.items():
        for unit, rows in order.items():
            seen = {str(column[r]).strip() for r in rows}
            if len(seen) > 1:
                raise DesignError(
                    rows[1],
                    name,
                    "unit-disagrees",
                    f"unit {quoted(unit)} has several values of {name} "
                    f"({', '.join(sorted(seen))}): its rows are not subsamples of one run",
                    "check the unit column given as average_by='UNIT'",
                )
    averaged = np.array([float(np.mean(y[rows])) for rows in order.values()])
    kept = {name: [column[r] for r in first] for name, column in columns.items()}
    return averaged, kept, first, len(order)
