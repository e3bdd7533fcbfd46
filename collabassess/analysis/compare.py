"""Group means, percent differences and dominance of the best rows (thesis 4.4.4)."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping

import numpy as np
from numpy.typing import NDArray

from collabassess.draws import group_maxima, probability_best
from collabassess.exception import AnalysisError
from collabassess.results import Comparison, GroupSummary

__all__ = ["compare_groups", "group_maxima", "probability_best", "with_probabilities"]


def compare_groups(
    rows: list[dict[str, str]],
    values: list[float],
    by: str,
    response: str,
    reference: str | None = None,
    cost_ratio: float | None = None,
    higher_is_better: bool = True,
) -> Comparison:
    """Summarise ``values`` grouped by the ``by`` column of ``rows`` (parallel lists)."""
    if not rows:
        raise AnalysisError("no rows to compare (check --where)")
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
            f"the reference {ref!r} is not a value of {by!r}; values: {', '.join(order)}"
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
) -> Comparison:
    """Add, from joint bootstrap draws of each row's value, P(best) per group and per row.

    A group's value in a draw is its best row's; the winner is the group most
    often best, and it is clear at ``level`` when that share reaches it.
    """
    if not 0 < level < 1:
        raise AnalysisError(f"--level must lie in (0, 1), got {level}")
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
    groups = probability_best(group_maxima(draws, members))
    rows_best = probability_best({n: draws[n] for n in dict.fromkeys(names)})
    ranked = sorted(groups, key=lambda g: -groups[g])
    top = ranked[0]
    runner_up = f" (next: {ranked[1]}, {100 * groups[ranked[1]]:.1f} %)" if len(ranked) > 1 else ""
    clear = groups[top] >= level
    words = (
        f"{top} has the best {comparison.response} in {100 * groups[top]:.1f} % of the draws"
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
    )
