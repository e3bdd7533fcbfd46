"""Shared helpers of the benchmark scripts: timing by medians and synthetic specs."""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np


def median_seconds(fn: Callable[[], object], repeats: int = 5) -> float:
    samples = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        samples.append(time.perf_counter() - start)
    return statistics.median(samples)


def median_cpu(fn: Callable[[], object], repeats: int = 5) -> float:
    """Median CPU seconds of this process over ``repeats`` calls (steadier than wall time)."""
    samples = []
    for _ in range(repeats):
        start = time.process_time()
        fn()
        samples.append(time.process_time() - start)
    return statistics.median(samples)


def sequential_gth(rates: np.ndarray) -> np.ndarray:
    """pi by the textbook GTH: one rank-1 update of the whole leading block per state."""
    a = rates.copy()
    n = a.shape[0]
    for k in range(n - 1, 0, -1):
        a[:k, k] /= a[k, :k].sum()
        a[:k, :k] += np.outer(a[:k, k], a[k, :k])
    pi = np.zeros(n)
    pi[0] = 1.0
    for k in range(1, n):
        pi[k] = pi[:k] @ a[:k, k]
    return pi / pi.sum()


def write_chain_spec(path: Path, actions: int, detection_every: int, factors: int = 0) -> Path:
    """One robot, one lane of ``actions`` actions, every n-th a detection action.

    Each of ``factors`` strategies changes the time and success of one
    detection action (information only, so all variants share one structure).
    """
    lines = [
        "version: 1",
        "task: {name: synthetic}",
        "agents:",
        "  R: {type: robot, manipulators: [arm], cost_per_second: 0.001}",
        "actions:",
        "  setup: {kind: setup, time: 0.5}",
        "  recover: {kind: troubleshooting, time: 5}",
    ]
    ids = []
    for i in range(actions):
        detection = (i + 1) % detection_every == 0 and i != actions - 1
        info = f"time: {0.5 + (i % 7) * 0.1:.2f}"
        if detection:
            info += f", success: {0.999 - (i % 5) * 0.0001:.4f}, detection: true"
        lines.append(f"  A{i}: {{{info}}}")
        ids.append(f"A{i}")
    lines += ["task_plans:", "  P:", "    agent: R", "    sequence:"]
    lines += [f"      - {a}" for a in ids]
    if factors:
        lines.append(f"    factors: [{', '.join(f'S{k}' for k in range(factors))}]")
        lines.append("strategies:")
        detections = [
            i for i in range(actions) if (i + 1) % detection_every == 0 and i != actions - 1
        ]
        for k in range(factors):
            target = f"A{detections[k % len(detections)]}"
            lines.append(
                f"  S{k}: {{effects: [{{change: {target}, time_delta: 0.2, success: 0.9999}}]}}"
            )
    lines.append("economics: {profit_per_product: 2.0, interest_rate: 0.004, periods: 24}")
    path.write_text("\n".join(lines) + "\n")
    return path
