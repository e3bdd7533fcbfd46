"""Monte Carlo of the concurrent semantics run until its interval is as narrow as asked.

Chunks of attempts are simulated in rounds (chunk i always from seed child i,
see :mod:`collabassess.markov.montecarlo`); after each round the running
statistics give APR = sum y / sum x with its delta-method 95 % interval, and
the run stops at the first round after which

    h / APR <= precision   and   n >= min_episodes,

h the interval's half-width, n the attempts so far.  The rounds: the first
has ceil(min_episodes / chunk) chunks; each later one aims 20 % past what the
current estimate says is needed in all, n_need = n ((h / APR) / precision)^2,
but adds at least a quarter of the chunks done and at most all of them (the
total grows by a factor between 1.25 and 2).  Stopping when an estimated
variance is small enough biases the coverage of the final interval (Chow &
Robbins: it tends to the nominal level as precision -> 0), the more the more
often one looks near the boundary; the fixed minimum and the few, geometric
looks keep it at 95 % within what 400-1000 repetitions can tell (the tests
check it against the exact APR of a two-lane plan).

The run also stops at ``max_episodes`` and, if given, once ``time_budget``
seconds of wall-clock time are spent.  Stops on precision and max_episodes
are reproducible: the same seed gives byte-identical results whatever the
runner.  A budget stop depends on how fast the machine is.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from collabassess.exception import ChainError
from collabassess.markov.limits import DEFAULT_MAX_EPISODES
from collabassess.markov.montecarlo import (
    ChunkWork,
    MonteCarloResult,
    RatioSums,
    TimedNetwork,
    check_options,
    merge_all,
    root_seed,
    run_chunks,
    summarise,
)
from collabassess.parallel import Runner

__all__ = [
    "DEFAULT_MAX_EPISODES",
    "DEFAULT_MIN_EPISODES",
    "PRECISION_CHUNK_EPISODES",
    "STOPS",
    "simulate_to_precision",
]

#: Attempts per chunk of a run to a precision (smaller than a fixed run's, to stop closer).
PRECISION_CHUNK_EPISODES = 16_384
DEFAULT_MIN_EPISODES = 16_384
STOPS = ("precision", "max_episodes", "time_budget", "episodes")
#: The next round aims this much past the estimated need, so most runs stop after it
#: with a margin (a stop that only just crosses the boundary selects a small variance).
OVERSHOOT = 1.2
#: Each round adds at least this share of the attempts so far (few looks near the boundary).
MIN_GROWTH = 0.25


@dataclass
class _Run:
    """The state of a run between rounds."""

    sums: RatioSums | None = None
    chunks: int = 0
    episodes: int = 0
    reached: float = math.inf


def _check(precision: float, max_episodes: int, min_episodes: int, chunk: int) -> None:
    if not (math.isfinite(precision) and precision > 0):
        raise ChainError(
            f"precision={precision!r} must be a finite number > 0", parameter="precision"
        )
    if chunk < 2:
        raise ChainError(f"chunk_episodes={chunk} must be at least 2")
    if min_episodes < 2:
        raise ChainError(f"min_episodes={min_episodes} must be at least 2")
    if max_episodes < min_episodes:
        raise ChainError(
            f"max_episodes={max_episodes} must be at least min_episodes={min_episodes}"
        )


def _round_size(
    run: _Run,
    precision: float,
    chunk: int,
    max_episodes: int,
    budget_left: float | None,
    spent: float,
) -> int:
    """Chunks of the next round: the estimated need, between one chunk and a doubling."""
    if math.isfinite(run.reached):
        need = run.episodes * (run.reached / precision) ** 2 * OVERSHOOT - run.episodes
    else:
        need = run.episodes
    least = max(math.ceil(run.chunks * MIN_GROWTH), 1)
    chunks = min(max(math.ceil(need / chunk), least), run.chunks)
    if budget_left is not None and spent > 0:
        # What fits in the time left at the speed so far (at least one chunk).
        chunks = min(chunks, max(int(budget_left / spent * run.chunks), 1))
    return min(chunks, math.ceil((max_episodes - run.episodes) / chunk))


def _simulate_round(
    run: _Run, work: ChunkWork, chunks: int, chunk: int, max_episodes: int, runner: Runner | None
) -> None:
    tasks = []
    for index in range(run.chunks, run.chunks + chunks):
        size = min(chunk, max_episodes - run.episodes - chunk * (index - run.chunks))
        tasks.append((index, size))
    parts = list(run_chunks(work, tasks, runner))
    run.sums = merge_all(parts if run.sums is None else [run.sums, *parts])
    run.chunks += len(tasks)
    run.episodes = run.sums.count
    result = summarise(work, run.sums, run.chunks)
    run.reached = result.precision_reached


def simulate_to_precision(
    net: TimedNetwork,
    precision: float,
    seed: int | np.random.SeedSequence,
    distribution: str = "gamma",
    *,
    estimator: str = "conditional",
    max_episodes: int = DEFAULT_MAX_EPISODES,
    time_budget: float | None = None,
    min_episodes: int = DEFAULT_MIN_EPISODES,
    chunk_episodes: int = PRECISION_CHUNK_EPISODES,
    runner: Runner | None = None,
    progress: Callable[[int, float], None] | None = None,
) -> MonteCarloResult:
    """Simulate attempts until the APR's 95 % interval has relative half-width <= ``precision``.

    Parameters
    ----------
    net, seed, distribution
        The network, the seed (chunk i draws from its child i) and the time
        distribution (each action by its own cv; cv 0 is deterministic).
    precision
        Target relative half-width h / APR of the 95 % interval (e.g. 1e-3).
    estimator
        ``"conditional"`` (the checks' successes averaged out given the
        times: far fewer attempts for the same precision) or ``"crude"``.
    max_episodes, time_budget, min_episodes, chunk_episodes
        Stop at ``max_episodes`` attempts (the last chunk is cut to fit) or
        after ``time_budget`` s of wall-clock time (machine-dependent); never
        stop on precision before ``min_episodes``; attempts per chunk.
    runner
        Maps each round's chunks (e.g. a Dask runner); the result is the same.
    progress
        Called after each round with (attempts so far, h / APR so far).

    Returns
    -------
    MonteCarloResult
        With ``precision_target``, ``precision_reached``, ``stopped_by``
        ("precision", "max_episodes" or "time_budget") and ``chunks``.

    Raises
    ------
    ChainError
        A precision that is not > 0, too few episodes, an unknown
        distribution or estimator.
    """
    _check(precision, max_episodes, min_episodes, chunk_episodes)
    check_options(distribution, estimator)
    work = ChunkWork(net, root_seed(seed), distribution, estimator)
    start = time.perf_counter()
    run = _Run()
    chunks = math.ceil(min(min_episodes, max_episodes) / chunk_episodes)
    while True:
        _simulate_round(run, work, chunks, chunk_episodes, max_episodes, runner)
        spent = time.perf_counter() - start
        if progress is not None:
            progress(run.episodes, run.reached)
        stop = _stop(run, precision, min_episodes, max_episodes, time_budget, spent)
        if stop is not None:
            assert run.sums is not None
            return summarise(work, run.sums, run.chunks, stop, precision)
        left = None if time_budget is None else time_budget - spent
        chunks = _round_size(run, precision, chunk_episodes, max_episodes, left, spent)


def _stop(
    run: _Run,
    precision: float,
    min_episodes: int,
    max_episodes: int,
    time_budget: float | None,
    spent: float,
) -> str | None:
    if run.episodes >= min_episodes and run.reached <= precision:
        return "precision"
    if run.episodes >= max_episodes:
        return "max_episodes"
    if time_budget is not None and spent >= time_budget:
        return "time_budget"
    return None
