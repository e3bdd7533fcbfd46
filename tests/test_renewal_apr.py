"""The APR from the transitions alone (no matrices, no scipy) against the assembled chain.

``renewal_apr`` is what ``validate``'s semantics-gap check uses; it must give
the APR of :func:`solve_chain` on the assembled chain (the same argument, a
different order of additions) and of :func:`solve_chain_explicit` (pi Q = 0
from the generator, an independent solve) on any action network.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from collabassess.engine.concurrent import exact_concurrent_apr, solve_variant
from collabassess.exception import ChainError, StateSpaceTooLarge
from collabassess.markov.concurrent import (
    build_chain,
    network_from_lists,
    renewal_apr,
    renewal_aprs,
    solve_chain,
    solve_chain_explicit,
)
from collabassess.markov.montecarlo import TimedNetwork

ROOT = Path(__file__).resolve().parents[1]

#: cvs above 1 give two-phase Coxians that complete from either phase; below, Erlang-like chains.
CVS = st.sampled_from([0.45, 0.6, 0.8, 1.0, 1.5, 2.5])


@st.composite
def action_networks(draw: st.DrawFn) -> dict:
    """A random DAG of 1-6 actions: zero times, checks anywhere, any fit."""
    n = draw(st.integers(1, 6))
    predecessors = [
        tuple(sorted(draw(st.sets(st.integers(0, i - 1), max_size=2)))) if i else ()
        for i in range(n)
    ]
    detection = [draw(st.booleans()) for _ in range(n)]
    time = [draw(st.sampled_from([0.0, 0.5, 1.0, 2.5, 7.0])) for _ in range(n)]
    time[-1] = time[-1] or 1.0  # a plan of zero-time actions has no finite APR
    return {
        "actions": [f"a{i}" for i in range(n)],
        "predecessors": predecessors,
        "time": time,
        "success": [draw(st.sampled_from([0.0, 0.3, 0.9, 1.0])) if d else 1.0 for d in detection],
        "detection": detection,
        "cv": [draw(CVS) for _ in range(n)],
        "setup_time": draw(st.sampled_from([0.5, 1.0, 4.0])),
        "troubleshooting_time": draw(st.sampled_from([1.0, 3.0, 20.0])),
    }


@settings(max_examples=150, deadline=None)
@given(action_networks())
def test_the_apr_from_transitions_equals_the_assembled_chains(lists: dict) -> None:
    net = network_from_lists(**lists)
    chain = build_chain(net)
    renewal = solve_chain(chain).apr
    assert renewal_apr(net) == pytest.approx(renewal, rel=1e-12, abs=1e-300)
    assert renewal_apr(net) == pytest.approx(solve_chain_explicit(chain).apr, rel=1e-9, abs=1e-15)


def test_a_start_that_always_fails_gives_no_product() -> None:
    net = network_from_lists(
        ["S", "A"], [(), (0,)], [0.0, 1.0], [0.0, 1.0], [True, False], [1.0, 1.0], 1.0, 3.0
    )
    assert renewal_apr(net) == 0.0 == solve_chain(build_chain(net)).apr


def _timed(cv: float) -> TimedNetwork:
    return TimedNetwork(
        ("A", "B", "C"),
        ((), (), (0, 1)),
        np.array([2.0, 3.0, 1.0]),
        np.full(3, cv),
        np.array([1.0, 1.0, 0.95]),
        np.array([False, False, True]),
        1.0,
        10.0,
    )


def test_the_engine_gives_solve_variants_apr_and_its_refusals() -> None:
    assert exact_concurrent_apr(_timed(0.4)) == pytest.approx(
        solve_variant(_timed(0.4)).solution.apr, rel=1e-12
    )
    for small in (5, 40):  # one action's phases alone, then the whole chain, too many
        with pytest.raises(StateSpaceTooLarge) as refused:
            exact_concurrent_apr(_timed(0.2), max_states=small)
        with pytest.raises(StateSpaceTooLarge) as expected:
            solve_variant(_timed(0.2), max_states=small)
        assert str(refused.value) == str(expected.value)


@pytest.mark.parametrize("spec", ["specs/hrc-screwing.yaml", "specs/pih.yaml"])
def test_validating_a_spec_with_lanes_loads_no_scipy(spec: str) -> None:
    """The gap check solves concurrent chains without scipy.sparse (0.15 s of its import)."""
    probe = (
        "import sys\n"
        "from collabassess.engine.check import validate_files\n"
        f"outcome = validate_files([{spec!r}])\n"
        "assert not outcome.unusable\n"
        "assert 'collabassess.engine.concurrent' in sys.modules\n"
        "print(' '.join(m for m in sys.modules if m.startswith('scipy')))\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", probe], cwd=ROOT, capture_output=True, text=True, check=True
    )
    assert done.stdout.split() == []


def _timed_from(lists: dict) -> TimedNetwork:
    return TimedNetwork(
        tuple(lists["actions"]),
        tuple(lists["predecessors"]),
        np.array(lists["time"], dtype=float),
        np.array(lists["cv"], dtype=float),
        np.array(lists["success"], dtype=float),
        np.array(lists["detection"], dtype=bool),
        lists["setup_time"],
        lists["troubleshooting_time"],
    )


@settings(max_examples=80, deadline=None)
@given(action_networks(), st.sampled_from(["auto", "exact"]), st.sampled_from([3, 40, 2_000]))
def test_the_apr_alone_is_the_answers_apr(lists: dict, method: str, max_states: int) -> None:
    """What a bootstrap or a what-if search solves many times: the same APR as the answer
    (which assembles the chain, or cuts it into parts beyond max_states), or the same refusal."""
    from collabassess.engine.methods import answer_variant, variant_apr
    from collabassess.engine.options import EvaluationOptions
    from collabassess.exception import ExactUnavailable

    net = _timed_from(lists)
    options = EvaluationOptions(semantics="concurrent", method=method, max_states=max_states)
    try:
        expected = answer_variant(net, options).apr
    except ExactUnavailable as refused:
        with pytest.raises(ExactUnavailable) as also:
            variant_apr(net, options)
        assert str(also.value) == str(refused)
        return
    assert variant_apr(net, options) == pytest.approx(expected, rel=1e-12, abs=1e-300)


@st.composite
def batches(draw: st.DrawFn) -> list[dict]:
    """Networks of one structure (other times and success rates) and, now and then, another."""
    base = draw(action_networks())
    out = []
    for _ in range(draw(st.integers(1, 5))):
        other = dict(base)
        scale = st.sampled_from([0.3, 0.9, 1.0, 2.2])
        other["time"] = [t * draw(scale) for t in base["time"]]
        other["success"] = [
            r if r in (0.0, 1.0) else draw(st.sampled_from([0.05, 0.5, 0.97]))
            for r in base["success"]
        ]
        other["setup_time"] = base["setup_time"] * draw(scale)
        out.append(other)
    if draw(st.booleans()):
        out.insert(draw(st.integers(0, len(out))), draw(action_networks()))
    return out


@settings(max_examples=120, deadline=None)
@given(batches())
def test_networks_enumerated_together_have_each_their_own_apr(lists: list[dict]) -> None:
    nets = [network_from_lists(**each) for each in lists]
    together = renewal_aprs(nets)
    for net, apr in zip(nets, together, strict=True):
        assert apr == pytest.approx(renewal_apr(net), rel=1e-12, abs=1e-300)


def test_a_batch_larger_than_one_chunk_keeps_its_order(monkeypatch: pytest.MonkeyPatch) -> None:
    import collabassess.markov.concurrent as concurrent

    monkeypatch.setattr(concurrent, "BATCH_NETWORKS", 2)
    nets = [_timed_network_of(time) for time in (1.0, 2.0, 3.0, 4.0, 5.0)]
    assert renewal_aprs(nets).tolist() == pytest.approx([renewal_apr(n) for n in nets], rel=1e-12)
    with pytest.raises(StateSpaceTooLarge):
        renewal_aprs(nets, max_states=3)


def test_a_check_that_never_fails_and_an_action_are_not_one_structure() -> None:
    """B is a check of success 1 in one network and an action given 0.5 in the other: the
    action's success is never read, so the two must not share their values."""
    check = network_from_lists(
        ["A", "B"], [(), (0,)], [1.0, 2.0], [1.0, 1.0], [False, True], [1.0, 0.5], 1.0, 5.0
    )
    action = network_from_lists(
        ["A", "B"], [(), (0,)], [1.0, 2.0], [1.0, 0.5], [False, False], [1.0, 0.5], 1.0, 5.0
    )
    for nets in ([check, action], [action, check]):
        assert renewal_aprs(nets).tolist() == [pytest.approx(1 / 3, rel=1e-12)] * 2


def test_a_success_rate_that_is_not_a_number_is_refused() -> None:
    with pytest.raises(ChainError, match=r"every success rate must lie in \[0, 1\]"):
        network_from_lists(["A"], [()], [1.0], [float("nan")], [True], [1.0], 1.0, 5.0)


def _timed_network_of(time: float):
    return network_from_lists(
        ["A", "B", "C"], [(), (), (0, 1)], [time, 3.0, 1.0], [1.0, 1.0, 0.95],
        [False, False, True], [0.7, 1.0, 1.3], 1.0, 10.0,
    )  # fmt: skip


def test_the_documented_bootstrap_batch_is_the_codes() -> None:
    import collabassess.markov.concurrent as concurrent

    text = " ".join((ROOT / "docs" / "cross-analysis.md").read_text().split())
    assert concurrent.BATCH_NETWORKS == 512
    assert "every draw's values are carried as a column (512 at a time)" in text
    assert "property tests hold the batch to each network solved alone" in text
