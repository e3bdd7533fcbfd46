"""The segmented exact solver against independent oracles: the full product chain (renewal and
pi Q = 0), the thesis closed form on one lane, quadrature of E[max], the deterministic limit
and Monte Carlo."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from collabassess.engine.check import load_spec
from collabassess.engine.concurrent import action_network
from collabassess.engine.evaluate import evaluate_spec
from collabassess.engine.select import select_variant
from collabassess.exception import ChainError
from collabassess.markov import segmented
from collabassess.markov.chain import apr_closed_form
from collabassess.markov.concurrent import (
    ActionNetwork,
    StateSpaceTooLarge,
    attempt_statistics,
    build_chain,
    count_states,
    network_from_lists,
    solve_chain,
    solve_chain_explicit,
)
from collabassess.markov.montecarlo import TimedNetwork, simulate_attempts
from collabassess.markov.segmented import segment_blocks, solve_segmented
from tests.conftest import SPECS, run_cli
from tests.test_concurrent import fig34

SMALL = 20_000  # the full chain is the oracle up to this many states
RANDOM = 5_000  # random plans (drawn by hypothesis) up to this size
BUNDLED = 6_000  # bundled variants at their own cv up to this size, else at cv 0.5 or 1


@pytest.fixture(autouse=True)
def _fresh_cache() -> None:
    segmented._CACHE.clear()  # every test solves its blocks itself


def assert_equal_to_full_chain(net: ActionNetwork, rel: float = 1e-10) -> None:
    """APR and every failure flow of the segmented solve equal the full chain's (two solves)."""
    chain = build_chain(net)
    seg = solve_segmented(net)
    scale = max(float(np.max(seg.failure_flows, initial=0.0)), seg.apr, 1e-300)
    for full in (solve_chain(chain), solve_chain_explicit(chain)):
        assert seg.apr == pytest.approx(full.apr, rel=rel, abs=1e-14 * scale)
        assert seg.failure_flows == pytest.approx(full.failure_flows, rel=rel, abs=1e-14 * scale)
    assert seg.failure_flows.sum() * seg.cycle_time == pytest.approx(
        1 - seg.success, rel=1e-12, abs=1e-14
    )
    assert seg.neglected_probability < 1e-13
    assert seg.neglected_time <= 1e-13 * seg.attempt_time


# --- blocks ---------------------------------------------------------------------------------


def test_figure_3_4_splits_at_its_three_synchronisation_points() -> None:
    blocks = segment_blocks(fig34(1.0))
    assert [b.kind for b in blocks] == ["single", "chains", "single", "chains", "single"]
    assert blocks[1].branches == ((1, 2), (3,)) and blocks[3].branches == ((5, 6), (7, 8))
    assert [b.members for b in blocks] == [(0,), (1, 2, 3), (4,), (5, 6, 7, 8), (9,)]


def test_an_inner_barrier_makes_a_product_chain_block() -> None:
    # Three lanes; lanes 0 and 1 meet at a barrier half-way, lane 2 runs alongside.
    preds = [(), (), (), (0, 1), (0, 1), (2,), (3, 4, 5)]
    net = network_from_lists(
        [f"A{i}" for i in range(7)], preds, [1, 2, 1.5, 1, 0.5, 3, 1], [1] * 7, [False] * 7,
        [0.5] * 7, 1.0, 2.0,
    )  # fmt: skip
    kinds = [(b.kind, b.members) for b in segment_blocks(net)]
    assert kinds == [("product-chain", (0, 1, 2, 3, 4, 5)), ("single", (6,))]
    assert_equal_to_full_chain(net)
    assert solve_segmented(net).blocks[0].sizes == (count_states(replace_block(net, 6)),)


def replace_block(net: ActionNetwork, n: int) -> ActionNetwork:
    """The first n actions of a network (whose first n actions are closed under predecessors)."""
    return replace(
        net,
        actions=net.actions[:n],
        predecessors=net.predecessors[:n],
        time=net.time[:n],
        success=net.success[:n],
        detection=net.detection[:n],
        phase_types=net.phase_types[:n],
    )


