"""Monte Carlo of the concurrent semantics, for time distributions that are not phase-type.

Attempts are simulated in vectorised chunks: every action starts when its
predecessors have finished (``finish_i = max(finish_p) + duration_i``), each
detection action d fails with probability 1 - r_d, and the attempt ends at the
first failing detection action (then troubleshooting and setup follow) or
when the last action finishes (a good product).  The checks are met in the
order of their completion times; ties (zero-time actions, deterministic
times) are broken in topological order, which changes no time, only which
check a failure is charged to.  The attempts are the renewal cycles of the
process, so with y = 1 for a good product and x the cycle time (s),

    APR = sum(y) / sum(x),    phi_d = sum(f_d) / sum(x),

f_d = 1 when the attempt fails first at d (phi_d is d's failure flow, 1/s),
each with a 95 % confidence interval from the delta method for a ratio
estimator (:class:`RatioSums`).  Setup and troubleshooting run alone after a
failed attempt and add to its cycle time, so they enter by their means
t0 + tR (replacing an independent additive term by its mean keeps E[x] and
removes its variance).

Two estimators share one kernel, both unbiased for the same E[y], E[f_d], E[x]:

* ``"crude"``: each check's success is drawn; y and f_d are 0/1.
* ``"conditional"``: the successes are averaged out given the drawn times.
  With the fallible checks met in the order j = 1..m of that attempt,
  q_j = prod_{i<j} r_i (1 - r_j) is the chance of failing first at j, and

      y = S = prod_d r_d,   f_j = q_j,   x = sum_j q_j (C_j + tR + t0) + S C_end,

  C_j the completion time of check j and C_end that of the last action.
  y is then a constant and only the times vary, so far fewer attempts reach a
  given precision; with deterministic times x is exact in one attempt.

Chunk i of attempts always draws from the seed sequence's child i, so a
result does not depend on how the chunks are scheduled (runner, processes,
machines with the same numpy build) or on the chunks before it.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from collabassess.exception import ChainError, LimitError
from collabassess.markov.limits import MAX_SIMULATED_EPISODES
from collabassess.markov.phasetype import Coxian, erlang_mixture_weights, fit_two_moments
from collabassess.parallel import Runner

__all__ = [
    "CHUNK_EPISODES",
    "DEFAULT_SHIFTS",
    "DISTRIBUTIONS",
    "ESTIMATORS",
    "MIN_SIMULATED_SUCCESS",
    "Z95",
    "ChunkWork",
    "MonteCarloResult",
    "RatioSums",
    "TimedNetwork",
    "check_options",
    "chunk_seed",
    "draw_times",
    "merge_all",
    "ratio_interval",
    "root_seed",
    "run_chunks",
    "simulate_attempts",
    "simulate_chunk",
    "simulate_cycles",
    "simulate_shifts",
    "summarise",
]

DISTRIBUTIONS = ("phase-type", "gamma", "lognormal", "deterministic")
ESTIMATORS = ("crude", "conditional")
#: Attempts simulated per chunk (and per spawned seed).
CHUNK_EPISODES = 65_536
Z95 = 1.959963984540054


@dataclass(frozen=True)
class TimedNetwork:
    """A plan's actions in topological order with mean times (s), cvs and success rates."""

    actions: tuple[str, ...]
    predecessors: tuple[tuple[int, ...], ...]
    time: NDArray[np.float64]
    cv: NDArray[np.float64]
    success: NDArray[np.float64]
    detection: NDArray[np.bool_]
    setup_time: float
    troubleshooting_time: float
    setup_cv: float = 1.0
    troubleshooting_cv: float = 1.0

    def __post_init__(self) -> None:
        for i, preds in enumerate(self.predecessors):
            if any(p >= i for p in preds):
                raise ChainError("actions must be listed in topological order")

    @property
    def detection_actions(self) -> tuple[str, ...]:
        """The detection actions' names, in topological order."""
        return tuple(a for a, d in zip(self.actions, self.detection, strict=True) if d)


