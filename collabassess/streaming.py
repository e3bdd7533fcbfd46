"""Summaries of a stream of values in bounded memory: the best k, and quartiles.

A sweep of 2^24 variants sees its APRs one chunk at a time; these keep what
the outputs need without holding (or sorting) every value.  Both are
mergeable, so chunks computed on other machines combine in any order into the
same answer.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from collabassess.exception import ParameterError

__all__ = ["EXACT_QUANTILE_LIMIT", "HISTOGRAM_RELATIVE_WIDTH", "BestRows", "QuantileSketch"]

#: Up to this many values the quartiles are exact (8 bytes a value are kept).
EXACT_QUANTILE_LIMIT = 1 << 24
#: Beyond it, values are counted in bins this wide relative to the value.
HISTOGRAM_MANTISSA_BITS = 16
HISTOGRAM_RELATIVE_WIDTH = 2.0**-HISTOGRAM_MANTISSA_BITS
_DROPPED_BITS = 52 - HISTOGRAM_MANTISSA_BITS


class BestRows:
    """The ``size`` largest values seen, with their row ids; ties go to the smaller id.

    Examples
    --------
    >>> best = BestRows(2)
    >>> best.add(np.array([0.3, 0.9, 0.5]), np.array([10, 11, 12]))
    >>> best.add(np.array([0.9, 0.1]), np.array([3, 4]))
    >>> best.ids.tolist(), best.values.tolist()
    ([3, 11], [0.9, 0.9])
    """

    def __init__(self, size: int) -> None:
        if size < 1:
            raise ParameterError(f"size={size}: keep at least one row", parameter="size")
        self.size = size
        self.values: NDArray[np.float64] = np.zeros(0)
        self.ids: NDArray[np.int64] = np.zeros(0, dtype=np.int64)

    def add(self, values: NDArray[np.float64], ids: NDArray[np.int64]) -> None:
        """Take in a chunk of values and their row ids."""
        if len(values) > self.size:
            # Only the chunk's own best can make it; partition is linear, a sort is not.
            cut = np.partition(values, len(values) - self.size)[len(values) - self.size]
            keep = values >= cut
            values, ids = values[keep], ids[keep]
        self._keep(np.concatenate([self.values, values]), np.concatenate([self.ids, ids]))

    def merge(self, other: BestRows) -> None:
        """Take in what another summary kept."""
        self.add(other.values, other.ids)

    def _keep(self, values: NDArray[np.float64], ids: NDArray[np.int64]) -> None:
        order = np.lexsort((ids, -values))[: self.size]
        self.values, self.ids = values[order], ids[order]


@dataclass
class QuantileSketch:
    """Quartiles of non-negative values: exact up to EXACT_QUANTILE_LIMIT values, else binned.

    Exact quartiles interpolate linearly between order statistics (numpy's
    default).  Binned ones count each value under its leading 16 mantissa bits
    and answer a bin's midpoint: within a relative 2^-16 (1.5e-5) of the
    nearest-rank quartile.

    Examples
    --------
    >>> sketch = QuantileSketch(expected=4)
    >>> sketch.add(np.array([4.0, 1.0]))
    >>> sketch.add(np.array([3.0, 2.0]))
    >>> sketch.quartiles(), sketch.exact
    ((1.75, 2.5, 3.25), True)
    """

    expected: int
    exact_limit: int = EXACT_QUANTILE_LIMIT

    def __post_init__(self) -> None:
        self.exact = self.expected <= self.exact_limit
        self.count = 0
        self._values = np.empty(self.expected if self.exact else 0)
        self._bins: dict[int, int] = {}

    def add(self, values: NDArray[np.float64]) -> None:
        """Take in a chunk of values (all >= 0)."""
        if self.exact and self.count + len(values) <= len(self._values):
            self._values[self.count : self.count + len(values)] = values
        else:
            self._to_bins()
            keys, counts = np.unique(
                values.astype(np.float64).view(np.int64) >> _DROPPED_BITS, return_counts=True
            )
            for key, count in zip(keys.tolist(), counts.tolist(), strict=True):
                self._bins[key] = self._bins.get(key, 0) + count
        self.count += len(values)

    def merge(self, other: QuantileSketch) -> None:
        """Take in the values another sketch saw."""
        if other.exact:
            self.add(other._values[: other.count])
            return
        self._to_bins()
        for key, count in other._bins.items():
            self._bins[key] = self._bins.get(key, 0) + count
        self.count += other.count

    def _to_bins(self) -> None:
        if not self.exact:
            return
        kept, self.count = self._values[: self.count], 0
        self.exact, self._values = False, np.empty(0)
        self.add(kept)

    def quartiles(self) -> tuple[float, float, float]:
        """(Q1, median, Q3); NaN for an empty sketch."""
        if self.count == 0:
            return (float("nan"),) * 3
        if self.exact:
            q = np.quantile(self._values[: self.count], [0.25, 0.5, 0.75])
            return float(q[0]), float(q[1]), float(q[2])
        keys = np.array(sorted(self._bins), dtype=np.int64)
        cumulative = np.cumsum([self._bins[k] for k in keys.tolist()])
        ranks = np.ceil(np.array([0.25, 0.5, 0.75]) * self.count).astype(np.int64)
        chosen = keys[np.searchsorted(cumulative, np.maximum(ranks, 1))]
        middle = (chosen << _DROPPED_BITS) | (1 << (_DROPPED_BITS - 1))
        q = middle.view(np.float64)
        return float(q[0]), float(q[1]), float(q[2])
