"""How variants are evaluated: the options of an evaluation and the one check of their ranges.

Kept apart from the concurrent engine, whose options they mostly are, so
that a run under the thesis semantics (and the command line reading its
flags) does not load the concurrent chain builder and the simulator.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from collabassess.exception import ChainError
from collabassess.markov.limits import (
    DEFAULT_MAX_EPISODES,
    DEFAULT_MAX_STATES,
    MAX_SIMULATED_EPISODES,
)
from collabassess.taskspec.models import MAX_CV, MIN_CV

__all__ = ["METHODS", "SEMANTICS", "EvaluationOptions", "option_problem"]

#: The two semantics of a task plan.
SEMANTICS = ("thesis", "concurrent")
#: How a variant is answered under the concurrent semantics.
METHODS = ("auto", "exact", "monte-carlo")


@dataclass(frozen=True)
class EvaluationOptions:
    """How variants are evaluated.

    ``semantics`` "thesis" (the chain of equivalent sub-plans) or "concurrent"
    (every action a node, phase-type times, abort at a failing check); ``cv``
    replaces every action's coefficient of variation.  Under the concurrent
    semantics ``method`` ("auto", "exact" or "monte-carlo", see
    :mod:`collabassess.engine.methods`) decides how each variant is answered:
    ``max_states`` bounds an exact chain (of a part, for plans solved by
    parts); a Monte Carlo answer runs until the relative half-width of its
    95 % interval is at most ``precision``, or ``max_episodes`` attempts, or
    ``time_budget`` seconds per variant.  With ``monte_carlo`` episodes, every
    variant is also simulated beside its answer, as a cross-check.  Times of
    a Monte Carlo follow ``distribution``; ``seed`` seeds every simulation.
    """

    semantics: str = "thesis"
    cv: float | None = None
    max_states: int = DEFAULT_MAX_STATES
    monte_carlo: int | None = None
    seed: int = 2026
    distribution: str = "phase-type"
    method: str = "auto"
    precision: float = 1e-3
    max_episodes: int = DEFAULT_MAX_EPISODES
    time_budget: float | None = None

    def __post_init__(self) -> None:
        for parameter in _OPTION_RULES:
            value = getattr(self, parameter)
            problem = option_problem(parameter, value)
            if problem is not None:
                shown = _OPTION_RULES[parameter].shown
                given = format(value, shown) if shown else repr(value)
                raise ChainError(f"{parameter}={given}: {problem}", parameter=parameter)


@dataclass(frozen=True)
class _Rule:
    valid: Callable[[Any], bool]
    reason: str
    shown: str = ""  # how the value is written in the message (a format spec)


def _finite(value: float) -> bool:
    return bool(np.isfinite(value))


#: The valid range of every checked option, in the order they are checked.
_OPTION_RULES: dict[str, _Rule] = {
    "method": _Rule(lambda v: v in METHODS, f"is not one of {', '.join(METHODS)}"),
    "precision": _Rule(lambda v: _finite(v) and 0 < v < 1, "must lie in (0, 1)"),
    "max_episodes": _Rule(lambda v: v >= 2, "must be at least 2"),
    "time_budget": _Rule(
        lambda v: v is None or (_finite(v) and v > 0), "must be a finite number of seconds > 0"
    ),
    "semantics": _Rule(lambda v: v in SEMANTICS, f"is not one of {', '.join(SEMANTICS)}"),
    "cv": _Rule(
        lambda v: v is None or (_finite(v) and MIN_CV <= v <= MAX_CV),
        f"must lie in [{MIN_CV:g}, {MAX_CV:g}] (a robot repeating a path about 0.01 to 0.05, a "
        "person 0.2 to 0.5; a fixed time is distribution='deterministic')",
    ),
    "seed": _Rule(lambda v: v >= 0, "must be >= 0"),
    "max_states": _Rule(lambda v: v >= 3, "must be at least 3"),
    "monte_carlo": _Rule(
        lambda v: v is None or 2 <= v <= MAX_SIMULATED_EPISODES,
        f"takes 2 to {MAX_SIMULATED_EPISODES:,} episodes per variant (the interval narrows "
        "only as 1/sqrt(episodes))",
        shown=",",
    ),
}


def option_problem(parameter: str, value: object) -> str | None:
    """Why ``value`` is no valid ``parameter`` of :class:`EvaluationOptions`; None when it is.

    The one place the options' ranges are stated, and the one check: the
    constructor raises a :class:`~collabassess.exception.ChainError` with
    this reason and the option as its ``parameter``, which the command line
    shows as its flag (``--max-states 2: must be at least 3``).

    Parameters
    ----------
    parameter : str
        A field of :class:`EvaluationOptions` that has a range (``cv``,
        ``max_states``, ``monte_carlo``, ``precision``, ``time_budget``, ...).
    value : object
        The value asked for.

    Returns
    -------
    str or None
        The reason, e.g. ``"must be at least 3"``.

    Examples
    --------
    >>> option_problem("max_states", 2)
    'must be at least 3'
    >>> option_problem("cv", 0.5) is None
    True
    """
    rule = _OPTION_RULES[parameter]
    if rule.valid(value):
        return None
    return rule.reason
