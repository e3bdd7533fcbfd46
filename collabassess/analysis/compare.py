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
) -> Comparison:
    r"""Summarise ``values`` grouped by the ``by`` column of ``rows`` (parallel lists).

    Per group g: its mean, its best value (max, or min when lower is better)
    and that row; the percent difference
    :math:`100 (\bar y_g - \bar y_{ref}) / \bar y_{ref}` and the ratio of best
    values :math:`best_g / best_{ref}` (NaN when the reference's is 0).  With a
    ``cost_ratio`` a group is "worth it" when its best ratio exceeds it.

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

    Returns
    -------
    Comparison
        Groups in the order first seen, percent differences, best ratios and
        verdicts.

    Raises
    ------
    AnalysisError
        No rows, an unknown reference, or a cost ratio <= 0.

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
        key = row[by]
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
    pct = {
        g.group: (100 * (g.mean - ref_mean) / ref_mean if ref_mean else float("nan"))
        for g in summaries
    }
    ratio = {g.group: (g.best / ref_best if ref_best else float("nan")) for g in summaries}
    verdicts = {}
    if cost_ratio is not None:
        if cost_ratio <= 0:
            raise AnalysisError(f"cost_ratio={cost_ratio} must be > 0", parameter="cost_ratio")
        for g in summaries:
            if g.group == ref:
                continue
            verdicts[g.group] = (
                f"worth it: its best {response} is {ratio[g.group]:.3g}x the reference's, "
                f"more than the cost ratio {cost_ratio:g}"
                if ratio[g.group] > cost_ratio
                else f"not worth it: its best {response} is only {ratio[g.group]:.3g}x the "
                f"reference's, not more than the cost ratio {cost_ratio:g}"
            )
    return Comparison(response, by, ref, summaries, pct, ratio, cost_ratio, verdicts)


def with_probabilities(
    comparison: Comparison,
    rows: list[dict[str, str]],
    draws: Mapping[str, NDArray[np.float64]],
    key: str = "experiment",
    level: float = 0.95,
    group_value: str = "best",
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
    for row, name in zip(rows, names, strict=True):
        members.setdefault(row[comparison.by], []).append(name)
    of_group = group_maxima if group_value == "best" else group_means
    groups = probability_best(of_group(draws, members))
    rows_best = probability_best({n: draws[n] for n in dict.fromkeys(names)})
    ranked = sorted(groups, key=lambda g: -groups[g])
    top = ranked[0]
    runner_up = f" (next: {ranked[1]}, {100 * groups[ranked[1]]:.1f} %)" if len(ranked) > 1 else ""
    clear = groups[top] >= level
    which = "best" if group_value == "best" else "best mean"
    words = (
        f"{top} has the {which} {comparison.response} in {100 * groups[top]:.1f} % of the draws"
        f"{runner_up}: "
        + ("a clear winner" if clear else "not a clear winner")
        + f" at the {100 * level:g} % level"
    )
    return dataclasses.replace(
        comparison,
        probability_best=groups,
        row_probability_best=rows_best,
        winner=words,
        level=level,
        group_value=group_value,
    )
