"""The structured PRISM export of the concurrent semantics against Storm: Storm builds the
product chain from one variable per action, and its LRA and state count must equal ours."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest

from collabassess.exception import ExportError
from collabassess.export.prism import MAX_SPLIT_CHECKS, concurrent_prism_model
from collabassess.markov.concurrent import (
    ActionNetwork,
    build_chain,
    count_states,
    network_from_lists,
    solve_chain,
)

#: Coefficients of variation below, at and above 1 (5, 3, 2, 1, 2 and 2 phases).
CVS = (0.45, 0.6, 0.8, 1.0, 1.5, 3.0)


def storm_lra(text: str, tmp: Path) -> tuple[float, int]:
    """Storm's R{"products"}=? [ LRA ] of a PRISM text, and the states it built."""
    pytest.importorskip("stormpy")
    import stormpy
    import stormpy.environments

    path = tmp / "model.prism"
    path.write_text(text)
    program = stormpy.parse_prism_program(str(path), prism_compatibility=True)
    properties = stormpy.parse_properties('R{"products"}=? [ LRA ]', program)
    model = stormpy.build_model(program, properties)
    env = stormpy.environments.Environment()
    env.solver().native().precision = stormpy.Rational("1/1000000000000000")
    result = stormpy.model_checking(model, properties[0], environment=env)
    return float(result.get_value(model.initial_states[0])), int(model.nr_states)


def can_fail(net: ActionNetwork) -> bool:
    return bool(np.any(net.detection & (net.success < 1)))


def random_network(rng: np.random.Generator) -> ActionNetwork:
    """A random DAG of 3 to 8 actions: several sources and sinks, zero-time actions and checks."""
    n = int(rng.integers(3, 9))
    preds = []
    for i in range(n):
        earlier = [p for p in range(i) if rng.random() < 0.35]
        preds.append(tuple(earlier))
    time_ = rng.uniform(0.2, 3.0, n)
    time_[rng.random(n) < 0.25] = 0.0
    if not np.any(time_ > 0):
        time_[0] = 1.0
    detection = rng.random(n) < 0.45
    success = np.where(detection, rng.choice([0.4, 0.8, 0.95, 1.0], n), 1.0)
    cv = rng.choice(CVS, n)
    names = [f"A{i}" for i in range(n)]
    t0, t_r = float(rng.uniform(0.1, 2.0)), float(rng.uniform(0.5, 9.0))
    return network_from_lists(names, preds, time_, success, detection, cv, t0, t_r)


def _check(net: ActionNetwork, tmp: Path) -> None:
    chain = build_chain(net)
    exact = solve_chain(chain).apr
    lra, states = storm_lra(concurrent_prism_model(net), tmp)
    assert lra == pytest.approx(exact, rel=1e-9)
    # count_states always counts troubleshooting; Storm only reaches it when a check can fail.
    assert (
        states
        == count_states(net) - (0 if can_fail(net) else 1)
        == chain.state_count - (0 if can_fail(net) else 1)
    )


def test_storm_equals_the_exact_apr_on_30_random_networks(tmp_path: Path) -> None:
    rng = np.random.default_rng(4242)
    zero_time_checks = 0
    for _ in range(30):
        net = random_network(rng)
        zero_time_checks += int(np.sum((net.time == 0) & net.detection & (net.success < 1)))
        _check(net, tmp_path)
    assert zero_time_checks >= 5  # the folded checks are exercised, not only timed ones


@pytest.mark.parametrize("cv", CVS)
def test_storm_on_figure_3_4_at_every_kind_of_fit(tmp_path: Path, cv: float) -> None:
    from tests.test_concurrent import fig34

    _check(fig34(cv), tmp_path)