def test_redundant_predecessors_do_not_hide_chains() -> None:
    # A2 waits for A0 and A1, but A1 waits for A0 already: A0 -> A1 -> A2 is a chain.
    net = network_from_lists(
        ["A0", "A1", "A2", "B"], [(), (0,), (0, 1), ()], [1, 1, 1, 2], [1] * 4, [False] * 4,
        [0.5] * 4, 1.0, 1.0,
    )  # fmt: skip
    (block,) = segment_blocks(net)
    assert block.kind == "chains" and block.branches == ((0, 1, 2), (3,))
    assert_equal_to_full_chain(net)


def test_actions_out_of_topological_order_are_refused() -> None:
    net = network_from_lists(
        ["A", "B"], [(1,), ()], [1, 1], [1, 1], [False, False], [1, 1], 1.0, 1.0
    )
    with pytest.raises(ChainError, match="topological"):
        solve_segmented(net)


def test_a_product_block_over_the_limit_is_refused_with_its_actions() -> None:
    preds = [(), (), (), (0, 1), (0, 1), (2,), (3, 4, 5)]
    net = network_from_lists(
        [f"A{i}" for i in range(7)], preds, [1, 2, 1.5, 1, 0.5, 3, 1], [1] * 7, [False] * 7,
        [0.1] * 7, 1.0, 2.0,
    )  # fmt: skip
    with pytest.raises(StateSpaceTooLarge, match=r"A0, A1, A2, A3, A4, A5 .* Monte Carlo"):
        solve_segmented(net, max_states=5_000)
    assert issubclass(StateSpaceTooLarge, ChainError)


# --- against the full chain -----------------------------------------------------------------


@pytest.mark.parametrize("cv", [2.0, 1.0, 0.7, 0.5, 0.3, 0.2])
def test_figure_3_4_equals_the_full_chain(cv: float) -> None:
    assert_equal_to_full_chain(fig34(cv))
    solved = solve_segmented(fig34(cv))
    assert solved.method.startswith("exact: 5 blocks at synchronisation points")
    assert solved.size == sum(sum(b.sizes) for b in solved.blocks)


def _bundled_networks() -> list[tuple[str, ActionNetwork]]:
    found = []
    for path in sorted(SPECS.glob("*.yaml")):
        spec = load_spec(path)
        for plan in evaluate_spec(spec).plans:
            for row in range(len(plan.variants)):
                variant = plan.variant_dict(row)
                chosen = select_variant(spec, plan.plan_id, variant)
                for cv in (None, 0.5, 1.0):
                    net = action_network(chosen.timed_network(cv))
                    if count_states(net, BUNDLED) <= BUNDLED:
                        found.append((f"{path.stem}/{plan.plan_id}/{variant}/cv={cv}", net))
                        break
    return found


def test_every_bundled_plan_equals_the_full_chain() -> None:
    networks = _bundled_networks()
    multilane = [n for _, n in networks if any(b.kind != "single" for b in segment_blocks(n))]
    assert len(networks) == 40 and len(multilane) == 27  # every variant of every spec
    for label, net in networks:
        try:
            assert_equal_to_full_chain(net)
        except AssertionError as error:
            raise AssertionError(label) from error


@st.composite
def random_plans(draw: st.DrawFn, lanes: int | None = None) -> ActionNetwork:
    """Two or three lanes with joint actions, barriers among some or all lanes, zero-time
    actions, checks with r in {0, 0.5, 0.9, 1} and cvs from 0.5 to 2."""
    lanes = lanes or draw(st.integers(2, 3))
    last: list[tuple[int, ...]] = [()] * lanes  # each lane's latest action (none yet: ())
    waiting: list[tuple[int, ...]] = [()] * lanes  # a barrier the lane's next action waits for
    preds: list[tuple[int, ...]] = []
    for _ in range(draw(st.integers(2, 4 * lanes - 3))):
        kind = draw(st.sampled_from(["action", "action", "joint", "barrier"]))
        subset = sorted(set(draw(st.lists(st.integers(0, lanes - 1), min_size=1, max_size=3))))
        if kind == "barrier":
            members = tuple(sorted({a for k in subset for a in last[k]}))
            for k in subset:
                waiting[k] = members
            continue
        lanes_of = subset if kind == "joint" else subset[:1]
        found = {a for k in lanes_of for a in waiting[k] + last[k]}
        preds.append(tuple(sorted(found)))
        for k in lanes_of:
            last[k], waiting[k] = (len(preds) - 1,), ()
    if not preds:
        preds.append(())
    n = len(preds)
    time = [draw(st.sampled_from([0.0, 0.4, 1.0, 1.7, 3.0])) for _ in range(n)]
    if not any(time):
        time[0] = 1.0
    detection = [draw(st.booleans()) for _ in range(n)]
    success = [draw(st.sampled_from([0.0, 0.5, 0.9, 1.0])) if d else 1.0 for d in detection]
    cv = [draw(st.sampled_from([0.5, 0.7, 1.0, 1.5, 2.0])) for _ in range(n)]
    names = [f"A{i}" for i in range(n)]
    return network_from_lists(names, preds, time, success, detection, cv, 0.7, 3.0)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(random_plans())
