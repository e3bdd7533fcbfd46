"""The Monte Carlo kernel, its running statistics and its runs to a stated precision,
against the concurrent chain, hand computations and the exact deterministic solve."""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Iterator
from typing import TypeVar

import numpy as np
import pytest

import collabassess
from collabassess.engine.select import select_variant
from collabassess.exception import ChainError
from collabassess.markov.concurrent import build_chain, network_from_lists, solve_chain
from collabassess.markov.montecarlo import (
    ChunkWork,
    RatioSums,
    TimedNetwork,
    draw_times,
    merge_all,
    ratio_interval,
    simulate_attempts,
    simulate_chunk,
)
from collabassess.markov.sequential import simulate_to_precision
from collabassess.parallel import LocalRunner

T = TypeVar("T")
R = TypeVar("R")

#: Thesis Figure 3.4 (specs/rrc-internal.yaml).
FIG34 = ("A1", "A2", "A3", "A4", "A5", "A6", "A7", "A8", "A9", "A10")
FIG34_PREDS = ((), (0,), (1,), (0,), (2, 3), (4,), (5,), (4,), (7,), (6, 8))
FIG34_TIME = [1.0, 2.0, 1.5, 3.0, 0.8, 1.1, 1.3, 0.7, 1.4, 0.9]
FIG34_R = [1, 1, 0.97, 1, 0.95, 1, 1, 1, 1, 1]
FIG34_DET = [False, False, True, False, True, False, False, False, False, False]


def timed(
    preds: Iterable[Iterable[int]],
    time: Iterable[float],
    cv: Iterable[float],
    success: Iterable[float],
    detection: Iterable[bool],
    setup: float = 1.0,
    trouble: float = 6.0,
    names: Iterable[str] | None = None,
) -> TimedNetwork:
    p = tuple(tuple(x) for x in preds)
    return TimedNetwork(
        tuple(names) if names is not None else tuple(f"A{i}" for i in range(len(p))),
        p,
        np.asarray(list(time), float),
        np.asarray(list(cv), float),
        np.asarray(list(success), float),
        np.asarray(list(detection), bool),
        setup,
        trouble,
    )


def fig34(cv: float) -> TimedNetwork:
    return timed(FIG34_PREDS, FIG34_TIME, [cv] * 10, FIG34_R, FIG34_DET, names=FIG34)


def fig34_exact(cv: float):
    net = network_from_lists(FIG34, FIG34_PREDS, FIG34_TIME, FIG34_R, FIG34_DET, [cv] * 10, 1, 6)
    return solve_chain(build_chain(net))


class ReversedRunner:
    """Computes the tasks last first (as a cluster might finish them), yields in task order."""

    def map(self, work: Callable[[T], R], tasks: Iterable[T]) -> Iterator[R]:
        done = [work(t) for t in reversed(list(tasks))]
        return iter(done[::-1])

    def close(self) -> None:
        pass


def test_running_sums_merge_to_the_interval_of_all_episodes() -> None:
    rng = np.random.default_rng(1)
    good = (rng.random(10_000) < 0.8).astype(float)
    elapsed = rng.gamma(4.0, 2.0, 10_000) + 5.0 * (1 - good)
    cuts = np.sort(rng.choice(np.arange(1, 10_000), 7, replace=False))
    parts = [
        RatioSums.of(g, x)
        for g, x in zip(np.split(good, cuts), np.split(elapsed, cuts), strict=True)
    ]
    merged = merge_all(parts)
    rate, low, high = merged.interval()
    assert merged.count == 10_000
    assert (rate[0], low[0], high[0]) == pytest.approx(ratio_interval(good, elapsed), rel=1e-12)
    whole = RatioSums.of(good, elapsed)
    assert merged.m2_x == pytest.approx(whole.m2_x, rel=1e-12)
    assert merged.c_xy == pytest.approx(whole.c_xy, rel=1e-11)
    one = RatioSums.of(good[:1], elapsed[:1]).interval()
    assert one[1][0] == -math.inf and one[2][0] == math.inf


def test_a_deterministic_time_is_its_mean_and_draws_nothing() -> None:
    rng = np.random.default_rng(4)
    state = rng.bit_generator.state
    for mean, cv, distribution in (
        (2.5, 0.0, "gamma"),
        (0.0, 1.0, "lognormal"),
        (3.0, 0.7, "deterministic"),
    ):
        assert np.array_equal(draw_times(rng, mean, cv, 5, distribution), np.full(5, mean))
    assert rng.bit_generator.state == state
    with pytest.raises(ChainError, match="distribution"):
        draw_times(rng, 1.0, 1.0, 5, "weibull")


