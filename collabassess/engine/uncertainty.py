"""The sampling uncertainty of an APR computed from a finite experiment.

An experiment's APR is a plug-in estimate: each action's mean time over its
attempts and each detection action's success rate successes / attempts go
through the chain (the thesis's estimate, unchanged).  Its interval comes from
the same estimator on the experiment's own episodes resampled, an episode
bootstrap:

- a draw picks E episodes with replacement from the E observed (each keeps
  all its rows, so the times and outcomes that go together stay together);
- in the resampled episodes, each action's **mean time** is its summed time
  over its attempts and each detection action's **success rate** is its
  successes over its attempts, exactly as in the estimate;
- each draw's information goes through the chain (the closed form of the
  thesis semantics, vectorised over the draws; or, under the concurrent
  semantics, each draw's own chain).

The interval at level L is the percentile interval of the draws,
[q((1 - L)/2), q((1 + L)/2)].  One principle gives both numbers: the estimate
is the estimator on the episodes observed, the interval the spread of the
same estimator over episodes drawn like them, so a check that never failed
has r = 1 in the estimate and in every draw.  That is also the interval's
weak spot: with few episodes a check that rarely fails may show no failure,
and the interval then holds no failure either (the coverage it reaches is
measured in ``tests/test_uncertainty.py`` and stated in
docs/cross-analysis.md).  Draws are reproducible: each experiment has its own
stream, spawned from the seed and the experiment's name, so an interval does
not depend on the other experiments or on the order they run.
"""

from __future__ import annotations

import zlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from collabassess.engine.concurrent import EvaluationOptions, timed_network
from collabassess.engine.methods import variant_aprs
from collabassess.exception import AnalysisError
from collabassess.markov.chain import apr_closed_form
from collabassess.plan.reduce import Reduction, segment_information
from collabassess.taskspec.models import SpecModel

__all__ = [
    "DEFAULT_CI_LEVEL",
    "DEFAULT_DRAWS",
    "ROUNDING",
    "EpisodeTally",
    "apr_draws",
    "estimate_interval",
    "experiment_generator",
    "interval_problem",
    "percentile_interval",
]

DEFAULT_CI_LEVEL = 0.95
DEFAULT_DRAWS = 2000


@dataclass(frozen=True)
class EpisodeTally:
    """Per action, what each episode observed: time summed, attempts, successes (arrays (E,))."""

    time_sums: Mapping[str, NDArray[np.float64]]
    attempts: Mapping[str, NDArray[np.int64]]
    successes: Mapping[str, NDArray[np.int64]]

    @property
    def episodes(self) -> int:
        """How many episodes were observed."""
        return len(next(iter(self.attempts.values()))) if self.attempts else 0


def experiment_generator(seed: int, experiment: str) -> np.random.Generator:
    """The experiment's own random stream: spawned from ``seed`` and its name."""
    key = zlib.crc32(experiment.encode("utf-8"))
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(key,)))


def _resampled_ratios(
    totals: Mapping[str, NDArray[np.float64]] | Mapping[str, NDArray[np.int64]],
    attempts: Mapping[str, NDArray[np.int64]],
    nominal: Mapping[str, float],
    measured: Callable[[str], bool],
    resample: NDArray[np.int64] | None,
    draws: int,
) -> dict[str, NDArray[np.float64]]:
    """Per action, sum(totals) / sum(attempts) over each draw's resampled episodes.

    ``resample`` (draws, E) holds episode indices (None: no episode); actions
    not ``measured`` keep their nominal value in every draw.  An action that
    ran in none of a draw's episodes keeps its observed ratio: only a
    resample where nothing reached it (a check before it failed in every
    episode) or, for troubleshooting, where nothing failed can lack it, and
    the draw's APR then does not depend on it.
    """
    out = {}
    for action, value in nominal.items():
        counts = attempts.get(action)
        if resample is None or counts is None or counts.sum() == 0 or not measured(action):
            out[action] = np.full(draws, float(value))
            continue
        total = np.asarray(totals[action], dtype=float)
        observed = total.sum() / counts.sum()
        n = counts[resample].sum(axis=1)
        out[action] = np.where(n > 0, total[resample].sum(axis=1) / np.maximum(n, 1), observed)
    return out