@dataclass(frozen=True)
class MonteCarloResult:
    """APR (1/s) estimated from simulated attempts, with its 95 % confidence interval.

    ``good`` is the number of good products (``"crude"``) or its expectation
    given the drawn times (``"conditional"``); ``failures[d]`` likewise for
    the attempts that failed first at ``detection_actions[d]``, whose failure
    flow ``failure_flows[d]`` = failures / total_time (1/s) has the interval
    [``failure_low[d]``, ``failure_high[d]``].  ``precision_reached`` is the
    relative half-width (ci_high - ci_low) / (2 apr); ``stopped_by`` is
    "episodes" (a fixed count), "precision", "max_episodes" or "time_budget".
    """

    distribution: str
    episodes: int
    apr: float
    ci_low: float
    ci_high: float
    good: float
    seed: int
    estimator: str = "crude"
    total_time: float = math.nan
    precision_target: float | None = None
    precision_reached: float = math.inf
    stopped_by: str = "episodes"
    chunks: int = 0
    detection_actions: tuple[str, ...] = ()
    failures: tuple[float, ...] = ()
    failure_flows: tuple[float, ...] = ()
    failure_low: tuple[float, ...] = ()
    failure_high: tuple[float, ...] = ()


def check_options(distribution: str, estimator: str = "crude") -> None:
    """Raise :class:`ChainError` for an unknown distribution or estimator."""
    _check_distribution(distribution)
    _check_estimator(estimator)


def _check_distribution(distribution: str) -> None:
    if distribution not in DISTRIBUTIONS:
        raise ChainError(
            f"distribution={distribution!r} is not one of " + ", ".join(DISTRIBUTIONS),
            parameter="distribution",
        )


def _check_estimator(estimator: str) -> None:
    if estimator not in ESTIMATORS:
        raise ChainError(f"estimator={estimator!r} is not one of " + ", ".join(ESTIMATORS))


def _is_random(mean: float, cv: float, distribution: str) -> bool:
    return mean > 0 and cv > 0 and distribution != "deterministic"


def _draw_into(
    rng: np.random.Generator, out: NDArray[np.float64], mean: float, cv: float, distribution: str
) -> None:
    """Fill ``out`` with times of the given mean and cv (see :func:`draw_times`)."""
    if not _is_random(mean, cv, distribution):
        out.fill(mean)
    elif distribution == "gamma":
        shape = 1.0 / cv**2
        rng.standard_gamma(shape, out=out)
        out *= mean / shape
    elif distribution == "phase-type" and cv <= 1:
        # The Erlang mixture by its weights: no array of its k phases (1e6 for cv 0.001).
        k, p, rate = erlang_mixture_weights(mean, cv)
        phases = np.where(rng.random(out.shape) < p, k - 1.0, float(k))
        rng.standard_gamma(phases, out=out)
        out /= rate
    elif distribution == "phase-type":
        _draw_coxian(rng, out, fit_two_moments(mean, cv))
    else:
        sigma2 = math.log1p(cv**2)
        rng.standard_normal(out=out)
        out *= math.sqrt(sigma2)
        out += math.log(mean) - sigma2 / 2
        np.exp(out, out=out)


def _draw_coxian(rng: np.random.Generator, out: NDArray[np.float64], fit: Coxian) -> None:
    """Times of a Coxian: the phases passed, each exponential at its rate.

    With one rate for every phase (the Erlang mixtures below cv 1) the time is
    Gamma(N, 1/rate) for the number N of phases passed, drawn from its law
    P(N = j + 1) = reach_j (1 - continue_j); otherwise phase by phase.
    """
    rates, go_on = fit.rates, fit.continue_probability
    if np.all(rates == rates[0]):
        stop = np.append(1.0 - go_on, 1.0)
        law = fit.reach() * stop
        passed = rng.choice(len(rates), size=out.shape, p=law / law.sum()) + 1
        rng.standard_gamma(passed.astype(np.float64), out=out)
        out /= rates[0]
        return
    out.fill(0.0)
    running = np.ones(out.shape, dtype=bool)
    for j, rate in enumerate(rates):
        out[running] += rng.standard_exponential(int(running.sum())) / rate
        if j < len(go_on):
            running &= rng.random(out.shape) < go_on[j]


