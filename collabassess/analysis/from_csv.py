"""From CSV files to the analyses: column checks, filters and groups, with located errors.

These are the thin file-reading wrappers the command line uses; the analyses
themselves take arrays (see :mod:`collabassess.stats`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from collabassess.analysis.anova import parse_terms, round_half_up
from collabassess.analysis.compare import compare_groups, with_probabilities
from collabassess.analysis.design import (
    Design,
    DesignError,
    average_subsamples,
    code_design,
    one_spelling_per_level,
    parse_levels_option,
)
from collabassess.analysis.linear_anova import analyse_design
from collabassess.analysis.ttest import Alternative, paired, two_sample
from collabassess.data.table import (
    LINE,
    CsvSource,
    apply_where,
    data_error,
    numeric_column,
    read_table,
    refuse_short_rows,
    source_of,
)
from collabassess.exception import AnalysisError
from collabassess.levels import parse_level
from collabassess.results import AnovaResult, Comparison, TTestResult

__all__ = ["anova_table", "compare_table", "ttest_table"]


def _matches(cells: Any, label: str) -> Any:
    """Rows whose value is ``label``, else ``#label`` (``#`` starts a comment in the shell).

    Where rows of both ``12`` and ``#12`` exist, ``12`` is the group ``12``
    alone (it pooled the two before).
    """
    stripped = cells.str.strip()
    exact = stripped == label
    return exact if exact.any() or label.startswith("#") else stripped == f"#{label}"


def _varying_columns(sample: Any, skip: set[str]) -> dict[str, list[str]]:
    """Text columns (not in ``skip``) whose repeated values split ``sample`` into groups.

    A column that names every row apart (an id) does not; one that takes a few
    values over many rows (sub-plan, action) does.
    """
    out = {}
    for column in sample.columns:
        if column in skip or column == LINE:
            continue
        cells = sample[column].str.strip()
        values = sorted(set(cells))
        if 1 < len(values) < len(cells) and not all(_is_number(v) for v in values):
            out[column] = values
    return out


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _samples(
    frame: Any, file: CsvSource, group: str, a: str, b: str, skip: set[str], pool: bool
) -> tuple[Any, Any]:
    samples = []
    for label in (a, b):
        sample = frame[_matches(frame[group], label)]
        if sample.empty:
            present = sorted(set(frame[group].str.strip()))
            raise data_error(
                file,
                1,
                group,
                "empty-group",
                f"no row has {group} = {label!r}",
                f"values present: {', '.join(present) or 'none'}",
            )
        varying = _varying_columns(sample, skip)
        if varying and not pool:
            column, values = next(iter(varying.items()))
            shown = ", ".join(values[:5]) + (", ..." if len(values) > 5 else "")
            raise data_error(
                file,
                1,
                column,
                "pooled-groups",
                f"the rows of {group} = {label!r} differ in {column!r} ({shown}): "
                "the test would pool them into one sample",
                f"keep one with where='{column}={values[0]}', or pass pool=True if pooling "
                "is meant",
            )
        samples.append(sample)
    return samples[0], samples[1]


def _refuse_single_values(file: CsvSource, group: str, samples: Sequence[tuple[str, Any]]) -> None:
    """Two samples of two values or more, else the one-row group is named at its row."""
    for label, sample in samples:
        if len(sample) < 2:
            raise data_error(
                file,
                int(sample[LINE].iloc[0]),
                group,
                "single-value",
                f"{group} = {label!r} has one row: a two-sample t-test weighs the "
                "difference of the means against the samples' spread, and one value has none",
                f"give {label!r} at least two rows (run it again)",
            )


def _pairs(
    sample: Any, file: CsvSource, value: str, paired_by: str, label: str
) -> dict[str, float]:
    values = numeric_column(sample, value, file)
    mapping: dict[str, float] = {}
    for key, v, line in zip(sample[paired_by].str.strip(), values, sample[LINE], strict=True):
        if key in mapping:
            raise data_error(
                file,
                int(line),
                paired_by,
                "duplicate-pair",
                f"{paired_by} = {key!r} appears twice in group {label!r}",
                "a paired test needs one row per pair and group",
            )
        mapping[key] = v
    return mapping


def _matched_pairs(
    file: CsvSource, paired_by: str, a: str, b: str, keyed: list[dict[str, float]]
) -> list[str]:
    only_a = sorted(set(keyed[0]) - set(keyed[1]))
    only_b = sorted(set(keyed[1]) - set(keyed[0]))
    if only_a or only_b:
        parts = []
        if only_a:
            parts.append(f"only in {a!r}: {', '.join(only_a)}")
        if only_b:
            parts.append(f"only in {b!r}: {', '.join(only_b)}")
        raise data_error(
            file,
            1,
            paired_by,
            "unmatched-pairs",
            "unmatched pairs: " + "; ".join(parts),
            "every pair needs a row in both groups",
        )
    return list(keyed[0])


def ttest_table(
    path: str | Path,
    value: str,
    group: str,
    a: str,
    b: str,
    *,
    where: Sequence[str] = (),
    paired_by: str | None = None,
    welch: bool = False,
    alternative: Alternative = "two-sided",
    alpha: float = 0.05,
    pool: bool = False,
) -> TTestResult:
    """Compare ``value`` between rows whose ``group`` is ``a`` and rows whose ``group`` is ``b``.

    The test of :func:`collabassess.analysis.ttest.two_sample` (or
    :func:`~collabassess.analysis.ttest.paired`, rows matched by their
    ``paired_by`` column) on the two groups' values.  Rows of one group that
    differ in another text column (several sub-plans, actions ...) are refused
    unless ``pool``: a t-test of a mixture is rarely what was meant.

    Parameters
    ----------
    path : str or Path
        The CSV file.
    value : str
        The numeric column tested.
    group : str
        The column that names each row's group.
    a, b : str
        The two groups (``12`` matches ``#12`` where no row is ``12``).
    where : sequence of str
        Row filters ``COLUMN=VALUE`` (as ``--where``).
    paired_by : str or None
        The column that pairs a row of ``a`` with one of ``b``.
    welch : bool, default False
        Welch's unequal-variance test (independent samples only).
    alternative : {"two-sided", "less", "greater"}
        The alternative hypothesis about mean(a) - mean(b).
    alpha : float, default 0.05
        Significance level.
    pool : bool, default False
        Pool rows that differ in another text column.

    Returns
    -------
    TTestResult
        As the t-test returns it.

    Raises
    ------
    DataError
        A missing column, an empty group, a bad number or an unmatched pair,
        located by file, line and column.
    AnalysisError
        ``welch`` with ``paired_by``.

    Examples
    --------
    R's ``t.test(len ~ supp, data = ToothGrowth)`` prints t = 1.9153,
    df = 55.309, p-value = 0.06063:

    >>> r = ttest_table("tests/fixtures/anova/toothgrowth.csv", "len", "supp", "OJ", "VC",
    ...                 welch=True)
    >>> round(r.t, 4), round(r.df, 3), round(r.p, 5)
    (1.9153, 55.309, 0.06063)
    """
    needed = [value, group, *([paired_by] if paired_by else [])]
    table = read_table(path, needed, filtered_later=True)
    file = source_of(table)
    frame = apply_where(table, where, file)
    refuse_short_rows(frame, needed)
    skip = {value, group, *([paired_by] if paired_by else [])}
    sample_a, sample_b = _samples(frame, file, group, a, b, skip, pool)
    if paired_by is None:
        _refuse_single_values(file, group, ((a, sample_a), (b, sample_b)))
        return two_sample(
            np.array(numeric_column(sample_a, value, file)),
            np.array(numeric_column(sample_b, value, file)),
            welch=welch,
            alternative=alternative,
            alpha=alpha,
            label_a=a,
            label_b=b,
        )
    if welch:
        raise AnalysisError(
            "welch=True is for two independent samples; a paired test has one sample of "
            "differences",
            parameter="welch",
        )
    keyed = [
        _pairs(sample_a, file, value, paired_by, a),
        _pairs(sample_b, file, value, paired_by, b),
    ]
    keys = _matched_pairs(file, paired_by, a, b, keyed)
    return paired(
        np.array([keyed[0][k] for k in keys]),
        np.array([keyed[1][k] for k in keys]),
        alternative=alternative,
        alpha=alpha,
        label_a=a,
        label_b=b,
    )


def _refuse_missing_levels(sub: Any, file: CsvSource, factor: str, by: str | None) -> None:
    empty = [
        int(line)
        for cell, line in zip(sub[factor], sub[LINE], strict=True)
        if not str(cell).strip()
    ]
    if not empty:
        return
    shown = ", ".join(map(str, empty[:6])) + (", ..." if len(empty) > 6 else "")
    hint = (
        "analyse each group apart with by='COLUMN' (for example by='task_plan'), or keep "
        "the rows that have the factor with where='COLUMN=VALUE'"
    )
    if by:
        hint = (
            "keep the rows that have the factor with where='COLUMN=VALUE', or leave it out "
            "of factors='A,B,...'"
        )
    raise data_error(
        file,
        empty[0],
        factor,
        "missing-level",
        f"{len(empty)} row(s) have no value for factor {factor!r} (lines {shown}): "
        "they belong to a group without that factor (a plan where it is always "
        "applied, say)",
        hint,
    )


def anova_table(
    path: str | Path,
    response: str,
    factors: Sequence[str],
    *,
    by: str | None = None,
    where: Sequence[str] = (),
    terms: str | None = None,
    alpha: float = 0.05,
    round_digits: int | None = None,
    block: str | None = None,
    levels: Sequence[str] = (),
    ss_type: int = 3,
    posthoc: str | None = None,
    average_by: str | None = None,
    categorical: Sequence[str] = (),
    continuous: Sequence[str] = (),
    controls: Sequence[str] = (),
) -> AnovaResult | dict[str, AnovaResult]:
    """Factorial ANOVA of ``response``; with ``by``, one ANOVA per value of that column.

    The method as :func:`collabassess.analysis.linear_anova.analyse_design`
    picks it: contrasts for a balanced 2^k, least squares otherwise
    (:math:`F = (SS_T / df_T) / (SS_E / df_E)`).

    Parameters
    ----------
    path : str or Path
        The CSV file.
    response : str
        The numeric response column.
    factors : sequence of str
        The factor columns.
    by : str or None
        One ANOVA per value of this column.
    where : sequence of str
        Row filters ``COLUMN=VALUE``.
    terms : str or None
        The model, e.g. ``"A,B,A:B"`` (None: the default model).
    alpha : float, default 0.05
        Significance level.
    round_digits : int or None
        Round the response half-up first (at most 15 decimals).
    block : str or None
        A blocking column (its sum of squares is taken out of the error).
    levels : sequence of str
        ``FACTOR=LOW:HIGH`` per factor whose levels are given.
    ss_type : {1, 2, 3}, default 3
        Type of sums of squares.
    posthoc : {"tukey", "dunnett"} or None
        Comparisons between the levels of every factor not read as continuous.
    average_by : str or None
        A unit column: average its rows (subsamples) first.
    categorical, continuous : sequence of str
        As :func:`~collabassess.analysis.design.code_design` takes them.
    controls : sequence of str
        ``FACTOR=LEVEL``: Dunnett's control levels.

    Returns
    -------
    AnovaResult or dict of str to AnovaResult
        The table; with ``by``, one per group, in the order first seen.

    Raises
    ------
    DataError
        A missing column, a bad number or no rows left, located.
    AnalysisError
        No factors, a bad option, or a design that cannot be analysed.

    Examples
    --------
    R's ``summary(aov(weight ~ group, data = PlantGrowth))`` prints
    F = 4.846 on 2 and 27 df, p = 0.0159:

    >>> table = anova_table("tests/fixtures/anova/plantgrowth.csv", "weight", ["group"])
    >>> row = table.terms[0]
    >>> row.df, round(row.F, 3), round(row.p, 4)
    (2, 4.846, 0.0159)
    """
    if not factors:
        raise AnalysisError("name the factors: factors='A,B,C'", parameter="factors")
    _check_anova_columns(response, factors, by, block, average_by)
    _check_round(round_digits)
    extra = [c for c in (by, block, average_by) if c]
    needed = [response, *factors, *extra]
    table = read_table(path, needed, filtered_later=True)
    file = source_of(table)
    frame = apply_where(table, where, file)
    refuse_short_rows(frame, needed)
    if frame.empty:
        raise data_error(
            file,
            1,
            None,
            "no-rows",
            "no rows left to analyse",
            "check the file and the rows that where='COLUMN=VALUE' keeps",
        )
    request = _AnovaRequest(
        file,
        response,
        tuple(factors),
        by,
        block,
        parse_levels_option(levels),
        parse_terms(terms, factors) if terms else None,
        alpha,
        round_digits,
        ss_type,
        posthoc,
        average_by,
        (tuple(categorical), tuple(continuous)),
        _controls(controls),
    )
    if by is None:
        return request.analyse(frame)
    groups = {}
    for value in dict.fromkeys(frame[by].str.strip()):
        try:
            groups[value] = request.analyse(frame[frame[by].str.strip() == value])
        except AnalysisError as exc:
            if isinstance(exc, DesignError):
                raise
            raise AnalysisError(f"group {by} = {value!r}: {exc}") from None
    return groups


#: The most decimals ``--round`` takes: a double holds about 15 significant digits.
MAX_ROUND_DIGITS = 15


def _check_round(round_digits: int | None) -> None:
    if round_digits is not None and not 0 <= round_digits <= MAX_ROUND_DIGITS:
        raise AnalysisError(
            f"round_digits={round_digits}: give 0 to {MAX_ROUND_DIGITS} decimals (a number "
            f"in a CSV holds about {MAX_ROUND_DIGITS} significant digits)",
            parameter="round_digits",
        )


def _check_anova_columns(
    response: str,
    factors: Sequence[str],
    by: str | None,
    block: str | None,
    average_by: str | None,
) -> None:
    """Refuse one column in two roles (a block that is the response, a ``by`` that is the block)."""
    roles = [("response", response)] + [("factors", f) for f in factors]
    roles += [(keyword, c) for keyword, c in (("by", by), ("block", block)) if c]
    roles += [("average_by", average_by)] if average_by else []
    seen: dict[str, str] = {}
    for keyword, column in roles:
        other = seen.setdefault(column, keyword)
        if other != keyword:
            raise AnalysisError(
                f"{other}={column!r} and {keyword}={column!r} both name one column: a column "
                "plays one role (a block is a column saying which block, a day or a batch, "
                "each run is in; by='COLUMN' splits the rows into separate analyses)",
                parameter=keyword,
            )
        if other == keyword == "factors" and list(factors).count(column) > 1:
            raise AnalysisError(
                f"factors={','.join(factors)!r} names {column!r} twice", parameter="factors"
            )


@dataclass(frozen=True)
class _AnovaRequest:
    file: CsvSource
    response: str
    factors: tuple[str, ...]
    by: str | None
    block: str | None
    given: dict[str, tuple[str, str]]
    terms: list[tuple[str, ...]] | None
    alpha: float
    round_digits: int | None
    ss_type: int
    posthoc: str | None
    average_by: str | None
    kinds: tuple[tuple[str, ...], tuple[str, ...]] = ((), ())
    controls: dict[str, str] = dataclasses.field(default_factory=dict)

    def _rounded(self, y: np.ndarray, lines: list[int]) -> np.ndarray:
        from decimal import InvalidOperation

        assert self.round_digits is not None
        out = []
        for value, line in zip(y, lines, strict=True):
            try:
                out.append(round_half_up(value, self.round_digits))
            except InvalidOperation:  # more digits than the 28 of a decimal context
                raise data_error(
                    self.file,
                    line,
                    self.response,
                    "round-range",
                    f"{float(value)!r} has too many digits to round to "
                    f"{self.round_digits} decimals",
                    "give round_digits=N with fewer decimals, or leave it out",
                ) from None
        return np.array(out)

    def _located(self, exc: DesignError, lines: list[int]) -> Exception:
        return data_error(self.file, lines[exc.row], exc.column, exc.code, str(exc), exc.hint)

    def analyse(self, sub: Any) -> AnovaResult:
        y = np.array(numeric_column(sub, self.response, self.file))
        if self.round_digits is not None:
            y = self._rounded(y, [int(v) for v in sub[LINE]])
        for factor in self.factors:
            _refuse_missing_levels(sub, self.file, factor, self.by)
        lines = [int(v) for v in sub[LINE]]
        columns = {f: [str(v) for v in sub[f]] for f in self.factors}
        if self.block:
            columns[self.block] = [str(v).strip() for v in sub[self.block]]
            if len(set(columns[self.block])) < 2:
                raise AnalysisError(
                    f"block={self.block!r}: every row is in block "
                    f"{columns[self.block][0]!r}; a block term needs two blocks or more "
                    f"(leave out block={self.block!r})",
                    parameter="block",
                )
            if len(set(columns[self.block])) == len(columns[self.block]):
                raise AnalysisError(
                    f"block={self.block!r}: every row is in a block of its own "
                    f"({len(columns[self.block])} blocks for as many rows), so the blocks "
                    "take every degree of freedom and each effect is confounded with them; "
                    "a block groups several runs made under one condition (a day, a batch, "
                    f"an operator): name such a column, or leave out block={self.block!r}",
                    parameter="block",
                )
        notes = []
        if self.average_by:
            try:
                y, columns, first, units = average_subsamples(
                    y, [str(v) for v in sub[self.average_by]], columns
                )
            except DesignError as exc:
                raise self._located(exc, lines) from None
            notes.append(
                f"response averaged over the {len(lines)} rows of {units} units "
                f"({self.average_by}) before the analysis"
            )
            lines = [lines[i] for i in first]
        try:
            design = code_design(
                columns,
                self.factors,
                self.given,
                categorical=self.kinds[0],
                continuous=self.kinds[1],
            )
        except DesignError as exc:
            raise self._located(exc, lines) from None
        blocks = columns[self.block] if self.block else None
        result = self._fit(y, design, blocks)
        return dataclasses.replace(result, notes=notes + result.notes, averaged_by=self.average_by)

    def _fit(self, y: np.ndarray, design: Design, blocks: list[str] | None) -> AnovaResult:
        return analyse_design(
            y,
            design,
            response=self.response,
            blocks=blocks,
            terms=self.terms,
            ss_type=self.ss_type,
            alpha=self.alpha,
            posthoc=self.posthoc,
            rounded_to=self.round_digits,
            controls=self.controls,
        )


def _controls(texts: Sequence[str]) -> dict[str, str]:
    """``["material=2"]`` -> ``{"material": "2"}`` (Dunnett's control levels)."""
    out = {}
    for text in texts:
        name, sep, level = (part.strip() for part in text.partition("="))
        if not sep or not name or not level:
            raise AnalysisError(
                f"controls={text!r}: write FACTOR=LEVEL, e.g. material=1", parameter="controls"
            )
        out[name] = level
    return out


def compare_table(
    path: str | Path,
    response: str,
    by: str,
    *,
    where: Sequence[str] = (),
    reference: str | None = None,
    cost_ratio: float | None = None,
    draws: str | Path | None = None,
    level: float = 0.95,
    group_value: str = "best",
) -> Comparison:
    """Group ``response`` by the ``by`` column of a CSV and compare the groups.

    See :func:`collabassess.analysis.compare.compare_groups` for the figures.
    With ``draws`` (the CSV of ``evaluate --data --save-draws``), each group's
    and each experiment's probability of being the best comes from them.

    Parameters
    ----------
    path : str or Path
        The CSV file.
    response : str
        The numeric column compared.
    by : str
        The grouping column.
    where : sequence of str
        Row filters ``COLUMN=VALUE``.
    reference : str or None
        The reference group (None: the first seen).
    cost_ratio : float or None
        Cost relative to the reference, for the verdicts.
    draws : str, Path or None
        The bootstrap draws CSV (needs an ``experiment`` column in ``path``).
    level : float, default 0.95
        The share of draws a clear winner needs.
    group_value : {"best", "mean"}, default "best"
        With ``draws``: a group's value in a draw is its best row's, or its
        rows' mean (see :func:`~collabassess.analysis.compare.with_probabilities`).

    Returns
    -------
    Comparison
        Group summaries, percent differences, best ratios and verdicts.

    Raises
    ------
    DataError
        A missing column or a bad number, located.

    Examples
    --------
    PlantGrowth's group means are 5.032 (ctrl), 4.661 (trt1) and 5.526 (trt2),
    as R's ``tapply(weight, group, mean)`` gives them; trt2 is
    100 (5.526 - 5.032) / 5.032 = 9.817 % above the control:

    >>> c = compare_table("tests/fixtures/anova/plantgrowth.csv", "weight", "group",
    ...                   reference="ctrl")
    >>> [(g.group, round(g.mean, 3)) for g in c.groups]
    [('ctrl', 5.032), ('trt1', 4.661), ('trt2', 5.526)]
    >>> round(c.percent_difference["trt2"], 3)
    9.817
    """
    needed = [response, by, *(["experiment"] if draws else [])]
    table = read_table(path, needed, filtered_later=True)
    file = source_of(table)
    frame = apply_where(table, where, file)
    refuse_short_rows(frame, needed)
    values = numeric_column(frame, response, file)
    rows = [
        {str(k): str(v).strip() for k, v in row.items() if k != LINE}
        for row in frame.to_dict("records")
    ]
    notes: list[str] = []
    levels = one_spelling_per_level(by, [row[by] for row in rows], notes)
    result = compare_groups(
        rows, values, by, response, _spelled(reference, levels), cost_ratio, groups=levels
    )
    result = dataclasses.replace(result, notes=notes)
    if draws is None:
        return result
    return with_probabilities(
        result, rows, read_draws(draws), level=level, group_value=group_value, groups=levels
    )


def _spelled(reference: str | None, levels: list[str]) -> str | None:
    """The reference as the data spells its level (``on`` for a column that writes ``1``)."""
    if reference is None or reference in levels or parse_level(reference) is None:
        return reference
    matching = list(dict.fromkeys(v for v in levels if parse_level(v) is parse_level(reference)))
    return matching[0] if len(matching) == 1 else reference  # -1 and 0 are both "off": no pick


def read_draws(path: str | Path) -> dict[str, np.ndarray]:
    """The bootstrap draws CSV: a ``draw`` column and one numeric column per experiment."""
    table = read_table(path, ["draw"])
    file = source_of(table)
    names = [c for c in table.columns if c not in (LINE, "draw")]
    return {name: np.array(numeric_column(table, name, file)) for name in names}