@pytest.mark.parametrize("estimator", ["crude", "conditional"])
def test_mixed_network_draws_cv0_exactly_and_the_others_from_the_distribution(
    estimator: str,
) -> None:
    # A (2 s, cv 0) and B (exponential, mean 1) in parallel, then a zero-time join.
    # E[max(2, B)] = 2 + E[(B - 2)+] = 2 + e^-2; had A been drawn too (exponential,
    # mean 2), E[max] = 3 - 1 / (1/2 + 1) = 7/3.
    net = timed([(), (), (0, 1)], [2.0, 1.0, 0.0], [0.0, 1.0, 0.0], [1, 1, 1], [False] * 3)
    exact = 1 / (2 + math.exp(-2))
    result = simulate_attempts(net, 400_000, seed=3, estimator=estimator)
    assert result.ci_low <= exact <= result.ci_high
    assert result.ci_low > 3 / 7
    # With a check on the deterministic action (r 0.9): it fails at exactly 2 s.
    net = timed(
        [(), (), (0, 1)], [2.0, 1.0, 0.0], [0.0, 1.0, 0.0], [0.9, 1, 1], [True, False, False]
    )
    cycle = 0.1 * (2 + 7.0) + 0.9 * (2 + math.exp(-2))
    result = simulate_attempts(net, 400_000, seed=3, estimator=estimator)
    assert result.ci_low <= 0.9 / cycle <= result.ci_high
    assert result.failure_low[0] <= 0.1 / cycle <= result.failure_high[0]


def test_mixed_spec_with_time_sd_0_keeps_that_action_deterministic() -> None:
    spec = collabassess.from_dict(
        {
            "version": 1,
            "task": {"name": "mixed"},
            "agents": {"R": {"type": "robot", "manipulators": ["a", "b"]}},
            "actions": {
                "setup": {"kind": "setup", "time": 1.0},
                "fix": {"kind": "troubleshooting", "time": 6.0},
                "J": {"time": 0.5, "time_sd": 0},
                "P": {"time": 2.0, "time_sd": 0},
                "Q": {"time": 1.0, "cv": 1.0},
                "E": {"time": 0.5, "time_sd": 0},
            },
            "task_plans": {
                "P1": {"agent": "R", "lanes": {"a": ["J", "P", "E"], "b": ["J", "Q", "E"]}}
            },
        }
    )
    net = select_variant(spec, "P1").timed_network()
    assert dict(zip(net.actions, net.cv.tolist(), strict=True)) == {"J": 0, "P": 0, "Q": 1, "E": 0}
    exact = 1 / (0.5 + 2 + math.exp(-2) + 0.5)
    result = simulate_to_precision(net, 2e-3, seed=1)
    assert result.ci_low <= exact <= result.ci_high and result.stopped_by == "precision"


@pytest.mark.parametrize(
    ("cv", "estimator"), [(1.0, "crude"), (1.0, "conditional"), (0.5, "conditional")]
)
def test_apr_and_failure_flows_agree_with_the_concurrent_chain(cv: float, estimator: str) -> None:
    exact = fig34_exact(cv)  # gamma with 1/cv^2 integer is the chain's Erlang
    result = simulate_to_precision(fig34(cv), 3e-3, seed=11, estimator=estimator)
    assert result.stopped_by == "precision" and result.precision_reached <= 3e-3
    assert result.ci_low <= exact.apr <= result.ci_high
    assert result.detection_actions == ("A3", "A5")
    for flow, low, high in zip(
        exact.failure_flows, result.failure_low, result.failure_high, strict=True
    ):
        assert low <= flow <= high
    assert result.failure_flows == pytest.approx(
        [f / result.total_time for f in result.failures], rel=1e-12
    )
    assert result.episodes == sum(1 for _ in range(result.episodes))


def test_the_conditional_estimator_needs_fewer_attempts_for_tight_times() -> None:
    crude = simulate_to_precision(fig34(0.3), 2e-3, seed=2, estimator="crude")
    conditional = simulate_to_precision(fig34(0.3), 2e-3, seed=2)
    assert conditional.estimator == "conditional" and crude.estimator == "crude"
    assert conditional.episodes * 4 <= crude.episodes
    assert float(crude.good).is_integer() and all(float(f).is_integer() for f in crude.failures)


