"""How many more episodes an experiment study needs before its winner is clear.

Robot trials are expensive, so the question after a first round of experiments
is when to stop.  This module answers it by *preposterior simulation*: it
imagines the next ``n`` episodes of every contending experiment, drawn from
what the data say now, and asks how often the study would then meet its goal.

For each of ``simulations`` imagined futures k:

1. every measured detection action's true success rate is drawn from its
   current Jeffreys posterior, p ~ Beta(s + 1/2, f + 1/2);
2. ``n`` future episodes are drawn by resampling the observed episodes (each
   keeps its time sums and attempt counts); a future episode's successes are
   Binomial(attempts, p) at the drawn p;
3. the posterior after the augmented data is drawn ``draws`` times: success
   rates from Beta(S + 1/2, F + 1/2) of the augmented counts, mean times from
   the normal approximation of their bootstrap,
   m ~ N(T / A, sum_i (T_i - m a_i)^2 / A^2) with episode time sums T_i and
   attempts a_i (T, A their totals), truncated at a tiny positive time;
4. each posterior draw goes through the closed-form chain to an APR, and the
   goal is checked on those draws.

The goal is either ``p-best``: the leading experiment's P(best) reaches
``level`` (0.95, say), or ``half-width``: every experiment's APR interval at
``ci_level`` has a relative half-width (half the interval over the median) of
at most ``level``.  The *assurance* of ``n`` is the share of imagined futures in
which the goal is met; the plan is the smallest ``n`` whose assurance reaches
the target (0.8 by default).  The futures are drawn once for the largest
``n`` and shared by every smaller one (common random numbers), so assurance
changes smoothly with ``n`` and a bisection between two tried values is sound
up to the assurance's Monte Carlo error (sqrt(a (1 - a) / simulations)), by
which two neighbouring sizes may still come out in the wrong order.

Under ``p-best`` only *contenders* (experiments whose current P(best) is at
least ``contender_share``) are given more episodes: the others stay in the
comparison with the data they have.  The plan uses the thesis semantics'
closed form; the concurrent semantics would need a chain per draw.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from collabassess.draws import probability_best
from collabassess.engine.uncertainty import EpisodeTally
from collabassess.exception import AnalysisError
from collabassess.markov.chain import apr_closed_form
from collabassess.plan.reduce import Reduction, segment_information

__all__ = [
    "DEFAULT_ASSURANCE",
    "DEFAULT_MAX_EXTRA",
    "DEFAULT_SIMULATIONS",
    "DEFAULT_TRIAL_DRAWS",
    "ExperimentEvidence",
    "TrialGoal",
    "TrialPlan",
    "TrialPoint",
    "plan_trials",
    "run_sheet_order",
]

DEFAULT_ASSURANCE = 0.8
DEFAULT_SIMULATIONS = 200
DEFAULT_TRIAL_DRAWS = 200
DEFAULT_MAX_EXTRA = 512
#: Mean times drawn below this (s) are lifted to it: a time is never zero or negative.
_SHORTEST_TIME = 1e-9

GoalKind = Literal["p-best", "half-width"]


@dataclass(frozen=True)
class ExperimentEvidence:
    """What one experiment measured, with the variant its numbers go through.

    ``tally`` holds per-episode time sums, attempts and successes of every
    measured action; ``nominal_times`` / ``nominal_successes`` cover every
    action of the variant (the unmeasured ones keep these values).
    """

    name: str
    reduction: Reduction
    setup: str
    troubleshooting: str
    detection: Mapping[str, bool]
    tally: EpisodeTally
    nominal_times: Mapping[str, float]
    nominal_successes: Mapping[str, float]


@dataclass(frozen=True)
class TrialGoal:
    """When the study is done: ``p-best`` >= ``level`` or relative ``half-width`` <= ``level``.

    With a ``margin`` m > 0, ``p-best`` asks instead for the leader's
    P(APR >= (1 - m) x the best APR): two experiments closer than m are as good
    as each other, so the study need not tell them apart.
    """

    kind: GoalKind = "p-best"
    level: float = 0.95
    ci_level: float = 0.95
    #: Under ``p-best``: an experiment within this relative margin of the best counts as best.
    margin: float = 0.0

    def __post_init__(self) -> None:
        """Refuse levels that cannot be a goal."""
        if not 0 < self.level < 1:
            raise AnalysisError(f"the goal's level must lie in (0, 1), got {self.level}")
        if not 0 < self.ci_level < 1:
            raise AnalysisError(
                f"ci_level={self.ci_level} must lie in (0, 1)", parameter="ci_level"
            )
        if not 0 <= self.margin < 1:
            raise AnalysisError(f"margin={self.margin} must lie in [0, 1)", parameter="margin")


@dataclass(frozen=True)
class TrialPoint:
    """The assurance of ``extra`` more episodes per contender, and who won in those futures."""

    extra: int
    assurance: float
    #: Per experiment, the share of futures in which it led (highest P(best) or median APR).
    leads: dict[str, float]


@dataclass(frozen=True)
class TrialPlan:
    """The smallest number of further episodes whose assurance reaches ``assurance_target``.

    ``extra`` is None when even ``max_extra`` episodes do not reach it.
    """

    goal: TrialGoal
    assurance_target: float
    extra: int | None
    contenders: list[str]
    probability_best_now: dict[str, float]
    points: list[TrialPoint] = field(default_factory=list)
    simulations: int = DEFAULT_SIMULATIONS
    draws: int = DEFAULT_TRIAL_DRAWS
    max_extra: int = DEFAULT_MAX_EXTRA


@dataclass(frozen=True)
class _Future:
    """One experiment's imagined futures: prefix sums over ``max_extra`` future episodes.

    Arrays are (simulations, max_extra + 1); column n holds the sum over the
    first n future episodes (column 0 is zero).
    """

    simulations: int

    time: dict[str, NDArray[np.float64]]
    time_sq: dict[str, NDArray[np.float64]]
    time_attempts: dict[str, NDArray[np.float64]]
    attempts: dict[str, NDArray[np.float64]]
    attempts_sq: dict[str, NDArray[np.float64]]
    successes: dict[str, NDArray[np.float64]]


def _stream(seed: int, *key: int) -> np.random.Generator:
    """The random stream of one purpose (``key``) under ``seed``."""
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=key))


def _prefix(values: NDArray[np.float64]) -> NDArray[np.float64]:
    zero = np.zeros((values.shape[0], 1))
    return np.concatenate([zero, np.cumsum(values, axis=1)], axis=1)


def _imagine(
    evidence: ExperimentEvidence, simulations: int, max_extra: int, rng: np.random.Generator
) -> _Future:
    tally = evidence.tally
    picks = rng.integers(0, max(tally.episodes, 1), size=(simulations, max_extra))
    future = _Future(simulations, {}, {}, {}, {}, {}, {})
    for action, attempts in tally.attempts.items():
        t = np.asarray(tally.time_sums[action], float)[picks]
        a = np.asarray(attempts, float)[picks]
        future.time[action] = _prefix(t)
        future.time_sq[action] = _prefix(t * t)
        future.time_attempts[action] = _prefix(t * a)
        future.attempts[action] = _prefix(a)
        future.attempts_sq[action] = _prefix(a * a)
        s = int(tally.successes[action].sum())
        p_true = rng.beta(s + 0.5, int(attempts.sum()) - s + 0.5, size=(simulations, 1))
        future.successes[action] = _prefix(rng.binomial(a.astype(np.int64), p_true).astype(float))
    return future


def _time_draws(
    evidence: ExperimentEvidence,
    future: _Future,
    action: str,
    extra: int,
    draws: int,
    rng: np.random.Generator,
) -> NDArray[np.float64]:
    """(simulations, draws) posterior mean times after ``extra`` more episodes."""
    t_obs = np.asarray(evidence.tally.time_sums[action], float)
    a_obs = np.asarray(evidence.tally.attempts[action], float)
    total_t = t_obs.sum() + future.time[action][:, extra]
    total_a = a_obs.sum() + future.attempts[action][:, extra]
    sum_tt = (t_obs * t_obs).sum() + future.time_sq[action][:, extra]
    sum_ta = (t_obs * a_obs).sum() + future.time_attempts[action][:, extra]
    sum_aa = (a_obs * a_obs).sum() + future.attempts_sq[action][:, extra]
    mean = total_t / total_a
    # sum_i (T_i - m a_i)^2 expanded, so the prefix sums give it for every n at once.
    spread = np.maximum(sum_tt - 2 * mean * sum_ta + mean * mean * sum_aa, 0.0)
    sd = np.sqrt(spread) / total_a
    z = rng.standard_normal((len(mean), draws))
    drawn: NDArray[np.float64] = np.maximum(mean[:, None] + sd[:, None] * z, _SHORTEST_TIME)
    return drawn


def _apr_after(
    evidence: ExperimentEvidence,
    future: _Future,
    extra: int,
    draws: int,
    rng: np.random.Generator,
) -> NDArray[np.float64]:
    """(simulations, draws) APR draws of the experiment after ``extra`` more episodes."""
    simulations = future.simulations
    shape = (simulations, draws)
    tally = evidence.tally
    times: dict[str, NDArray[np.float64]] = {}
    successes: dict[str, NDArray[np.float64]] = {}
    for action, value in evidence.nominal_times.items():
        measured = action in tally.attempts and tally.attempts[action].sum() > 0
        times[action] = (
            _time_draws(evidence, future, action, extra, draws, rng)
            if measured
            else np.full(shape, value)
        ).ravel()
    for action, value in evidence.nominal_successes.items():
        attempts = tally.attempts.get(action)
        if not evidence.detection.get(action) or attempts is None or attempts.sum() == 0:
            successes[action] = np.full(simulations * draws, value)
            continue
        s = tally.successes[action].sum() + future.successes[action][:, extra]
        n = attempts.sum() + future.attempts[action][:, extra]
        successes[action] = rng.beta(np.repeat(s + 0.5, draws), np.repeat(n - s + 0.5, draws))
    tau, r = segment_information(evidence.reduction, times, successes)
    apr = apr_closed_form(tau, r, times[evidence.setup], times[evidence.troubleshooting])
    return np.asarray(apr, float).reshape(shape)


def _goal_met(
    aprs: Mapping[str, NDArray[np.float64]], goal: TrialGoal
) -> tuple[NDArray[np.bool_], NDArray[np.int64]]:
    """Per future: is the goal met, and which experiment leads (index into ``aprs``)."""
    stacked = np.stack(list(aprs.values()))  # (experiments, simulations, draws)
    if goal.kind == "p-best":
        top = stacked.max(axis=0, keepdims=True)
        if goal.margin > 0:
            share = (stacked >= (1 - goal.margin) * top).mean(axis=2)
        else:
            winners = stacked == top
            share = (winners / winners.sum(axis=0, keepdims=True)).mean(axis=2)
        return share.max(axis=0) >= goal.level, np.argmax(share, axis=0)
    tail = (1 - goal.ci_level) / 2
    low, median, high = np.quantile(stacked, [tail, 0.5, 1 - tail], axis=2)
    relative = (high - low) / 2 / np.where(median > 0, median, np.inf)
    return np.all(relative <= goal.level, axis=0), np.argmax(median, axis=0)


def _assurance_of(
    evidence: Sequence[ExperimentEvidence],
    futures: Mapping[str, _Future],
    fixed: Mapping[str, NDArray[np.float64]],
    extra: int,
    goal: TrialGoal,
    draws: int,
    seed: int,
) -> TrialPoint:
    """The share of futures meeting ``goal`` after ``extra`` more episodes per contender.

    Contenders are the experiments with a future; the others keep their
    ``fixed`` draws.  Each contender's posterior draws come from its own stream
    (``seed`` and its position), the same for every ``extra``, so two values of
    ``extra`` differ only by the data they add.
    """
    aprs = {}
    for i, e in enumerate(evidence):
        if e.name in futures:
            rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(1, i)))
            aprs[e.name] = _apr_after(e, futures[e.name], extra, draws, rng)
        else:
            aprs[e.name] = fixed[e.name]
    met, leader = _goal_met(aprs, goal)
    leads = {n: float(np.mean(leader == i)) for i, n in enumerate(aprs)}
    return TrialPoint(extra, float(np.mean(met)), leads)


def _check_inputs(
    evidence: Sequence[ExperimentEvidence],
    assurance: float,
    simulations: int,
    draws: int,
    max_extra: int,
) -> None:
    if len(evidence) < 2:
        raise AnalysisError("planning more trials compares experiments: the data hold fewer than 2")
    empty = [e.name for e in evidence if e.tally.episodes == 0]
    if empty:
        raise AnalysisError(f"experiments without episodes cannot be extended: {', '.join(empty)}")
    if not 0 < assurance < 1:
        raise AnalysisError(f"assurance={assurance} must lie in (0, 1)", parameter="assurance")
    if simulations < 20 or draws < 100:
        raise AnalysisError(
            f"at least 20 simulations of 100 draws make an assurance, got {simulations} of {draws}"
        )
    if max_extra < 1:
        raise AnalysisError(f"max_extra={max_extra} must be at least 1", parameter="max_extra")


def _contenders(
    evidence: Sequence[ExperimentEvidence],
    goal: TrialGoal,
    share: float,
    draws: int,
    seed: int,
) -> tuple[list[str], dict[str, float]]:
    rng = _stream(seed, 2)
    now = {e.name: _apr_after(e, _imagine(e, 1, 1, rng), 0, draws * 10, rng)[0] for e in evidence}
    p_best = probability_best(now)
    if goal.kind == "half-width":
        return [e.name for e in evidence], p_best
    return [n for n, p in p_best.items() if p >= share], p_best


def plan_trials(
    evidence: Sequence[ExperimentEvidence],
    goal: TrialGoal | None = None,
    *,
    assurance: float = DEFAULT_ASSURANCE,
    simulations: int = DEFAULT_SIMULATIONS,
    draws: int = DEFAULT_TRIAL_DRAWS,
    max_extra: int = DEFAULT_MAX_EXTRA,
    contender_share: float = 0.01,
    seed: int = 2026,
) -> TrialPlan:
    """The fewest further episodes per contender that meet ``goal`` with ``assurance``.

    Tries 0, 1, 2, 4, ... up to ``max_extra``, then bisects between the last
    value that fell short and the first that met the target, to within an
    eighth of the answer (finer steps would be below the assurance's noise).

    Parameters
    ----------
    evidence
        Every experiment of the study (at least two), each with its episodes.
    goal
        ``TrialGoal("p-best", 0.95)`` by default.
    assurance
        The share of imagined futures that must meet the goal.
    simulations, draws
        Imagined futures, and posterior draws per future.
    max_extra
        The most further episodes per experiment considered.
    contender_share
        Under ``p-best``, the current P(best) an experiment needs to get more episodes.
    seed
        Seed of every random stream (the result is reproducible).

    Returns
    -------
    TrialPlan
        ``extra`` (None if ``max_extra`` falls short) and every tried point.

    Raises
    ------
    AnalysisError
        Fewer than two experiments, an experiment without episodes, or a bad level.
    """
    goal = goal or TrialGoal()
    _check_inputs(evidence, assurance, simulations, draws, max_extra)
    contenders, p_best = _contenders(evidence, goal, contender_share, draws, seed)
    futures = {
        e.name: _imagine(e, simulations, max_extra, _stream(seed, 3, i))
        for i, e in enumerate(evidence)
        if e.name in contenders
    }
    # An experiment that gets no more episodes has one posterior in every future.
    fixed = {
        e.name: np.broadcast_to(
            _apr_after(e, _imagine(e, 1, 1, _stream(seed, 3, i)), 0, draws, _stream(seed, 1, i)),
            (simulations, draws),
        )
        for i, e in enumerate(evidence)
        if e.name not in contenders
    }
    tried: dict[int, TrialPoint] = {}

    def point(extra: int) -> TrialPoint:
        if extra not in tried:
            tried[extra] = _assurance_of(evidence, futures, fixed, extra, goal, draws, seed)
        return tried[extra]

    short, enough = -1, None
    for extra in [0, *(2**k for k in range(max_extra.bit_length()) if 2**k < max_extra), max_extra]:
        if point(extra).assurance >= assurance:
            enough = extra
            break
        short = extra
    # A plan to within an eighth is as precise as the assurance's own noise allows.
    while enough is not None and enough - short > max(1, enough // 8):
        middle = (short + enough) // 2
        if point(middle).assurance >= assurance:
            enough = middle
        else:
            short = middle
    points = [tried[k] for k in sorted(tried)]
    return TrialPlan(
        goal, assurance, enough, contenders, p_best, points, simulations, draws, max_extra
    )


def run_sheet_order(contenders: Sequence[str], extra: int, seed: int) -> list[tuple[int, str, int]]:
    """A randomised run order of ``extra`` episodes of each contender.

    Returns ``(run, experiment, k)`` triples: run number 1, 2, ... in the order
    to run them, and k = 1 ... ``extra`` the experiment's own new episode.  The
    order is a uniformly random permutation (seeded), so drift over the days
    of a campaign does not line up with one experiment.

    Examples
    --------
    >>> sheet = run_sheet_order(["A", "B"], 2, seed=1)
    >>> sorted((e, k) for _, e, k in sheet)
    [('A', 1), ('A', 2), ('B', 1), ('B', 2)]
    >>> [run for run, _, _ in sheet]
    [1, 2, 3, 4]
    """
    episodes = [(name, k) for name in contenders for k in range(1, extra + 1)]
    order = _stream(seed, 4).permutation(len(episodes))
    return [(run + 1, *episodes[i]) for run, i in enumerate(order)]
