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
the spec's default): one process, and the 24 variants over two processes
(``python bench_concurrent.py precision`` runs only these).

``python bench_concurrent.py segmented`` runs only the segmented section: the
segmented exact solver (collabassess.markov.segmented) against the full
product chain on pih.yaml (all 24 variants), hrc-screwing.yaml's dual-arm
plan, a three-lane cell and a 10^5-state four-lane cell, with CPU and wall
seconds (medians), the work's size and the solver's peak memory (tracemalloc).
``python bench_concurrent.py work`` compares the solver's work estimate (which
refuses a variant above MAX_WORK before any step) with its CPU time.
"""

from __future__ import annotations

import resource
import statistics
import sys
import time
import tracemalloc
from collections.abc import Callable
from pathlib import Path

import numpy as np
from _common import median_seconds
from _storm import storm_available

from collabassess.engine.check import load_spec
from collabassess.engine.concurrent import action_network
from collabassess.engine.evaluate import evaluate_spec
from collabassess.engine.select import select_variant
from collabassess.export.prism import LRA_PROPERTY, concurrent_prism_model
from collabassess.markov import segmented
from collabassess.markov.concurrent import (
    ActionNetwork,
    build_chain,
    count_states,
    network_from_lists,
    solve_chain,
    solve_chain_explicit,
)
from collabassess.markov.montecarlo import MonteCarloResult, TimedNetwork, simulate_attempts
from collabassess.markov.segmented import solve_segmented
from collabassess.markov.sequential import simulate_to_precision
from collabassess.parallel import LocalRunner

SPECS = Path(__file__).resolve().parents[1] / "specs"
PIH = SPECS / "pih.yaml"
PRECISION = 1e-3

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

    def by_parts() -> float:
        segmented._CACHE.clear()  # solve every block, as a first evaluation does
        return solve_segmented(net).apr

    parts = median_seconds(by_parts, 5)
    print(f"Figure 3.4 at cv 0.09 ({states:,} states), structured PRISM export:")
    print(f"  export: {len(text.splitlines())} lines, {export * 1e3:.1f} ms")
    print(f"  Storm parse + build + LRA: {storm:.2f} s (LRA {lra:.12g})")
    print(f"  build_chain + solve_chain: {ours:.2f} s (APR {apr:.12g})")
    print(
        f"  ratio Storm / ours: {storm / ours:.2f}; relative difference {abs(lra - apr) / apr:.1e}"
    )
    print(
        f"  the exact answer of --method auto (by parts): {parts:.3f} s, Storm / it "
        f"{storm / parts:.0f}x; relative difference {abs(by_parts() - lra) / lra:.1e}"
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


def spec_networks(name: str, plans: tuple[str, ...] = (), cv: float | None = None) -> list:
    """Every variant of a bundled spec's plans as an action network (at the spec's cvs)."""
    spec = load_spec(SPECS / name)
    found = []
    for plan in evaluate_spec(spec).plans:
        if plans and plan.plan_id not in plans:
            continue
        for row in range(len(plan.variants)):
            chosen = select_variant(spec, plan.plan_id, plan.variant_dict(row))
            found.append(action_network(chosen.timed_network(cv)))
    return found


def three_lane_cell(cv: float) -> ActionNetwork:
    """R1: pick1 place1 home1; R2: pick2 check2* place2 home2; H: prep hold inspect* pass;
    coordination [[home1, home2, hold]]: inspect waits for all three lanes."""
    names = ["pick1", "place1", "home1", "pick2", "check2", "place2", "home2", "prep", "hold"]
    names += ["inspect", "pass"]
    preds = [(), (0,), (1,), (), (3,), (4,), (5,), (), (7,), (2, 6, 8), (9,)]
    time_ = [2.0, 1.5, 1.2, 2.2, 0.8, 1.6, 1.2, 3.0, 1.5, 1.0, 0.8]
    det = [False, False, False, False, True, False, False, False, False, True, False]
    success = [1, 1, 1, 1, 0.95, 1, 1, 1, 1, 0.9, 1]
    return network_from_lists(names, preds, time_, success, det, [cv] * 11, 2.0, 12.0)


def four_lane_cell(cv: float, lengths: tuple[int, ...] = (5, 4, 4, 4)) -> ActionNetwork:
    """Four lanes (every third action a check, r 0.97) meeting at a joint action and a check."""
    rng = np.random.default_rng(5)
    names, preds, time_, det, success, ends = [], [], [], [], [], []
    for lane, n in enumerate(lengths):
        for k in range(n):
            names.append(f"L{lane}_{k}")
            preds.append((len(names) - 2,) if k else ())
            time_.append(float(np.round(rng.uniform(0.8, 3.0), 2)))
            det.append((k + 1) % 3 == 0)
            success.append(0.97 if det[-1] else 1.0)
        ends.append(len(names) - 1)
    names += ["join", "final_check"]
    preds += [tuple(ends), (len(names) - 2,)]
    time_ += [1.0, 0.5]
    det += [False, True]
    success += [1.0, 0.95]
    return network_from_lists(names, preds, time_, success, det, [cv] * len(names), 2.0, 15.0)


def _cpu_and_wall(fn: Callable[[], object], repeats: int) -> tuple[float, float]:
    cpu, wall = [], []
    for _ in range(repeats):
        c, w = time.process_time(), time.perf_counter()
        fn()
        cpu.append(time.process_time() - c)
        wall.append(time.perf_counter() - w)
    return statistics.median(cpu), statistics.median(wall)


def _peak_mb(fn: Callable[[], object]) -> float:
    tracemalloc.start()
    fn()
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return peak / 2**20


def _cold(nets: list) -> Callable[[], None]:
    def run() -> None:
        for net in nets:
            segmented._CACHE.clear()  # every variant solves every block itself
            solve_segmented(net)

    return run


def _sweep(nets: list) -> Callable[[], None]:
    def run() -> None:
        segmented._CACHE.clear()  # once: variants share the blocks they have in common
        for net in nets:
            solve_segmented(net)

    return run


def _full(nets: list, limit: int = 10**6) -> Callable[[], None]:
    def run() -> None:
        for net in nets:
            if count_states(net, limit) <= limit:
                solve_chain(build_chain(net, limit))

    return run


def segmented_solver() -> None:
    print("Segmented exact solver vs the full product chain (medians; CPU s / wall s):")
    cases = [
        ("pih.yaml, 24 variants, cv 0.03", spec_networks("pih.yaml"), 3, 1),
        ("pih.yaml, 24 variants, cv 0.3", spec_networks("pih.yaml", cv=0.3), 5, 3),
        ("three-lane cell, cv 0.1", [three_lane_cell(0.1)], 5, 0),
        ("three-lane cell, cv 0.2", [three_lane_cell(0.2)], 5, 1),
        (
            "hrc-screwing dual-arm (2 variants)",
            spec_networks("hrc-screwing.yaml", ("dual-arm",)),
            5,
            1,
        ),
        ("four-lane cell, cv 0.5", [four_lane_cell(0.5)], 5, 1),
    ]
    for label, nets, repeats, full_repeats in cases:
        states = [count_states(net, 10**8) for net in nets]
        refused = sum(c > 10**6 for c in states)
        cold = _cpu_and_wall(_cold(nets), repeats)
        sweep = _cpu_and_wall(_sweep(nets), repeats)
        peak = _peak_mb(_cold(nets))
        size = max(solve_segmented(net).size for net in nets)
        print(
            f"  {label}: full chain {max(states):,} states (largest)"
            + (f", {refused} of {len(nets)} refused (> 10^6)" if refused else "")
        )
        line = f"    segmented: {cold[0]:.3f} / {cold[1]:.3f} s cold, {sweep[0]:.3f} / "
        line += f"{sweep[1]:.3f} s as a sweep (shared blocks cached); size {size:,}; "
        line += f"peak {peak:.0f} MB"
        print(line)
        if full_repeats and not refused:
            full = _cpu_and_wall(_full(nets), full_repeats)
            print(
                f"    full chain: {full[0]:.3f} / {full[1]:.3f} s -> {full[0] / cold[0]:.0f}x "
                "(CPU, cold)"
            )
        elif full_repeats:
            solvable = [n for n, c in zip(nets, states, strict=True) if c <= 10**6]
            full = _cpu_and_wall(_full(solvable), full_repeats)
            print(
                f"    full chain: {full[0]:.3f} / {full[1]:.3f} s for the {len(solvable)} it solves"
            )
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"  process peak RSS (full chains included): {rss:.0f} MB")


def _estimated_work(net: ActionNetwork) -> float:
    blocks = segmented.segment_blocks(net)
    return sum(segmented.chains_work(net, b.branches) for b in blocks if b.kind == "chains")


def work_limit() -> None:
    """The segmented solver's work estimate against its CPU time: what MAX_WORK means in s."""
    print(f"Work estimate vs CPU time (the limit MAX_WORK = {segmented.MAX_WORK:.0e}):")
    cases = [
        ("pih.yaml RD-T1, cv 0.03", spec_networks("pih.yaml")[0]),
        ("pih.yaml RD-T1, cv 0.01", spec_networks("pih.yaml", cv=0.01)[0]),
        ("three-lane cell, cv 0.05", three_lane_cell(0.05)),
        ("kitting.yaml, cv 0.03", spec_networks("kitting.yaml", cv=0.03)[0]),
    ]
    rates = []
    for label, net in cases:
        work = _estimated_work(net)

        def cold(net: ActionNetwork = net) -> None:
            segmented._CACHE.clear()
            solve_segmented(net)

        cpu = _cpu_and_wall(cold, 3)[0]
        rates.append(cpu / work)
        print(f"  {label}: estimate {work:.3g}, {cpu:.3f} s CPU, {cpu / work * 1e9:.1f} ns each")
    per = statistics.median(rates)
    print(f"  median {per * 1e9:.1f} ns each: the limit is about {per * segmented.MAX_WORK:.0f} s")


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
    if sys.argv[1:] == ["segmented"]:
        segmented_solver()
        work_limit()
    elif sys.argv[1:] == ["work"]:
        work_limit()
    elif sys.argv[1:] == ["precision"]:
        kernel()
        pih_precision()
    else:
        chains()
        storm_export()
        monte_carlo()
        kernel()
        pih_precision()
        segmented_solver()
        work_limit()