def test_random_multilane_plans_equal_the_full_chain(net: ActionNetwork) -> None:
    if count_states(net, RANDOM) > RANDOM:
        return
    assert_equal_to_full_chain(net)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(random_plans(lanes=3))
def test_random_three_lane_plans_equal_the_full_chain(net: ActionNetwork) -> None:
    # Barriers and joints among two of three lanes: blocks solved by their own product chain.
    if count_states(net, RANDOM) > RANDOM:
        return
    assert_equal_to_full_chain(net)


def test_zero_time_checks_at_a_block_start_fail_in_the_builders_order() -> None:
    # Two zero-time checks start two chains at once; the first listed fails first.
    net = network_from_lists(
        ["C1", "C2", "A", "B", "D"], [(), (), (0,), (1,), (2, 3)], [0, 0, 1.0, 2.0, 0],
        [0.8, 0.5, 1, 1, 0.9], [True, True, False, False, True], [1, 1, 0.5, 0.5, 1], 1.0, 4.0,
    )  # fmt: skip
    assert_equal_to_full_chain(net)
    aborts = solve_segmented(net).abort_probabilities
    assert aborts[:2] == pytest.approx([0.2, 0.8 * 0.5], rel=1e-15)
    assert aborts[2] == pytest.approx(0.8 * 0.5 * 0.1, rel=1e-15)


def test_attempt_statistics_subtract_the_next_attempts_start_failures() -> None:
    net = network_from_lists(
        ["C", "A", "B"], [(), (0,), (0,)], [0, 1.0, 2.0], [0.7, 0.9, 1], [True, True, False],
        [1, 1, 1], 1.0, 3.0,
    )  # fmt: skip
    chain = build_chain(net)
    stats = attempt_statistics(chain)
    # C fails at once (0.3); else exponential A (mean 1, a check) and B (mean 2) race:
    # E = E[min] + P(A first) r_A E[B] + P(B first) E[A] = 2/3 + (2/3) 0.9 2 + (1/3) 1 = 2.2.
    assert stats.success == pytest.approx(0.7 * 0.9, rel=1e-14)
    assert stats.abort_probabilities == pytest.approx([0.3, 0.7 * 0.1], rel=1e-14)
    assert stats.attempt_time == pytest.approx(0.7 * 2.2, rel=1e-14)
    cycle = stats.attempt_time + (1 - stats.success) * 4.0
    assert solve_chain(chain).apr == pytest.approx(stats.success / cycle, rel=1e-13)
    assert solve_segmented(net).apr == pytest.approx(stats.success / cycle, rel=1e-13)


# --- closed forms and limits ----------------------------------------------------------------


