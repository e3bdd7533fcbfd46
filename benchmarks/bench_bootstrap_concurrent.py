"""The bootstrap of measured experiments under the concurrent semantics: APR-only solves.

Every draw of the episode bootstrap solves the experiment's concurrent chain
again.  ``variant_apr`` takes a chain that is solved whole straight from its
enumerated transitions (``renewal_apr``) instead of assembling and solving it
as the full answer does (``answer_variant``).  This prints, for the
hrc-direct plan (an 85-state chain with exponential times) measured in 30
synthetic episodes, the CPU seconds of 400 draws solved three ways (medians
of 3): the full answer one at a time, the APR alone one at a time, and the
draws enumerated together (``variant_aprs``: one enumeration for the
structure, every draw's values as a column), the ratios, the largest
difference of the APRs, and the enumeration's share of the batched time.
"""

from __future__ import annotations

import cProfile
import pstats
import sys
from pathlib import Path

import numpy as np
from _common import median_cpu

from collabassess.engine.check import load_spec
from collabassess.engine.concurrent import timed_network
from collabassess.engine.methods import answer_variant, variant_apr, variant_aprs
from collabassess.engine.options import EvaluationOptions
from collabassess.plan.warnings import plan_shapes

SPEC = Path(__file__).resolve().parents[1] / "specs" / "hrc-direct.yaml"
DRAWS = 400
EPISODES = 30


def _draw_networks() -> list:
    """DRAWS networks of the plan with bootstrap means of exponential times."""
    spec = load_spec(SPEC)
    ((resolved, structures),) = plan_shapes(spec)
    shape = structures[0]
    model = spec.model
    actions = [*shape.structure.actions(), resolved.setup, resolved.troubleshooting]
    rng = np.random.default_rng(2026)
    nets = []
    for _ in range(DRAWS):
        times = {a: float(rng.exponential(model.actions[a].time, EPISODES).mean()) for a in actions}
        success = {a: model.actions[a].success for a in actions}
        nets.append(
            timed_network(
                model,
                shape.reduction,
                times,
                success,
                resolved.setup,
                resolved.troubleshooting,
                None,
            )
        )
    return nets


def main() -> None:
    nets = _draw_networks()
    options = EvaluationOptions(semantics="concurrent")
    answers = np.array([answer_variant(n, options).apr for n in nets])
    alone = np.array([variant_apr(n, options) for n in nets])
    together = variant_aprs(nets, options)
    full = median_cpu(lambda: [answer_variant(n, options).apr for n in nets], 3)
    fast = median_cpu(lambda: [variant_apr(n, options) for n in nets], 3)
    batch = median_cpu(lambda: variant_aprs(nets, options), 3)
    print(f"hrc-direct, {DRAWS} bootstrap draws of {EPISODES} episodes, concurrent semantics:")
    for label, seconds in (
        ("the full answer, one draw at a time", full),
        ("the APR alone, one draw at a time", fast),
        ("the APR alone, the draws enumerated together", batch),
    ):
        print(f"  {label}: {seconds:.3f} s CPU ({1000 * seconds / DRAWS:.3f} ms a draw)")
    print(f"  ratios to the full answer: {full / fast:.1f}x and {full / batch:.1f}x (medians of 3)")
    for label, found in (("alone", alone), ("together", together)):
        worst = np.max(np.abs(found / answers - 1))
        print(f"  largest relative difference of APR, {label}: {worst:.1e}")
    profile = cProfile.Profile()
    profile.enable()
    variant_aprs(nets, options)
    profile.disable()
    stats = pstats.Stats(profile)
    total = max(v[3] for v in stats.stats.values())  # type: ignore[attr-defined]
    enumerate_time = sum(
        v[3]
        for k, v in stats.stats.items()  # type: ignore[attr-defined]
        if k[2] == "_enumerate"
    )
    share = 100 * enumerate_time / total
    print(f"  of the time enumerated together, the enumeration of states: {share:.0f} %")


if __name__ == "__main__":
    sys.exit(main())
