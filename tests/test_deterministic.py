"""The exact solve of deterministic times against a hand computation, the Monte Carlo
(crude: within its interval; conditional: a sum of exact values) and the thesis closed form."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from collabassess.engine.check import load_spec
from collabassess.engine.evaluate import evaluate_spec
from collabassess.engine.select import select_variant
from collabassess.exception import ChainError
from collabassess.markov.chain import apr_closed_form
from collabassess.markov.deterministic import completion_times, solve_deterministic
from collabassess.markov.montecarlo import TimedNetwork, simulate_attempts
from collabassess.markov.sequential import simulate_to_precision
from tests.conftest import SPECS
from tests.test_montecarlo import timed

Z999 = 3.2905267314918945


def three_lanes() -> TimedNetwork:
    # Lanes A -> X (check at 3 s), B -> Y (check at 4.5 s), C -> Z (check at 2 s), then J.
    return timed(
        [(), (0,), (), (2,), (), (4,), (1, 3, 5)],
        [2.0, 1.0, 4.0, 0.5, 1.0, 1.0, 1.0],
        [0.0] * 7,
        [1, 0.9, 1, 0.8, 1, 0.95, 1],
        [False, True, False, True, False, True, False],
        setup=0.5,
        trouble=5.0,
        names=["A", "X", "B", "Y", "C", "Z", "J"],
    )


def test_three_lanes_by_hand() -> None:
    net = three_lanes()
    assert completion_times(net) == (2.0, 3.0, 4.0, 4.5, 1.0, 2.0, 5.5)
    solved = solve_deterministic(net)
    # Checks met in the order Z (2 s), X (3 s), Y (4.5 s).
    abort = {"Z": 0.05, "X": 0.95 * 0.1, "Y": 0.95 * 0.9 * 0.2}
    success = 0.95 * 0.9 * 0.8
    attempt = 0.05 * 2 + 0.095 * 3 + 0.171 * 4.5 + success * 5.5
    cycle = attempt + (1 - success) * 5.5
    assert solved.check_order == ("Z", "X", "Y")
    assert solved.success == pytest.approx(success, rel=1e-15)
    assert solved.attempt_time == pytest.approx(attempt, rel=1e-15)
    assert solved.cycle_time == pytest.approx(cycle, rel=1e-15)
    assert solved.apr == pytest.approx(0.684 / 6.6545, rel=1e-14)
    assert solved.detection_actions == ("X", "Y", "Z")
    assert solved.failure_flows == pytest.approx([abort[d] / cycle for d in "XYZ"], rel=1e-14)


def test_a_tie_charges_the_check_earlier_in_topological_order() -> None:
    # Two checks in parallel lanes, both complete at 2 s: the APR does not care, the
    # failure flow goes to the first one listed.
    net = timed([(), (), (0, 1)], [2.0, 2.0, 1.0], [0, 0, 0], [0.9, 0.8, 1], [True, True, False])
    solved = solve_deterministic(net)
    cycle = 0.9 * 0.8 * 3.0 + 0.1 * 2 + 0.9 * 0.2 * 2 + (1 - 0.72) * 7.0
    assert solved.apr == pytest.approx(0.72 / cycle, rel=1e-15)
    assert solved.failure_flows == pytest.approx([0.1 / cycle, 0.18 / cycle], rel=1e-15)
    for estimator in ("crude", "conditional"):
        mc = simulate_attempts(
            net, 200_000, seed=1, distribution="deterministic", estimator=estimator
        )
        for flow, low, high in zip(
            solved.failure_flows, mc.failure_low, mc.failure_high, strict=True
        ):
            assert low - 1e-12 <= flow <= high + 1e-12


def test_random_times_are_refused_unless_asked_for_the_mean_schedule() -> None:
    net = timed([(), (0,)], [1.0, 2.0], [0.0, 0.5], [0.9, 1], [True, False])
    with pytest.raises(ChainError, match="'A1' has cv > 0"):
        solve_deterministic(net)
    assert solve_deterministic(net, ignore_cv=True).apr == pytest.approx(0.9 / (0.1 * 8 + 0.9 * 3))
    # A zero-time action with a cv is still deterministic.
    timed_zero = timed([(), (0,)], [1.0, 0.0], [0.0, 0.5], [1, 1], [False, False])
    assert solve_deterministic(timed_zero).apr == 1.0
    empty = timed([(), (0,)], [0.0, 0.0], [0.0, 0.0], [1, 1], [False, False])
    with pytest.raises(ChainError, match="cycle time"):
        solve_deterministic(empty)


def test_monte_carlo_of_the_three_lanes_agrees() -> None:
    net, exact = three_lanes(), solve_deterministic(three_lanes())
    crude = simulate_attempts(net, 300_000, seed=4, distribution="deterministic")
    assert crude.ci_low <= exact.apr <= crude.ci_high
    # Conditional on the (fixed) times the attempt is averaged exactly: every chunk
    # adds the same exact values, whatever the distribution named (every cv is 0).
    for distribution in ("deterministic", "gamma"):
        conditional = simulate_to_precision(net, 1e-6, seed=4, distribution=distribution)
        assert conditional.apr == pytest.approx(exact.apr, rel=1e-12)
        assert conditional.failure_flows == pytest.approx(exact.failure_flows, rel=1e-12)
        assert conditional.stopped_by == "precision" and conditional.precision_reached < 1e-12


@st.composite
def networks(draw: st.DrawFn) -> TimedNetwork:
    """A random DAG of up to 9 actions (some zero-time), about half of them checks."""
    n = draw(st.integers(1, 9))
    preds = []
    for i in range(n):
        chosen = draw(st.sets(st.integers(0, i - 1), max_size=3)) if i else set()
        preds.append(tuple(sorted(chosen)))
    time = [draw(st.sampled_from([0.0, 0.5, 1.0, 1.7, 3.0])) for _ in range(n)]
    time[-1] = max(time[-1], 0.3)
    detection = [draw(st.booleans()) for _ in range(n)]
    success = [draw(st.sampled_from([0.0, 0.5, 0.9, 0.99, 1.0])) if d else 1.0 for d in detection]
    setup, trouble = draw(st.sampled_from([0.2, 1.0])), draw(st.sampled_from([0.5, 6.0]))
    return timed(preds, time, [0.0] * n, success, detection, setup, trouble)


@pytest.mark.slow
@settings(max_examples=60, deadline=None)
@given(networks(), st.integers(0, 2**32 - 1))
def test_random_networks_the_monte_carlo_99_9_interval_holds_the_exact_apr(
    net: TimedNetwork, seed: int
) -> None:
    exact = solve_deterministic(net)
    crude = simulate_attempts(net, 20_000, seed, distribution="deterministic")
    half = (crude.ci_high - crude.ci_low) / 2 * Z999 / 1.959963984540054
    assert abs(crude.apr - exact.apr) <= half + 1e-12 * exact.apr
    conditional = simulate_attempts(net, 1_000, seed, estimator="conditional")
    assert conditional.apr == pytest.approx(exact.apr, rel=1e-12, abs=1e-300)
    assert conditional.failure_flows == pytest.approx(exact.failure_flows, rel=1e-12, abs=1e-300)


def _random_lane(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    n = int(rng.integers(1, 10))
    time = rng.uniform(0.2, 5.0, n)
    time[rng.random(n) < 0.15] = 0.0
    time[-1] = max(time[-1], 0.1)
    detection = rng.random(n) < 0.5
    detection[-1] = False  # the thesis form lets the last sub-plan's product leave anyway
    success = np.where(detection, rng.choice([0.0, 0.3, 0.8, 0.95, 1.0], n), 1.0)
    return time, success, detection


def test_single_lanes_equal_the_thesis_closed_form() -> None:
    rng = np.random.default_rng(8)
    checked = 0
    for _ in range(300):
        time, success, detection = _random_lane(rng)
        n = len(time)
        t0, t_r = rng.uniform(0.1, 3.0), rng.uniform(0.5, 20.0)
        net = timed(
            [(i - 1,) if i else () for i in range(n)], time, [0.0] * n, success, detection, t0, t_r
        )
        # Sub-plans end at each check; tau is the critical path (on one lane, the sum).
        ends = [i for i in range(n) if detection[i]] + [n - 1]
        starts = [0] + [e + 1 for e in ends[:-1]]
        tau = np.array([time[s : e + 1].sum() for s, e in zip(starts, ends, strict=True)])
        r = np.array([np.prod(success[s : e + 1]) for s, e in zip(starts, ends, strict=True)])
        if np.any(tau <= 0):
            continue  # the thesis chain needs every sub-plan to take time
        thesis = float(apr_closed_form(tau, r, t0, t_r))
        assert solve_deterministic(net).apr == pytest.approx(thesis, rel=1e-12, abs=1e-300)
        checked += 1
    assert checked > 150
    assert math.isfinite(thesis)


def test_pih_variants_with_fixed_times_equal_the_thesis_semantics() -> None:
    # Every check of specs/pih.yaml lies on a checkpoint that all lanes pass (two-lane
    # RD included), so with deterministic times the thesis form is exact.
    spec = load_spec(SPECS / "pih.yaml")
    checked = 0
    for plan in evaluate_spec(spec).plans:
        for row in range(len(plan.variants)):
            chosen = select_variant(spec, plan.plan_id, plan.variant_dict(row))
            exact = solve_deterministic(chosen.timed_network(0.0))
            assert exact.apr == pytest.approx(float(plan.apr[row]), rel=1e-13)
            checked += 1
    assert checked == 24


def test_a_check_with_slack_before_its_checkpoint_makes_the_thesis_form_inexact() -> None:
    """The checks of kitting.yaml meet the other lanes at coordination products but end
    earlier: the concurrent attempt aborts at a failing check, the thesis form charges the
    whole sub-plan (the figures docs/model.md quotes)."""
    spec = load_spec(SPECS / "kitting.yaml")
    [plan] = evaluate_spec(spec).plans
    by_variant = {}
    for row in range(len(plan.variants)):
        variant = plan.variant_dict(row)
        chosen = select_variant(spec, plan.plan_id, variant)
        by_variant[variant["CAM2"]] = (
            float(plan.apr[row]),
            solve_deterministic(chosen.timed_network(0.0)).apr,
        )
    assert [round(x, 6) for x in by_variant[True]] == [0.068184, 0.068285]
    assert [round(x, 6) for x in by_variant[False]] == [0.063447, 0.063629]
    gaps = [100 * (exact / thesis - 1) for thesis, exact in by_variant.values()]
    assert [round(g, 2) for g in gaps] == [0.15, 0.29]


@pytest.mark.parametrize(("hold", "gap"), [(0.8, -0.32), (1.1, 0.0)])
def test_a_two_arm_cell_is_exact_under_the_thesis_form_once_its_checks_end_together(
    hold: float, gap: float
) -> None:
    """Right check 0.3 s before the left one (hold 0.8 s): the thesis form 0.32 % lower; both at
    5.5 s (hold 1.1 s): equal to the last digits."""
    from collabassess.api import from_dict
    from tests.test_sensitivity import _tied_lanes

    data = _tied_lanes(3.0)
    data["actions"]["R_Hold"]["time"] = hold
    spec = from_dict(data)
    [plan] = evaluate_spec(spec).plans
    chosen = select_variant(spec, plan.plan_id, plan.variant_dict(0))
    exact = solve_deterministic(chosen.timed_network(0.0)).apr
    thesis = float(plan.apr[0])
    assert round(100 * (thesis / exact - 1), 2) == gap
    if gap == 0.0:
        assert thesis == pytest.approx(exact, rel=1e-13)
