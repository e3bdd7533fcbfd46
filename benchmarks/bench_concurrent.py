"""The concurrent semantics: chain size and solve time, and Monte Carlo throughput.

The thesis Figure 3.4 plan (specs/rrc-internal.yaml) with every action at
cv 1 ... 0.05 (up to about 10^6 states): build and renewal-reward solve
against the sparse LU solve of pi Q = 0 on the same chain; Storm's build
and LRA solve of the structured PRISM export of a 93,498-state plan against
our build and solve of the same chain; and the Monte Carlo's simulated
action completions per second on one core.

Then the Monte Carlo kernel's attempts per second (both estimators) on
specs/pih.yaml's RD-T1 plan and on a 3-lane plan at cv 0.03, and the time to
reach a relative half-width of 1e-3 on every one of pih's 24 variants (cv 0.03,
the spec's default): one process, and the 24 variants over two processes.
"""

from __future__ import annotations

import statistics
import time
from pathlib import Path

import numpy as np
from _common import median_seconds
from _storm import storm_available

from collabassess.engine.check import load_spec
from collabassess.engine.evaluate import evaluate_spec
from collabassess.engine.select import select_variant
from collabassess.export.prism import LRA_PROPERTY, concurrent_prism_model
from collabassess.markov.concurrent import (
    build_chain,
    network_from_lists,
    solve_chain,
    solve_chain_explicit,
)
from collabassess.markov.montecarlo import MonteCarloResult, TimedNetwork, simulate_attempts
from collabassess.markov.sequential import simulate_to_precision
from collabassess.parallel import LocalRunner

ACTIONS = ["A1", "A2", "A3", "A4", "A5", "A6", "A7", "A8", "A9", "A10"]
PREDS = [(), (0,), (1,), (0,), (2, 3), (4,), (5,), (4,), (7,), (6, 8)]
TIME = [1.0, 2.0, 1.5, 3.0, 0.8, 1.1, 1.3, 0.7, 1.4, 0.9]
R = [1, 1, 0.97, 1, 0.95, 1, 1, 1, 1, 1]
DET = [False, False, True, False, True, False, False, False, False, False]


def chains() -> None:
    print("Figure 3.4, every action at one cv:")
    print(f"  {'cv':>5} {'states':>9} {'build s':>8} {'renewal s':>10} {'LU s':>8} {'ratio':>7}")
    for cv in (1.0, 0.3, 0.1, 0.05):
        net = network_from_lists(ACTIONS, PREDS, TIME, R, DET, [cv] * 10, 1.0, 6.0)
        start = time.perf_counter()
        chain = build_chain(net)
        build = time.perf_counter() - start
        renewal = median_seconds(lambda chain=chain: solve_chain(chain), 3)
        lu = median_seconds(lambda chain=chain: solve_chain_explicit(chain), 1 if cv < 0.1 else 3)
        print(
            f"  {cv:>5} {chain.state_count:>9,} {build:>8.3f} {renewal:>10.4f} {lu:>8.3f} "
            f"{lu / renewal:>7.0f}x"
        )


def _storm_lra(path: str) -> tuple[float, int]:
    import stormpy
    import stormpy.environments

    program = stormpy.parse_prism_program(path, prism_compatibility=True)
    properties = stormpy.parse_properties(LRA_PROPERTY, program)
    model = stormpy.build_model(program, properties)
    env = stormpy.environments.Environment()
    env.solver().native().precision = stormpy.Rational("1/1000000000000000")
    result = stormpy.model_checking(model, properties[0], environment=env)
    return float(result.get_value(model.initial_states[0])), int(model.nr_states)


def storm_export() -> None:
    if not storm_available():
        print("Storm: stormpy is not installed, skipped")
        return
    import tempfile
    from pathlib import Path

    net = network_from_lists(ACTIONS, PREDS, TIME, R, DET, [0.09] * 10, 1.0, 6.0)
    export = median_seconds(lambda: concurrent_prism_model(net), 3)
    text = concurrent_prism_model(net)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "model.prism"
        path.write_text(text)
        lra, states = _storm_lra(str(path))
        storm = median_seconds(lambda: _storm_lra(str(path)), 3)
    ours = median_seconds(lambda: solve_chain(build_chain(net)), 3)
    apr = solve_chain(build_chain(net)).apr
    print(f"Figure 3.4 at cv 0.09 ({states:,} states), structured PRISM export:")
    print(f"  export: {len(text.splitlines())} lines, {export * 1e3:.1f} ms")
    print(f"  Storm parse + build + LRA: {storm:.2f} s (LRA {lra:.12g})")
    print(f"  build_chain + solve_chain: {ours:.2f} s (APR {apr:.12g})")
    print(
        f"  ratio Storm / ours: {storm / ours:.2f}; relative difference {abs(lra - apr) / apr:.1e}"
    )


