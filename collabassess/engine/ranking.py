"""What variants are ranked by: APR (the thesis), NPV, cost per part or payback.

Every key becomes a score where higher is better, so that one sort (and one
streaming "best N" tally) serves them all: APR and NPV as they are, cost per
part and payback negated.  A value that does not exist (NaN: a payback that
never comes, a cost per part at APR = 0) scores -inf and so ranks last; ties
keep spec order (plan, then variant order) wherever the scores are sorted.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from collabassess.engine.evaluate import PlanEvaluation
from collabassess.exception import SelectionError
from collabassess.taskspec.spec import Spec

__all__ = ["RANK_BY", "RANK_COLUMNS", "RANK_WORDS", "check_rank_by", "rank_scores"]

#: The keys of ``--rank-by``; ``apr`` is the thesis's ranking and the default.
RANK_BY = ("apr", "npv", "cost-per-part", "payback")
#: The economics column behind each money key.
RANK_COLUMNS = {
    "npv": "net_present_value",
    "cost-per-part": "cost_per_part",
    "payback": "discounted_payback_periods",
}
#: How titles name each key, and which way it is better.
RANK_WORDS = {
    "apr": "APR, high to low",
    "npv": "NPV, high to low",
    "cost-per-part": "cost per part, low to high",
    "payback": "discounted payback, short to long, never last",
}


def check_rank_by(spec: Spec, rank_by: str) -> None:
    """Refuse an unknown key, or a money key for a spec without economics.

    Raises
    ------
    SelectionError
        ``rank_by`` is not one of :data:`RANK_BY`, or needs the spec's economics.
    """
    if rank_by not in RANK_BY:
        raise SelectionError("rank_by", rank_by, "is not a ranking key; use " + ", ".join(RANK_BY))
    if rank_by != "apr" and spec.model.economics is None:
        raise SelectionError(
            "rank_by",
            rank_by,
            "needs money, and this spec has no economics section: add one "
            "(profit_per_product, interest_rate, periods) or rank by apr",
        )


def rank_scores(plan: PlanEvaluation, rank_by: str) -> NDArray[np.float64]:
    """Per variant row of ``plan``: its score under ``rank_by`` (higher is better)."""
    if rank_by == "apr":
        return np.asarray(plan.apr, dtype=float)
    values = np.asarray(plan.economics[RANK_COLUMNS[rank_by]], dtype=float)
    scores = values if rank_by == "npv" else -values
    return np.where(np.isnan(scores), -np.inf, scores)