def test_a_single_lane_equals_the_thesis_closed_form_to_1e12() -> None:
    rng = np.random.default_rng(7)
    checked = 0
    for _ in range(200):
        n = int(rng.integers(1, 9))
        time = rng.uniform(0.2, 5.0, n)
        time[rng.random(n) < 0.15] = 0.0
        if not np.any(time > 0):
            time[0] = 1.0
        detection = rng.random(n) < 0.5
        detection[-1] = False
        success = np.where(detection, rng.choice([0.0, 0.3, 0.8, 0.95, 1.0], n), 1.0)
        cv = rng.choice([1.0, 0.5, 0.35, 2.0, 0.05], n)
        t0, t_r = rng.uniform(0.1, 3.0), rng.uniform(0.5, 20.0)
        preds = [(i - 1,) if i else () for i in range(n)]
        net = network_from_lists(
            [f"A{i}" for i in range(n)], preds, time, success, detection, cv, t0, t_r
        )
        ends = [i for i in range(n) if detection[i]] + [n - 1]
        starts = [0] + [e + 1 for e in ends[:-1]]
        tau = np.array([time[s : e + 1].sum() for s, e in zip(starts, ends, strict=True)])
        r = np.array([np.prod(success[s : e + 1]) for s, e in zip(starts, ends, strict=True)])
        if np.any(tau <= 0):
            continue
        thesis = float(apr_closed_form(tau, r, t0, t_r))
        assert solve_segmented(net).apr == pytest.approx(thesis, rel=1e-12, abs=1e-300)
        checked += 1
    assert checked > 120


@pytest.mark.parametrize(
    ("k1", "k2", "m1", "m2"), [(3, 5, 1.0, 1.4), (40, 25, 2.0, 2.1), (1, 1, 1, 2)]
)
def test_two_erlang_actions_take_the_expected_maximum_by_quadrature(
    k1: int, k2: int, m1: float, m2: float
) -> None:
    from scipy import integrate, stats

    net = network_from_lists(
        ["A", "B"], [(), ()], [m1, m2], [1, 1], [False, False],
        [1 / math.sqrt(k1), 1 / math.sqrt(k2)], 1.0, 1.0,
    )  # fmt: skip
    solved = solve_segmented(net)
    assert solved.blocks[0].kind == "chains" and solved.success == 1.0

    def not_both_done(t: float) -> float:
        return 1.0 - stats.gamma.cdf(t, k1, scale=m1 / k1) * stats.gamma.cdf(t, k2, scale=m2 / k2)

    expected, error = integrate.quad(not_both_done, 0, np.inf, epsabs=1e-14, epsrel=1e-13)
    assert error < 1e-11
    assert solved.attempt_time == pytest.approx(expected, rel=1e-10)
    assert solved.apr == pytest.approx(1 / expected, rel=1e-10)


def test_cv_002_tends_to_the_deterministic_apr() -> None:
    # Checks only on checkpoints: C1 after the parallel arms, C2 at the end.
    # Deterministic: E = 1 + max(2 + 3, 4) + 0.5 + r1 (1.5 + 0.5) + (1 - r1 r2)(tR + t0).
    names = ["S", "A1", "A2", "B", "C1", "D", "C2"]
    preds = [(), (0,), (1,), (0,), (2, 3), (4,), (5,)]
    time = [1.0, 2.0, 3.0, 4.0, 0.5, 1.5, 0.5]
    det = [False, False, False, False, True, False, True]
    r1, r2, t0, t_r = 0.9, 0.8, 2.0, 10.0
    success = [1, 1, 1, 1, r1, 1, r2]
    by_hand = 1 + 5 + 0.5 + r1 * 2.0 + (1 - r1 * r2) * (t0 + t_r)
    errors = []
    for cv in (0.1, 0.05, 0.02):
        net = network_from_lists(names, preds, time, success, det, [cv] * 7, t0, t_r)
        errors.append(abs(solve_segmented(net).apr / (r1 * r2 / by_hand) - 1))
    assert errors[0] > errors[1] > errors[2]
    assert errors[2] < 1e-9  # the arms end a second (9 sd) apart: E[max] - 5 is negligible


def test_failure_flows_sum_to_the_failures_per_cycle() -> None:
    net = fig34(0.3)
    solved = solve_segmented(net)
    assert solved.detection_actions == ("A3", "A5")
    assert solved.success == pytest.approx(0.97 * 0.95, rel=1e-15)
    assert solved.cycle_time == pytest.approx(
        solved.attempt_time + (1 - solved.success) * 7.0, rel=1e-15
    )
    assert solved.apr == pytest.approx(solved.success / solved.cycle_time, rel=1e-15)
    assert solved.failure_flows.sum() * solved.cycle_time == pytest.approx(
        1 - solved.success, rel=1e-13
    )
    assert solved.abort_probabilities == pytest.approx(
        solved.failure_flows * solved.cycle_time, rel=1e-15
    )