def test_zero_time_checks_at_the_start_end_and_joining_two_lanes(tmp_path: Path) -> None:
    # S (zero-time check, no predecessor), A || B, J (zero-time check after A and B), C,
    # E (zero-time check, last): S's failure is folded into setup and every restart,
    # J's into whichever of A, B completes last, E's into C's completion.
    net = network_from_lists(
        ["S", "A", "B", "J", "C", "E"],
        [(), (0,), (0,), (1, 2), (3,), (4,)],
        [0.0, 1.0, 2.0, 0.0, 0.7, 0.0],
        [0.9, 1, 1, 0.8, 1, 0.7],
        [True, False, False, True, False, True],
        [1, 0.6, 2.0, 1, 0.8, 1],
        0.5,
        3.0,
    )
    _check(net, tmp_path)
    text = concurrent_prism_model(net)
    assert "a0" not in text and "a3" not in text and "a5" not in text  # no variable: folded


def test_too_many_joined_zero_time_checks_are_refused() -> None:
    k = MAX_SPLIT_CHECKS + 1
    # A and B in parallel, then k zero-time checks that each wait for both.
    net = network_from_lists(
        ["A", "B", *[f"C{i}" for i in range(k)]],
        [(), (), *[(0, 1)] * k],
        [1.0, 1.0, *[0.0] * k],
        [1, 1, *[0.9] * k],
        [False, False, *[True] * k],
        [1.0] * (k + 2),
        1.0,
        1.0,
    )
    with pytest.raises(ExportError, match="'A' enables 11 zero-time checks"):
        concurrent_prism_model(net)


@pytest.mark.slow
def test_storm_builds_and_solves_a_10_to_the_5_state_export_quickly(tmp_path: Path) -> None:
    from tests.test_concurrent import fig34

    net = fig34(0.09)  # 124 phases per action
    states = count_states(net)
    assert states == 93_498
    exact = solve_chain(build_chain(net)).apr
    started = time.perf_counter()
    text = concurrent_prism_model(net)
    assert len(text.splitlines()) == 72  # the docs quote it
    lra, built = storm_lra(text, tmp_path)
    assert time.perf_counter() - started < 30.0
    assert built == states and lra == pytest.approx(exact, rel=1e-9)


#: Bundled plans up to this many states are built by Storm (larger ones take minutes).
STORM_STATES = 300_000


@pytest.mark.slow
@pytest.mark.parametrize("cv", [None, 0.6, 2.0])
def test_storm_equals_the_apr_of_every_bundled_multilane_plan(tmp_path: Path, cv: float) -> None:
    # cv None: each action's own cv from the spec (defaults.cv, time_sd), else 0.6 or 2.0.
    import collabassess
    from collabassess.engine.check import load_spec
    from collabassess.engine.concurrent import EvaluationOptions, action_network
    from collabassess.engine.evaluate import evaluate_spec
    from collabassess.engine.select import select_variant
    from tests.conftest import SPECS

    options = EvaluationOptions(semantics="concurrent", cv=cv)
    checked, too_large = 0, []
    for path in sorted(SPECS.glob("*.yaml")):
        spec = load_spec(path)
        for plan in evaluate_spec(spec, options=options).plans:
            chosen = select_variant(spec, plan.plan_id, plan.variant_dict(0))
            net = action_network(chosen.timed_network(cv))
            if len(set(net.predecessors)) == len(net.predecessors) and all(
                len(p) <= 1 for p in net.predecessors
            ):
                continue  # a single lane: the thesis chain's territory
            if count_states(net, STORM_STATES) > STORM_STATES:
                too_large.append(path.name)  # answered by parts; too large for Storm here
                continue
            text = collabassess.export_variant(
                spec, "prism", task_plan=plan.plan_id, variant=plan.variant_dict(0), options=options
            )
            lra, states = storm_lra(text, tmp_path)
            assert lra == pytest.approx(float(plan.apr[0]), rel=1e-9), (path.name, plan.plan_id)
            assert states == count_states(net) - (0 if can_fail(net) else 1)
            checked += 1
    assert checked >= 5
    # pih.yaml's own cv 0.03 needs 1,112 phases per action: millions of states for Storm.
    assert set(too_large) == (set() if cv else {"pih.yaml"})