def monte_carlo() -> None:
    print("Monte Carlo, one core, 2,000,000 attempts of 10 actions:")
    for distribution, cv in (
        ("gamma", 1.0),
        ("gamma", 0.3),
        ("lognormal", 0.3),
        ("deterministic", 0.0),
    ):
        net = TimedNetwork(
            tuple(ACTIONS),
            tuple(PREDS),
            np.array(TIME),
            np.full(10, cv),
            np.array(R, float),
            np.array(DET),
            1.0,
            6.0,
        )
        seconds = median_seconds(
            lambda net=net, d=distribution: simulate_attempts(net, 2_000_000, 1, d), 3
        )
        rate = 2_000_000 * len(ACTIONS) / seconds
        print(
            f"  {distribution:>13} cv {cv:<4}: {seconds:.3f} s, {rate / 1e6:.1f} M action "
            f"completions/s ({rate / 1e6:.0f}x the 1 M/s target)"
        )


PIH = Path(__file__).resolve().parent.parent / "specs" / "pih.yaml"
PRECISION = 1e-3


def pih_networks() -> list[tuple[str, TimedNetwork]]:
    """The 24 variants of specs/pih.yaml as networks (cv 0.03 from the spec's defaults)."""
    spec = load_spec(PIH)
    out = []
    for plan in evaluate_spec(spec).plans:
        for row in range(len(plan.variants)):
            variant = plan.variant_dict(row)
            words = ",".join(f for f, on in variant.items() if on) or "-"
            net = select_variant(spec, plan.plan_id, variant).timed_network()
            out.append((f"{plan.plan_id} {words}", net))
    return out


def three_lanes(cv: float) -> TimedNetwork:
    """Three lanes of four actions (one check each) after a joint start, then a joint end."""
    preds: list[tuple[int, ...]] = [()]
    for _ in range(3):
        first = len(preds)
        preds += [(0,), (first,), (first + 1,), (first + 2,)]
    preds.append((4, 8, 12))
    n = len(preds)
    detection = np.zeros(n, bool)
    detection[[3, 6, 11]] = True
    return TimedNetwork(
        tuple(f"A{i}" for i in range(n)),
        tuple(preds),
        np.linspace(0.5, 3.0, n),
        np.full(n, cv),
        np.where(detection, 0.95, 1.0),
        detection,
        0.5,
        5.0,
    )


def kernel() -> None:
    print("Monte Carlo kernel, one core, attempts/s (median of 3 runs of 1,000,000):")
    nets = [("pih RD-T1", dict(pih_networks())["RD-T1 -"]), ("3 lanes", three_lanes(0.03))]
    for name, net in nets:
        for distribution in ("gamma", "lognormal", "deterministic"):
            rates = []
            for estimator in ("crude", "conditional"):
                seconds = median_seconds(
                    lambda n=net, d=distribution, e=estimator: simulate_attempts(
                        n, 1_000_000, 1, d, estimator=e
                    ),
                    3,
                )
                rates.append(1_000_000 / seconds)
            print(
                f"  {name:<10} {len(net.actions):>2} actions {distribution:>13}: crude "
                f"{rates[0] / 1e6:5.2f} M/s, conditional {rates[1] / 1e6:5.2f} M/s"
            )


def to_precision(task: tuple[TimedNetwork, str]) -> MonteCarloResult:
    net, estimator = task
    return simulate_to_precision(net, PRECISION, 2026, estimator=estimator)


def pih_precision() -> None:
    print(f"pih, 24 variants at cv 0.03 to a relative half-width of {PRECISION:g}:")
    variants = pih_networks()
    for estimator in ("conditional", "crude"):
        start = time.perf_counter()
        results = [to_precision((net, estimator)) for _, net in variants]
        one = time.perf_counter() - start
        episodes = [r.episodes for r in results]
        runner = LocalRunner(2)
        start = time.perf_counter()
        twice = list(runner.map(to_precision, [(net, estimator) for _, net in variants]))
        two = time.perf_counter() - start
        assert twice == results  # the same attempts whatever the schedule
        print(
            f"  {estimator:<11}: {one:6.2f} s in one process, {two:6.2f} s over two "
            f"(pool start included); {sum(episodes):,} attempts, per variant median "
            f"{statistics.median(episodes):,.0f}, max {max(episodes):,}; all stopped by "
            f"{sorted({r.stopped_by for r in results})}"
        )
        worst = max(zip(episodes, (name for name, _ in variants), strict=True))
        print(f"  {'':<11}  most attempts: {worst[1]} ({worst[0]:,})")


if __name__ == "__main__":
    chains()
    storm_export()
    monte_carlo()
    kernel()
    pih_precision()