def test_repeated_blocks_come_from_the_cache_unchanged() -> None:
    net = fig34(0.12)
    first = solve_segmented(net)
    assert len(segmented._CACHE) == 5
    again = solve_segmented(net)
    assert again.apr == first.apr and np.array_equal(again.failure_flows, first.failure_flows)
    # Renaming actions or changing t0 and tR reuses every block.
    other = replace(net, actions=tuple(a + "'" for a in net.actions), setup_time=5.0)
    assert solve_segmented(other).attempt_time == first.attempt_time
    assert len(segmented._CACHE) == 5


@pytest.mark.slow
def test_monte_carlo_contains_the_exact_apr_at_cv_005_on_three_lanes() -> None:
    net = three_lane_cell(0.05)
    exact = solve_segmented(net)
    assert exact.blocks[0].kind == "chains" and len(exact.blocks[0].sizes) == 3
    timed = TimedNetwork(
        net.actions, net.predecessors, net.time, np.full(len(net.actions), 0.05), net.success,
        net.detection, net.setup_time, net.troubleshooting_time,
    )  # fmt: skip
    simulated = simulate_attempts(timed, 400_000, seed=17)
    half = (simulated.ci_high - simulated.ci_low) / 2 * 3.2905 / 1.959964  # 99.9 %
    assert abs(simulated.apr - exact.apr) <= half
    assert half < 0.01 * exact.apr


def three_lane_cell(cv: float) -> ActionNetwork:
    """R1: pick1 place1 home1; R2: pick2 check2* place2 home2; H: prep hold inspect* pass,
    with coordination [[home1, home2, hold]] (inspect waits for all three)."""
    names = ["pick1", "place1", "home1", "pick2", "check2", "place2", "home2", "prep", "hold"]
    names += ["inspect", "pass"]
    preds = [(), (0,), (1,), (), (3,), (4,), (5,), (), (7,), (2, 6, 8), (9,)]
    time = [2.0, 1.5, 1.2, 2.2, 0.8, 1.6, 1.2, 3.0, 1.5, 1.0, 0.8]
    det = [False, False, False, False, True, False, False, False, False, True, False]
    success = [1, 1, 1, 1, 0.95, 1, 1, 1, 1, 0.9, 1]
    return network_from_lists(names, preds, time, success, det, [cv] * 11, 2.0, 12.0)


def test_the_three_lane_cell_at_cv_05_equals_the_full_chain() -> None:
    net = three_lane_cell(0.5)
    assert [b.kind for b in segment_blocks(net)] == ["chains", "single", "single"]
    assert_equal_to_full_chain(net)


# --- the work limit, checked before any step ---------------------------------------------------


def _two_lanes(cv: float) -> ActionNetwork:
    return network_from_lists(
        ["A", "B", "C"], [(), (0,), ()], [2.0, 1.5, 3.0], [1, 0.9, 1], [False, True, False],
        [cv] * 3, 1.0, 2.0,
    )  # fmt: skip


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    st.lists(st.tuples(st.floats(0.2, 4.0), st.floats(0.05, 0.6)), min_size=2, max_size=4),
    st.booleans(),
)
def test_lane_steps_match_their_estimate(actions: list[tuple[float, float]], same: bool) -> None:
    """The estimate n* (the 1 - EPS_STEPS quantile of the step count) against the steps
    really taken, for actions of one cv (Erlang lanes of equal rates take exactly their
    phase count) and of mixed cvs (the slowest phase's geometric tail)."""
    n = len(actions)
    times = [t for t, _ in actions]
    cvs = [actions[0][1]] * n if same else [c for _, c in actions]
    net = network_from_lists(
        [f"A{i}" for i in range(n)], [(), *[(i,) for i in range(n - 1)]], times, [1] * n,
        [False] * n, cvs, 1.0, 1.0,
    )  # fmt: skip
    _, expected_steps, work = segmented._lane_work(net, range(n))
    taken = len(segmented._branch_lane(net, range(n)).run)
    assert 0.2 * expected_steps <= taken <= 1.2 * expected_steps + 10
    assert work >= taken * sum(segmented._phase_type(net, i).phase_count for i in range(n))


