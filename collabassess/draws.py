"""Joint draws of several values: who is best, draw by draw.

Pure array functions below every layer that needs them: the engine's verdict
and trials plan, and the analysis' comparisons, all read the same draws.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from numpy.typing import NDArray

__all__ = ["group_maxima", "group_means", "probability_best"]


def probability_best(draws: Mapping[str, NDArray[np.float64]]) -> dict[str, float]:
    """Per name, the share of draws in which its value is the largest (ties split).

    All arrays must have the same length (draw k of each is one joint draw).
    """
    names = list(draws)
    if not names:
        return {}
    stacked = np.vstack([np.asarray(draws[n], float) for n in names])
    top = stacked.max(axis=0)
    winners = stacked == top
    share = (winners / winners.sum(axis=0)).mean(axis=1)
    return {n: float(v) for n, v in zip(names, share, strict=True)}


def group_maxima(
    draws: Mapping[str, NDArray[np.float64]], groups: Mapping[str, Sequence[str]]
) -> dict[str, NDArray[np.float64]]:
    """Per group, the best (largest) of its members' draws, draw by draw."""
    return {
        g: np.max(np.vstack([draws[m] for m in members]), axis=0) for g, members in groups.items()
    }


def group_means(
    draws: Mapping[str, NDArray[np.float64]], groups: Mapping[str, Sequence[str]]
) -> dict[str, NDArray[np.float64]]:
    """Per group, the mean of its members' draws, draw by draw."""
    return {
        g: np.mean(np.vstack([draws[m] for m in members]), axis=0) for g, members in groups.items()
    }
