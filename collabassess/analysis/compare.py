"""Group means, percent differences and dominance of the best rows (thesis 4.4.4)."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping

import numpy as np
from numpy.typing import NDArray

from collabassess.diagnostics import quoted
from collabassess.draws import group_maxima, group_means, probability_best
from collabassess.exception import AnalysisError
from collabassess.results import Comparison, GroupSummary

__all__ = [
    "GROUP_VALUES",
    "compare_groups",
    "group_maxima",
    "group_means",
    "improvement",
    "percent_change",
    "probability_best",
    "with_probabilities",
]

#: What a group's value in a bootstrap draw is: its best row's, or its rows' mean.
GROUP_VALUES = ("best", "mean")


def compare_groups(
    rows: list[dict[str, str]],
    values: list[float],
    by: str,
    response: str,
    reference: str | None = None,
    cost_ratio: float | None = None,
    higher_is_better: bool = True,
    groups: list[str] | None = None,
) -> Comparison:
    r"""Summarise ``values`` grouped by the ``by`` column of ``rows`` (parallel lists).

    Per group g: its mean, its best value (max, or min when lower is better)
    and that row; the percent difference
    :math:`100 (\bar y_g - \bar y_{ref}) / |\bar y_{ref}|` (:func:`percent_change`)
    and the ratio of best values :math:`best_g / best_{ref}` (:func:`improvement`:
    inverted when lower is better, infinite against a reference of 0, NaN
    where a best is negative).  With a ``cost_ratio`` a group is "worth it"
    when its best ratio exceeds it; negative best values are refused then.

    Parameters
    ----------
    rows : list of dict of str to str
        The rows (columns as text).
    values : list of float
        The response of each row (same length as ``rows``).
    by : str
        The grouping column.
    response : str
        The response's name, for the verdicts.
    reference : str or None
        The reference group (None: the first group seen).
    cost_ratio : float or None
        Cost of each group relative to the reference (> 0).
    higher_is_better : bool, default True
        Whether the best value is the largest.
    groups : list of str or None
        Each row's group (None: its ``by`` value), e.g. a level spelled
        ``1`` in one row and ``on`` in another as one group; the rows are
        reported as written.

    Returns
    -------
    Comparison
        Groups in the order first seen, percent differences, best ratios and
        verdicts.

    Raises
    ------
    AnalysisError
        No rows, an unknown reference, a cost ratio <= 0, or a cost ratio
        with a negative best value.

    Examples
    --------
    RD's mean 0.035 against RS's 0.02: +75 %; best values 0.04 / 0.02 = 2:

    >>> rows = [{"group": "RD"}, {"group": "RD"}, {"group": "RS"}]
    >>> c = compare_groups(rows, [0.04, 0.03, 0.02], "group", "apr", reference="RS")
    >>> round(c.percent_difference["RD"], 9), c.best_ratio["RD"]
    (75.0, 2.0)
    """
    if not rows:
        raise AnalysisError("no rows to compare (check where='COLUMN=VALUE')", parameter="where")
    order: list[str] = []
    grouped: dict[str, list[int]] = {}
    for i, row in enumerate(rows):
        key = row[by] if groups is None else groups[i]
        if key not in grouped:
            grouped[key] = []
            order.append(key)
        grouped[key].append(i)
    ref = reference if reference is not None else order[0]
    if ref not in grouped:
        raise AnalysisError(
            f"the reference {quoted(ref)} is not a value of {quoted(by)}; "
            f"values: {', '.join(order)}"
        )
    summaries = []
    for key in order:
        members = grouped[key]
        pick = max if higher_is_better else min
        best_index = pick(members, key=lambda i: values[i])
        summaries.append(
            GroupSummary(
                key,
                len(members),
                sum(values[i] for i in members) / len(members),
                values[best_index],
                dict(rows[best_index]),
            )
        )
    by_name = {g.group: g for g in summaries}
    ref_mean, ref_best = by_name[ref].mean, by_name[ref].best
    pct = {g.group: percent_change(g.mean, ref_mean) for g in summaries}
    ratio = {g.group: improvement(g.best, ref_best, higher_is_better) for g in summaries}
    verdicts = {}
    if cost_ratio is not None:
        if cost_ratio <= 0:
            raise AnalysisError(f"cost_ratio={cost_ratio} must be > 0", parameter="cost_ratio")
        _refuse_signed_bests(summaries, response)
        for g in summaries:
            if g.group == ref:
                continue
            verdicts[g.group] = (
                f"worth it: its best {response} is {_times(ratio[g.group])} the reference's, "
                f"more than the cost ratio {cost_ratio:g}"
                if ratio[g.group] > cost_ratio
                else f"not worth it: its best {response} is only {_times(ratio[g.group])} the "
                f"reference's, not more than the cost ratio {cost_ratio:g}"
            )
    return Comparison(response, by, ref, summaries, pct, ratio, cost_ratio, verdicts)


def percent_change(value: float, reference: float) -> float:
    r"""``100 (value - reference) / |reference|``: up is positive whatever the reference's sign.

    NaN against a reference of 0 (unless the value is 0 too: no change).

    Parameters
    ----------
    value : float
        The value compared (a group's mean, say).
    reference : float
        The reference's value.

    Returns
    -------
    float
        The change in percent of the reference's magnitude.

    Examples
    --------
    >>> percent_change(-300.0, -150.0), percent_change(0.2, 0.1), percent_change(1.0, 0.0)
    (-100.0, 100.0, nan)
    """
    if reference == 0:
        return 0.0 if value == 0 else float("nan")
    return 100 * (value - reference) / abs(reference)


def improvement(best: float, reference_best: float, higher_is_better: bool = True) -> float:
    """How many times better a best value is than the reference's: a ratio of two amounts.

    ``best / reference_best`` (the inverse when lower is better).  Only a
    ratio of two values of one sign that are not negative means "times as
    much": NaN when either is negative; against 0, infinity (equal bests: 1).

    Parameters
    ----------
    best : float
        A group's best value.
    reference_best : float
        The reference group's best value.
    higher_is_better : bool, default True
        Whether larger values are better (else the ratio is inverted).

    Returns
    -------
    float
        The factor, > 1 where ``best`` is the better one.

    Examples
    --------
    >>> improvement(0.04, 0.02), improvement(0.1149, 0.0), improvement(-300.0, -100.0)
    (2.0, inf, nan)
    >>> improvement(20.0, 40.0, higher_is_better=False)
    2.0
    """
    better, base = (best, reference_best) if higher_is_better else (reference_best, best)
    if better < 0 or base < 0:
        return float("nan")
    if base == 0:
        return 1.0 if better == 0 else float("inf")
    return better / base


def _refuse_signed_bests(summaries: list[GroupSummary], response: str) -> None:
    """A cost ratio weighs ratios of best values: they must not be negative."""
    negative = [g for g in summaries if g.best < 0]
    if negative:
        shown = " and ".join(f"{quoted(g.group)} ({g.best:.6g})" for g in negative[:3])
        raise AnalysisError(
            f"cost_ratio: the best {response} is negative for {shown}, and a cost ratio "
            f"weighs how many times better one best value is than another, which only "
            f"amounts that are not negative have (compare a response such as apr, or leave "
            f"the cost ratio out and read the differences)",
            parameter="cost_ratio",
        )


def _times(factor: float) -> str:
    return "infinitely many times" if factor == float("inf") else f"{factor:.3g}x"


def with_probabilities(
    comparison: Comparison,
    rows: list[dict[str, str]],
    draws: Mapping[str, NDArray[np.float64]],
    key: str = "experiment",
    level: float = 0.95,
    group_value: str = "best",
    groups: list[str] | None = None,
) -> Comparison:
    """Add, from joint bootstrap draws of each row's value, P(best) per group and per row.

    A group's value in a draw is its best row's (``group_value="best"``: which
    group holds the best experiment, as the thesis compares configurations by
    their best variant) or the mean of its rows' (``"mean"``: which group is
    better on average, the question for a factor's levels with replicated
    experiments, where a group's best of many rows is inflated by the count);
    P(best) of a group is the share of draws in which it is the best group.
    The winner is the group most often best, and it is clear at ``level``
    when that share reaches it.

    Parameters
    ----------
    comparison : Comparison
        What :func:`compare_groups` made of ``rows``.
    rows : list of dict of str to str
        The same rows.
    draws : mapping of str to ndarray, shape (n_draws,)
        Each row's drawn values, by its ``key`` column (drawn jointly).
    key : str, default "experiment"
        The column that names a row's draws.
    level : float, default 0.95
        The share of draws a clear winner needs, in (0, 1).
    group_value : {"best", "mean"}, default "best"
        A group's value in a draw: its best row's, or the mean of its rows'.
    groups : list of str or None
        Each row's group, as given to :func:`compare_groups` (None: its ``by`` value).

    Returns
    -------
    Comparison
        ``comparison`` with ``probability_best``, ``row_probability_best``,
        ``winner``, ``level`` and ``group_value``.

    Raises
    ------
    AnalysisError
        ``level`` outside (0, 1), an unknown ``group_value``, or a row
        without draws.

    Examples
    --------
    RD's value per draw is max(e1, e2) = (0.04, 0.03, 0.05, 0.02) against RS's
    (0.02, 0.05, 0.04, 0.01): RD is best in 3 draws of 4.

    >>> import numpy as np
    >>> rows = [{"experiment": "e1", "group": "RD"}, {"experiment": "e2", "group": "RD"},
    ...         {"experiment": "e3", "group": "RS"}]
    >>> c = compare_groups(rows, [0.04, 0.03, 0.02], "group", "apr")
    >>> draws = {"e1": np.array([0.04, 0.01, 0.05, 0.02]),
    ...          "e2": np.array([0.03, 0.03, 0.01, 0.01]),
    ...          "e3": np.array([0.02, 0.05, 0.04, 0.01])}
    >>> p = with_probabilities(c, rows, draws)
    >>> p.probability_best, p.row_probability_best["e1"]
    ({'RD': 0.75, 'RS': 0.25}, 0.75)

    By the mean, RD's values are (0.035, 0.02, 0.03, 0.015): best in 2 draws of 4.

    >>> with_probabilities(c, rows, draws, group_value="mean").probability_best
    {'RD': 0.5, 'RS': 0.5}
    """
    if not 0 < level < 1:
        raise AnalysisError(f"level={level} must lie in (0, 1)", parameter="level")
    if group_value not in GROUP_VALUES:
        raise AnalysisError(
            f"group_value={group_value!r}: a group's value is its best row's or its rows' mean "
            "(best, mean)",
            parameter="group_value",
        )
    names = [row.get(key, "") for row in rows]
    missing = [n for n in names if n not in draws]
    if missing:
        raise AnalysisError(
            f"the draws have no column for {key} {missing[0]!r}: make them with "
            "`evaluate --data ... --save-draws FILE` from the same runs"
        )
    members: dict[str, list[str]] = {}
    keys = [row[comparison.by] for row in rows] if groups is None else groups
    for group, name in zip(keys, names, strict=True):
        members.setdefault(group, []).append(name)
    of_group = group_maxima if group_value == "best" else group_means
    chances = probability_best(of_group(draws, members))
    rows_best = probability_best({n: draws[n] for n in dict.fromkeys(names)})
    ranked = sorted(chances, key=lambda g: -chances[g])
    top = ranked[0]
    runner_up = f" (next: {ranked[1]}, {100 * chances[ranked[1]]:.1f} %)" if len(ranked) > 1 else ""
    clear = chances[top] >= level
    which = "best" if group_value == "best" else "best mean"
    words = (
        f"{top} has the {which} {comparison.response} in {100 * chances[top]:.1f} % of the draws"
        f"{runner_up}: "
        + ("a clear winner" if clear else "not a clear winner")
        + f" at the {100 * level:g} % level"
    )
    return dataclasses.replace(
        comparison,
        probability_best=chances,
        row_probability_best=rows_best,
        winner=words,
        level=level,
        group_value=group_value,
    )