def test_a_variant_above_the_work_limit_is_refused_before_any_step(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    def stepped(*_: object) -> None:
        raise AssertionError("a lane chain was stepped")

    net = _two_lanes(0.004)  # 62,500 phases per action
    assert segmented.chains_work(net, segment_blocks(net)[0].branches) > segmented.MAX_WORK
    monkeypatch.setattr(segmented, "_branch_lane", stepped)
    with pytest.raises(StateSpaceTooLarge, match=r"about .* array operations .* Monte Carlo") as e:
        solve_segmented(net)
    assert e.value.parameter == "method" and "array operations" in e.value.reason


def test_blocks_already_solved_do_not_count_against_the_work_limit(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    net = _two_lanes(0.1)
    segmented._CACHE.clear()
    first = solve_segmented(net).apr
    monkeypatch.setattr(segmented, "MAX_WORK", 0.0)
    assert solve_segmented(net).apr == first  # cached: nothing left to do
    segmented._CACHE.clear()
    with pytest.raises(StateSpaceTooLarge):
        solve_segmented(net)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.floats(1.0, 20.0), st.floats(0.02, 0.5), st.floats(0.4, 1.0))
def test_a_combination_runs_as_long_as_its_longer_lane(
    long_time: float, short_time: float, cv: float
) -> None:
    """A long slow lane beside a short fast one: the combination steps at the summed rate
    until the long lane ends, far more than the two lanes' steps added (which the estimate
    used to be, so a 4 h cure beside a 2 ms tap was solved for hours instead of refused)."""
    net = network_from_lists(
        ["L", "S"], [(), ()], [long_time, short_time], [1, 1], [False, False], [cv, cv],
        1.0, 1.0,
    )  # fmt: skip
    rate = sum(segmented._lane_work(net, [i])[0] for i in (0, 1))
    duration = max(segmented.lane_time(net, [i]) for i in (0, 1))
    estimate = segmented.combination_steps(rate, duration)
    taken = len(
        segmented._combine(segmented._branch_lane(net, [0]), segmented._branch_lane(net, [1])).run
    )
    assert 0.2 * estimate <= taken <= 1.2 * estimate + 10
    assert segmented.chains_work(net, [[0], [1]]) >= taken


def test_a_long_cure_beside_a_fast_tap_is_refused_before_any_step_and_simulated(
    tmp_path: Path,
) -> None:
    """The new user's cell: 4 h of cure (cv 0.05) beside a 2 ms tap (its estimate 6e10)."""
    spec = tmp_path / "scale.yaml"
    spec.write_text(
        "version: 1\ntask: {name: scale}\nagents: {R: {type: robot, manipulators: [l, r]}}\n"
        "actions:\n  su: {kind: setup, time: 3600}\n  ts: {kind: troubleshooting, time: 7200}\n"
        "  cure: {time: 14400, cv: 0.05}\n  tap: {time: 0.002, cv: 0.5}\n"
        "  chk: {time: 0.05, success: 0.999, detection: true, cv: 0.2}\n"
        "  mv: {time: 1.5, cv: 0.1}\n  fin: {time: 10, cv: 0.1}\n"
        "  fchk: {time: 2, success: 0.97, detection: true}\n  out: {time: 1}\n"
        "task_plans:\n  P: {agent: R, lanes: {l: [cure, fin, fchk, out], r: [tap, chk, mv, fin]}}\n"
        "economics: {profit_per_product: 500, interest_rate: 0, periods: 0}\n"
    )
    exact = run_cli("evaluate", str(spec), "--semantics", "concurrent", "--method", "exact")
    assert exact.returncode == 2 and "array operations" in exact.stderr
    auto = run_cli("evaluate", str(spec), "--semantics", "concurrent", "-f", "json", "-q")
    assert auto.returncode == 0, auto.stderr
    (result,) = json.loads(auto.stdout)["results"]
    low, high = result["apr_ci"]
    assert result["method"] == "monte-carlo" and low < 6.5776e-5 < high  # 2e6 simulated attempts