def test_same_seed_same_result_whatever_the_schedule() -> None:
    net = fig34(0.5)
    first = simulate_to_precision(net, 5e-3, seed=9, estimator="crude", chunk_episodes=4096)
    assert first.chunks > 2
    again = simulate_to_precision(
        net, 5e-3, seed=9, estimator="crude", chunk_episodes=4096, runner=ReversedRunner()
    )
    assert again == first
    fixed = simulate_attempts(net, 150_000, seed=9, runner=ReversedRunner())
    assert fixed == simulate_attempts(net, 150_000, seed=9)
    # Chunk i draws from child i whether or not other chunks ran before it.
    work = ChunkWork(net, np.random.SeedSequence(9), "gamma", "crude")
    alone = work((3, 100))
    assert alone.total_x == simulate_chunk(net, np.random.SeedSequence(9).spawn(4)[3], 100).total_x


@pytest.mark.slow
def test_local_worker_processes_give_the_same_result() -> None:
    net = fig34(0.5)
    local = simulate_to_precision(net, 5e-3, seed=9, chunk_episodes=4096)
    runner = LocalRunner(2)
    assert simulate_to_precision(net, 5e-3, seed=9, chunk_episodes=4096, runner=runner) == local


def test_stops_on_max_episodes_and_on_the_time_budget() -> None:
    net = fig34(1.0)
    capped = simulate_to_precision(net, 1e-5, seed=1, max_episodes=50_000, min_episodes=20_000)
    assert capped.stopped_by == "max_episodes" and capped.episodes == 50_000
    assert capped.precision_reached > 1e-5 and capped.precision_target == 1e-5
    assert capped.chunks == math.ceil(50_000 / 16_384)
    budget = simulate_to_precision(net, 1e-5, seed=1, time_budget=0.0)
    assert budget.stopped_by == "time_budget" and budget.episodes == 16_384
    assert budget.precision_reached == pytest.approx(
        (budget.ci_high - budget.ci_low) / 2 / budget.apr, rel=1e-12
    )
    seen: list[tuple[int, float]] = []
    simulate_to_precision(
        net, 1e-2, seed=1, min_episodes=40_000, progress=lambda n, h: seen.append((n, h))
    )
    assert seen[0][0] == 3 * 16_384 and seen[-1][1] <= 1e-2


def test_bad_arguments_are_refused() -> None:
    net = fig34(1.0)
    for kwargs, fragment in (
        ({"precision": 0.0}, "precision"),
        ({"precision": math.nan}, "precision"),
        ({"precision": 1e-3, "min_episodes": 1}, "min_episodes"),
        ({"precision": 1e-3, "max_episodes": 10}, "max_episodes"),
        ({"precision": 1e-3, "estimator": "clever"}, "estimator"),
        ({"precision": 1e-3, "distribution": "weibull"}, "distribution"),
    ):
        with pytest.raises(ChainError, match=fragment):
            simulate_to_precision(net, seed=1, **kwargs)  # type: ignore[arg-type]
    with pytest.raises(ChainError, match="estimator"):
        simulate_attempts(net, 10, seed=1, estimator="clever")


def test_a_check_that_always_fails_gives_apr_0() -> None:
    net = timed([(), (0,)], [1.0, 1.0], [1.0, 1.0], [0.0, 1.0], [True, False])
    conditional = simulate_to_precision(net, 1e-3, seed=1)
    assert conditional.apr == 0.0 and conditional.stopped_by == "precision"
    crude = simulate_to_precision(net, 1e-3, seed=1, estimator="crude", max_episodes=20_000)
    assert crude.apr == 0.0 and crude.stopped_by == "max_episodes"
    assert crude.failures == (20_000.0,)


def _coverage(estimator: str, repetitions: int) -> float:
    """Share of 95 % intervals, each from a run to 2 % precision, holding the exact APR."""
    # Two lanes, each with a check (so their order is random), then a joint action.
    preds = [(), (0,), (), (2,), (1, 3)]
    time, cv = [1.0, 0.5, 2.0, 0.4, 0.6], [1.0, 0.5, 1.0, 1.0, 0.5]
    success, detection = [1, 0.9, 1, 0.85, 1], [False, True, False, True, False]
    exact = solve_chain(
        build_chain(
            network_from_lists(
                [f"A{i}" for i in range(5)], preds, time, success, detection, cv, 1.0, 6.0
            )
        )
    ).apr
    net = timed(preds, time, cv, success, detection)
    hits = 0
    for seed in range(repetitions):
        result = simulate_to_precision(
            net, 2e-2, seed=seed, estimator=estimator, chunk_episodes=256, min_episodes=512
        )
        hits += result.ci_low <= exact <= result.ci_high
    return hits / repetitions


@pytest.mark.slow
@pytest.mark.parametrize("estimator", ["crude", "conditional"])
def test_sequential_stopping_keeps_95_percent_coverage(estimator: str) -> None:
    assert 0.92 <= _coverage(estimator, 400) <= 0.98