def draw_times(
    rng: np.random.Generator, mean: float, cv: float, size: int, distribution: str
) -> NDArray[np.float64]:
    """``size`` times with the given mean (s) and coefficient of variation.

    phase-type: the two-moment Coxian fit the exact methods solve
    (:func:`collabassess.markov.phasetype.fit_two_moments`);
    gamma: shape k = 1/cv^2, scale mean/k; lognormal: sigma^2 = ln(1 + cv^2),
    mu = ln(mean) - sigma^2 / 2; deterministic, or cv <= 0, or mean <= 0:
    exactly the mean, and no draw from ``rng``.  So each action of a network
    is drawn by its own cv: one with cv 0 (``time_sd: 0``) keeps its mean
    whatever the distribution of the others.
    """
    _check_distribution(distribution)
    out = np.empty(size)
    _draw_into(rng, out, float(mean), float(cv), distribution)
    return out


@dataclass(frozen=True)
class RatioSums:
    """Running statistics of k numerators y and one denominator x over n episodes.

    Held as the totals sum(x), sum(y) and the centred (co)moments
    M2x = sum (x - xbar)^2, M2y = sum (y - ybar)^2, Cxy = sum (y - ybar)(x - xbar):
    the five power sums sum y, sum x, sum y^2, sum x^2, sum xy in a form that
    does not cancel.  Two sets merge exactly (Chan et al.): with
    delta = mean_b - mean_a, M2 = M2_a + M2_b + delta^2 n_a n_b / n, likewise
    Cxy with delta_x delta_y, so memory is O(k) whatever n.
    """

    count: int
    total_x: float
    total_y: NDArray[np.float64]
    m2_x: float
    m2_y: NDArray[np.float64]
    c_xy: NDArray[np.float64]

    @classmethod
    def of(cls, y: NDArray[np.float64], x: NDArray[np.float64]) -> RatioSums:
        """The statistics of ``y`` (k x n, or n) and ``x`` (n)."""
        y2 = np.atleast_2d(np.asarray(y, dtype=float))
        x1 = np.asarray(x, dtype=float)
        n = len(x1)
        total_x = float(x1.sum())
        dx = x1 - total_x / n
        total_y = y2.sum(axis=1)
        dy = y2 - (total_y / n)[:, None]
        return cls(
            n,
            total_x,
            total_y,
            float((dx * dx).sum()),
            (dy * dy).sum(axis=1),
            (dy * dx).sum(axis=1),
        )

    def merge(self, other: RatioSums) -> RatioSums:
        """The statistics of both sets of episodes (exact up to rounding)."""
        na, nb = self.count, other.count
        n = na + nb
        weight = na * nb / n
        delta_x = other.total_x / nb - self.total_x / na
        delta_y = other.total_y / nb - self.total_y / na
        return RatioSums(
            n,
            self.total_x + other.total_x,
            self.total_y + other.total_y,
            self.m2_x + other.m2_x + delta_x**2 * weight,
            self.m2_y + other.m2_y + delta_y**2 * weight,
            self.c_xy + other.c_xy + delta_x * delta_y * weight,
        )

    def interval(
        self, z: float = Z95
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Ratios R_k = sum y_k / sum x and their delta-method intervals R_k +- z se_k.

        The residuals e = y - R x have mean 0, so their sample variance is
        s^2 = (M2y - 2 R Cxy + R^2 M2x) / (n - 1) and se = s sqrt(n) / sum x.
        With n < 2 the interval is (-inf, inf).
        """
        rate = self.total_y / self.total_x
        if self.count < 2:
            return rate, np.full_like(rate, -np.inf), np.full_like(rate, np.inf)
        residual = self.m2_y - 2 * rate * self.c_xy + rate**2 * self.m2_x
        se = np.sqrt(np.maximum(residual, 0.0) / (self.count - 1)) * math.sqrt(self.count)
        se /= self.total_x
        return rate, rate - z * se, rate + z * se


def ratio_interval(
    good: NDArray[np.float64], elapsed: NDArray[np.float64]
) -> tuple[float, float, float]:
    """sum(good) / sum(time) over episodes with a delta-method 95 % interval.

    The variance of the ratio estimator R = sum y / sum x is estimated from
    the residuals y - R x: se = sd(y - R x) sqrt(n) / sum(x).  The same
    interval from running sums is :meth:`RatioSums.interval`.
    """
    y = np.asarray(good, dtype=float)
    x = np.asarray(elapsed, dtype=float)
    n = len(y)
    rate = float(y.sum() / x.sum())
    if n < 2:
        return rate, -math.inf, math.inf
    se = float((y - rate * x).std(ddof=1) * math.sqrt(n) / x.sum())
    return rate, rate - Z95 * se, rate + Z95 * se


@dataclass(frozen=True)
class _Layout:
    """What the kernel needs of a network, worked out once per chunk.

    ``checks`` are the detection actions with r < 1 (the others never fail),
    ``slots`` their rows among all detection actions, ``ancestors_r[j]`` the
    product of r over the checks that precede check j in the DAG (always met
    before it), and ``unrelated[j]`` the checks neither before nor after j,
    whose order against j depends on the drawn times.
    """

    checks: tuple[int, ...]
    slots: tuple[int, ...]
    r: tuple[float, ...]
    ancestors_r: tuple[float, ...]
    unrelated: tuple[tuple[int, ...], ...]
    sinks: tuple[int, ...]
    detections: int


def _layout(net: TimedNetwork) -> _Layout:
    n = len(net.actions)
    ancestors = [0] * n
    for i, preds in enumerate(net.predecessors):
        for p in preds:
            ancestors[i] |= ancestors[p] | 1 << p
    has_successor = {p for preds in net.predecessors for p in preds}
    detections = [i for i in range(n) if net.detection[i]]
    slots = tuple(s for s, i in enumerate(detections) if net.success[i] < 1)
    checks = tuple(detections[s] for s in slots)
    r = tuple(float(net.success[i]) for i in checks)
    related = [
        [bool(ancestors[j] >> i & 1 or ancestors[i] >> j & 1) for i in checks] for j in checks
    ]
    return _Layout(
        checks,
        slots,
        r,
        tuple(
            float(math.prod(r[b] for b, i in enumerate(checks) if ancestors[j] >> i & 1))
            for j in checks
        ),
        tuple(
            tuple(b for b in range(len(checks)) if b != a and not related[a][b])
            for a in range(len(checks))
        ),
        tuple(i for i in range(n) if i not in has_successor),
        len(detections),
    )


def _finish_times(
    net: TimedNetwork, rng: np.random.Generator, size: int, distribution: str
) -> NDArray[np.float64]:
    """Completion times (s), one row per action: finish_i = max(finish_p) + duration_i."""
    finish = np.empty((len(net.actions), size))
    start = np.empty(size)
    for i, preds in enumerate(net.predecessors):
        mean, cv = float(net.time[i]), float(net.cv[i])
        row = finish[i]
        if len(preds) == 1:
            np.copyto(start, finish[preds[0]])
        elif preds:
            np.maximum(finish[preds[0]], finish[preds[1]], out=start)
            for p in preds[2:]:
                np.maximum(start, finish[p], out=start)
        if _is_random(mean, cv, distribution):
            _draw_into(rng, row, mean, cv, distribution)
            if preds:
                row += start
        elif preds:
            np.add(start, mean, out=row)
        else:
            row.fill(mean)
    return finish


def _end_times(layout: _Layout, finish: NDArray[np.float64]) -> NDArray[np.float64]:
    """C_end: the completion of the last action, the latest of the actions nothing waits for."""
    end: NDArray[np.float64] = finish[layout.sinks[0]]
    return end if len(layout.sinks) == 1 else np.asarray(finish[list(layout.sinks)].max(axis=0))


def _crude(
    net: TimedNetwork, layout: _Layout, rng: np.random.Generator, finish: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Draw each check's success: outcome rows (good, first failure per check) and cycles."""
    size = finish.shape[1]
    end = _end_times(layout, finish)
    y = np.zeros((1 + layout.detections, size))
    if not layout.checks:
        y[0] = 1.0
        return y, np.array(end)
    earliest, first = _earliest_failure(layout, rng, finish)
    aborted = np.isfinite(earliest)
    y[0] = ~aborted
    for a, slot in enumerate(layout.slots):
        y[1 + slot] = aborted & (first == a)
    recovery = net.troubleshooting_time + net.setup_time
    return y, np.where(aborted, earliest + recovery, end)


def _conditional(
    net: TimedNetwork, layout: _Layout, finish: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Average the successes out given the times: rows (S, q_j per check) and E[cycle | times]."""
    size = finish.shape[1]
    y = np.zeros((1 + layout.detections, size))
    success = math.prod(layout.r)
    y[0] = success
    cycle = success * _end_times(layout, finish)
    recovery = net.troubleshooting_time + net.setup_time
    times = finish[list(layout.checks)] if layout.checks else finish[:0]
    for a, (slot, r) in enumerate(zip(layout.slots, layout.r, strict=True)):
        reach = np.full(size, layout.ancestors_r[a], dtype=float)
        for b in layout.unrelated[a]:
            # b is met before a when it completes earlier, or at once and earlier in order.
            before = times[b] <= times[a] if b < a else times[b] < times[a]
            reach *= np.where(before, layout.r[b], 1.0)
        q = y[1 + slot]
        np.multiply(reach, 1.0 - r, out=q)
        cycle += q * (times[a] + recovery)
    return y, cycle


def simulate_chunk(
    net: TimedNetwork,
    seed: np.random.SeedSequence,
    size: int,
    distribution: str = "gamma",
    estimator: str = "crude",
) -> RatioSums:
    """The statistics of ``size`` simulated attempts drawn from ``seed``.

    Numerators: row 0 good products, row 1 + d first failures at detection
    action d (see the module docstring for both estimators); denominator the
    cycle time (s).
    """
    check_options(distribution, estimator)
    rng = np.random.default_rng(seed)
    layout = _layout(net)
    finish = _finish_times(net, rng, size, distribution)
    if estimator == "crude":
        y, cycle = _crude(net, layout, rng, finish)
    else:
        y, cycle = _conditional(net, layout, finish)
    return RatioSums.of(y, cycle)


def chunk_seed(root: np.random.SeedSequence, index: int) -> np.random.SeedSequence:
    """Child ``index`` of ``root`` (what ``root.spawn`` gives a fresh root), made directly."""
    return np.random.SeedSequence(
        root.entropy, spawn_key=(*root.spawn_key, index), pool_size=root.pool_size
    )


@dataclass(frozen=True)
class ChunkWork:
    """One network's chunk kernel as a task function: ``(index, size) -> RatioSums``.

    Picklable, so a :class:`~collabassess.parallel.Runner` can send it to
    worker processes or Dask workers; chunk i always draws from child i.
    """

    net: TimedNetwork
    root: np.random.SeedSequence = field(compare=False)
    distribution: str = "gamma"
    estimator: str = "crude"

    def __call__(self, task: tuple[int, int]) -> RatioSums:
        """Simulate chunk ``task = (index, size)``."""
        index, size = task
        return simulate_chunk(
            self.net, chunk_seed(self.root, index), size, self.distribution, self.estimator
        )


def run_chunks(
    work: ChunkWork, tasks: Iterable[tuple[int, int]], runner: Runner | None = None
) -> Iterator[RatioSums]:
    """The chunks' statistics in task order, in this process or over ``runner``."""
    if runner is None:
        return (work(task) for task in tasks)
    return runner.map(work, tasks)


def root_seed(seed: int | np.random.SeedSequence) -> np.random.SeedSequence:
    """``seed`` as a seed sequence."""
    return seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)


def summarise(
    work: ChunkWork,
    sums: RatioSums,
    chunks: int,
    stopped_by: str = "episodes",
    precision_target: float | None = None,
) -> MonteCarloResult:
    """The result of the simulated attempts whose statistics are ``sums``."""
    rate, low, high = sums.interval(Z95)
    apr = float(rate[0])
    half = float(high[0] - low[0]) / 2
    if apr > 0:
        reached = half / apr
    else:  # conditional: S = 0 exactly; crude: no good product seen yet, nothing known
        exact = work.estimator == "conditional" and half == 0 and sums.count > 1
        reached = 0.0 if exact else math.inf
    entropy = work.root.entropy if isinstance(work.root.entropy, int) else 0
    return MonteCarloResult(
        work.distribution,
        sums.count,
        apr,
        float(low[0]),
        float(high[0]),
        float(sums.total_y[0]),
        entropy,
        work.estimator,
        sums.total_x,
        precision_target,
        reached,
        stopped_by,
        chunks,
        work.net.detection_actions,
        tuple(float(v) for v in sums.total_y[1:]),
        tuple(float(v) for v in rate[1:]),
        tuple(float(v) for v in low[1:]),
        tuple(float(v) for v in high[1:]),
    )


def merge_all(parts: Iterable[RatioSums]) -> RatioSums:
    """The statistics of all parts, merged in their order."""
    total: RatioSums | None = None
    for part in parts:
        total = part if total is None else total.merge(part)
    if total is None:
        raise ChainError("no chunk was simulated")
    return total


def simulate_attempts(
    net: TimedNetwork,
    episodes: int,
    seed: int | np.random.SeedSequence,
    distribution: str = "gamma",
    progress: Callable[[int, int], None] | None = None,
    *,
    estimator: str = "crude",
    runner: Runner | None = None,
) -> MonteCarloResult:
    """Simulate ``episodes`` attempts and estimate the APR with its 95 % interval.

    Chunks of :data:`CHUNK_EPISODES` attempts (the last one shorter);
    ``progress(done, total)`` is called with the chunks done.

    Raises
    ------
    ChainError
        ``episodes`` < 2, an unknown distribution or estimator.
    """
    if episodes < 2:
        raise ChainError(
            f"episodes={episodes} is too few: at least 2 are needed for an interval",
            parameter="episodes",
        )
    if episodes > MAX_SIMULATED_EPISODES:
        raise LimitError(
            f"episodes={episodes:,} is more than the {MAX_SIMULATED_EPISODES:,} attempts one "
            "run simulates; give fewer (the interval narrows as 1/sqrt(episodes))",
            parameter="episodes",
        )
    check_options(distribution, estimator)
    chunks = -(-episodes // CHUNK_EPISODES)
    # The chunk sizes as a stream: a list of them would take memory in proportion.
    sizes = (min(CHUNK_EPISODES, episodes - k * CHUNK_EPISODES) for k in range(chunks))
    work = ChunkWork(net, root_seed(seed), distribution, estimator)

    def counted() -> Iterator[RatioSums]:
        for done, part in enumerate(run_chunks(work, enumerate(sizes), runner)):
            if progress is not None:
                progress(done + 1, chunks)
            yield part

    return summarise(work, merge_all(counted()), chunks)


#: Shifts simulated for a horizon whose chain is too large to solve.
DEFAULT_SHIFTS = 4_000
#: Below this chance that an attempt makes a product, simulating cycles is refused.
MIN_SIMULATED_SUCCESS = 1e-4


def _earliest_failure(
    layout: _Layout, rng: np.random.Generator, finish: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.intp]]:
    """Each attempt's first failing check: when it completes and which one it is.

    The time is in s (inf where no check failed); the index is into ``layout.checks``
    (0 where none failed).
    """
    size = finish.shape[1]
    earliest, first = np.full(size, np.inf), np.zeros(size, dtype=np.intp)
    if layout.checks:
        draws = rng.random((len(layout.checks), size))
        for a, (check, r) in enumerate(zip(layout.checks, layout.r, strict=True)):
            # Strictly earlier only: a tie stays with the check earlier in topological order.
            sooner = (draws[a] >= r) & (finish[check] < earliest)
            np.copyto(earliest, finish[check], where=sooner)
            first[sooner] = a
    return earliest, first


def simulate_cycles(
    net: TimedNetwork, size: int, rng: np.random.Generator, distribution: str = "phase-type"
) -> NDArray[np.float64]:
    """``size`` product cycles (s): attempts until one passes every check.

    A cycle starts when an attempt starts and ends with the good product.  An attempt
    that fails ends when its first failing check completes and costs a troubleshooting
    and a setup time (drawn with their cvs) before the next attempt; a good one ends when
    its last action completes.  These are the renewal cycles of the concurrent chain
    (every product restarts the next attempt from the same state).

    Raises
    ------
    LimitError
        An attempt succeeds with probability below :data:`MIN_SIMULATED_SUCCESS`.
    """
    check_options(distribution)
    layout = _layout(net)
    success = math.prod(layout.r)
    if success < MIN_SIMULATED_SUCCESS:
        raise LimitError(
            f"an attempt makes a product with probability {success:.3g}: too rare to simulate "
            f"shifts (at least {MIN_SIMULATED_SUCCESS:g} is needed)"
        )
    total = np.zeros(size)
    pending = np.arange(size)
    while pending.size:
        finish = _finish_times(net, rng, pending.size, distribution)
        earliest, _ = _earliest_failure(layout, rng, finish)
        good = ~np.isfinite(earliest)
        total[pending] += np.where(good, _end_times(layout, finish), earliest)
        pending = pending[~good]
        for mean, cv in (
            (net.troubleshooting_time, net.troubleshooting_cv),
            (net.setup_time, net.setup_cv),
        ):
            total[pending] += draw_times(rng, mean, cv, pending.size, distribution)
    return total


def simulate_shifts(
    net: TimedNetwork,
    seconds: float,
    shifts: int,
    rng: np.random.Generator,
    distribution: str = "phase-type",
) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """N(T) of ``shifts`` simulated shifts of ``seconds`` (s) from a cold start.

    Each shift starts with a setup time, then runs product cycles
    (:func:`simulate_cycles`) back to back; N(T) counts the cycles that end by T.
    Returns the counts and every cycle drawn (each shift's last one ends after T,
    drawn whole, so the cycles are an unbiased sample of the cycle time by Wald's
    identity).
    """
    clock = draw_times(rng, net.setup_time, net.setup_cv, shifts, distribution)
    counts = np.zeros(shifts, dtype=np.int64)
    drawn: list[NDArray[np.float64]] = []
    alive = np.flatnonzero(clock <= seconds)
    while alive.size:
        cycles = simulate_cycles(net, alive.size, rng, distribution)
        drawn.append(cycles)
        clock[alive] += cycles
        counts[alive] += clock[alive] <= seconds
        alive = alive[clock[alive] <= seconds]
    if not drawn:  # every setup outlasted the shift: the cycle law still gives the limits
        drawn.append(simulate_cycles(net, shifts, rng, distribution))
    return counts, np.concatenate(drawn)
