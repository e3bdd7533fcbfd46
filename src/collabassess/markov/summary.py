"""Totals shared by every result that carries a chain of equivalent sub-plans."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, Protocol


class _SubPlan(Protocol):
    time: float
    success: float


class ChainTotals:
    """Mixin: Σt and Πr of a result with ``subplans``, ``setup_time``, ``troubleshooting_time``."""

    subplans: Any  # a sequence of items with .time (s) and .success
    setup_time: float
    troubleshooting_time: float

    @property
    def success(self) -> float:
        """Π r_j: the chance that an attempt yields a good product."""
        subplans: Sequence[_SubPlan] = self.subplans
        return math.prod(s.success for s in subplans)

    @property
    def total_time(self) -> float:
        """Σ τ_j + t0 + tR, s (the thesis's Σt)."""
        subplans: Sequence[_SubPlan] = self.subplans
        return sum(s.time for s in subplans) + self.setup_time + self.troubleshooting_time