def apr_draws(
    model: SpecModel,
    reduction: Reduction,
    setup: str,
    troubleshooting: str,
    tally: EpisodeTally,
    nominal_times: Mapping[str, float],
    nominal_successes: Mapping[str, float],
    *,
    draws: int = DEFAULT_DRAWS,
    rng: np.random.Generator,
    options: EvaluationOptions | None = None,
    cvs: Mapping[str, float] | None = None,
) -> NDArray[np.float64]:
    """``draws`` APRs (1/s) of one experiment's variant under the episode bootstrap above.

    Actions the experiment never ran keep their nominal values in every draw,
    as in the estimate; so does the success of an action that is not a
    detection action.  Under the concurrent semantics, ``cvs`` (per action,
    e.g. measured) replace the spec's cvs in every draw.
    """
    problem = interval_problem(draws=draws)
    if problem is not None:
        raise AnalysisError(f"draws {problem}")
    options = options or EvaluationOptions()
    episodes = tally.episodes
    resample = rng.integers(0, episodes, size=(draws, episodes)) if episodes else None
    times = _resampled_ratios(
        tally.time_sums, tally.attempts, nominal_times, lambda a: True, resample, draws
    )
    successes = _resampled_ratios(
        tally.successes,
        tally.attempts,
        nominal_successes,
        lambda a: model.actions[a].detection,
        resample,
        draws,
    )
    if options.semantics != "concurrent":
        tau, r = segment_information(reduction, times, successes)
        return np.asarray(apr_closed_form(tau, r, times[setup], times[troubleshooting]), float)
    nets = [
        timed_network(
            model,
            reduction,
            {a: float(v[k]) for a, v in times.items()},
            {a: float(v[k]) for a, v in successes.items()},
            setup,
            troubleshooting,
            options.cv,
            cvs=cvs,
        )
        for k in range(draws)
    ]
    return variant_aprs(nets, options)


def interval_problem(*, level: float | None = None, draws: int | None = None) -> str | None:
    """Why an interval's ``level`` or bootstrap ``draws`` cannot be used; None when they can.

    The one place these ranges are stated: the engine raises with the reason,
    and the command line checks ``--ci-level`` and ``--draws`` with it first.

    Parameters
    ----------
    level : float, optional
        The interval's level; it must lie in (0, 1).
    draws : int, optional
        The bootstrap draws; fewer than 100 make no interval.

    Returns
    -------
    str or None
        The reason with the value given, e.g. ``"must lie in (0, 1), got 1"``.

    Examples
    --------
    >>> interval_problem(level=1)
    'must lie in (0, 1), got 1'
    >>> interval_problem(level=95)
    'must lie in (0, 1), got 95 (a percentage? 95 % is 0.95)'
    >>> interval_problem(level=0.9, draws=2000) is None
    True
    """
    if level is not None and not 0 < level < 1:
        percent = f" (a percentage? {level:g} % is {level / 100:g})" if 1 < level < 100 else ""
        return f"must lie in (0, 1), got {level}{percent}"
    if draws is not None and draws < 100:
        return f"must be at least 100, got {draws}"
    return None


def percentile_interval(draws: NDArray[np.float64], level: float) -> tuple[float, float]:
    """The percentile interval of the draws at ``level`` (0 < level < 1)."""
    problem = interval_problem(level=level)
    if problem is not None:
        raise AnalysisError(f"ci_level {problem}", parameter="ci_level")
    low, high = np.quantile(draws, [(1 - level) / 2, (1 + level) / 2])
    return float(low), float(high)


#: Relative gap below which an interval's end and the estimate are one number computed twice.
ROUNDING = 1e-12


def estimate_interval(
    estimate: float, draws: NDArray[np.float64], level: float
) -> tuple[float, float]:
    """The percentile interval of the draws, with an end the estimate passes only by rounding.

    The estimate and the draws add the same times in different orders (rows
    in file order; episodes' sums, resampled), so where every resample gives
    the estimate (identical episodes, say) the two can differ in the last
    bits.  An end within ``ROUNDING`` (relative) of the estimate on its wrong
    side is set to the estimate; a real gap is left as it is.

    Examples
    --------
    >>> low, high = estimate_interval(0.1, np.full(200, 0.1 * (1 - 1e-16)), 0.9)
    >>> low < 0.1 == high     # the draws, one bit below: the upper end moves onto 0.1
    True
    """
    low, high = percentile_interval(draws, level)
    slack = ROUNDING * abs(estimate)
    if high < estimate <= high + slack:
        high = estimate
    if low - slack <= estimate < low:
        low = estimate
    return low, high
