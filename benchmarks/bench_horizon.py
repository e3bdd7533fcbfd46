"""Parts in an 8 h shift and where the time goes, on every variant of specs/pih.yaml.

Per variant: the exact uniformisation of the counter-augmented chain (about
59,000 Poisson terms at Lambda = 2/s), the renewal limit, the first-product
time solve and the time shares; then the whole command
``evaluate specs/pih.yaml --horizon 8h --shares`` (24 variants).

Figures are medians of repeated runs (the machines are shared and noisy).
"""

from __future__ import annotations

import statistics
from pathlib import Path

from _common import median_seconds

from collabassess.engine.check import load_spec
from collabassess.engine.decision import DecisionRequest, evaluation_decisions
from collabassess.engine.evaluate import evaluate_spec
from collabassess.markov.chain import ChainParameters
from collabassess.markov.shares import oee_split, time_shares
from collabassess.markov.transient import first_product_time, parts_in_horizon

SPEC = Path(__file__).resolve().parents[1] / "specs" / "pih.yaml"
SHIFT = 8 * 3600.0


def variant_chains() -> list[tuple[str, ChainParameters]]:
    """(label, chain) of every variant of the peg-in-hole spec."""
    out = []
    for plan in evaluate_spec(load_spec(SPEC)).plans:
        for row in range(len(plan.variants)):
            group, k = plan.group_of(row)
            chain = ChainParameters.of(
                group.tau[k], group.r[k], group.setup_time[k], group.troubleshooting_time[k]
            )
            out.append((f"{plan.plan_id} {row}", chain))
    return out


def per_variant() -> None:
    """Median seconds per variant of each computation, and the exact/renewal ratio."""
    chains = variant_chains()
    parts_in_horizon(chains[0][1], 60.0)  # scipy imported once, outside the timings
    rows = {
        "exact (uniformisation)": lambda p: parts_in_horizon(p, SHIFT, target=1000),
        "renewal limit": lambda p: parts_in_horizon(p, SHIFT, target=1000, method="renewal"),
        "first-product solve": lambda p: first_product_time(p),
        "time shares + OEE": lambda p: oee_split(p, time_shares(p)),
    }
    medians = {}
    for name, fn in rows.items():
        medians[name] = statistics.median(
            median_seconds(lambda p=p, fn=fn: fn(p), repeats=3) for _, p in chains
        )
    steps = parts_in_horizon(chains[0][1], SHIFT).steps
    print(f"pih.yaml, {len(chains)} variants, 8 h shift ({steps:,} uniformisation steps):")
    for name, seconds in medians.items():
        print(f"  {name:24s} {seconds * 1e3:9.3f} ms per variant (median)")
    ratio = medians["exact (uniformisation)"] / medians["renewal limit"]
    print(f"  exact / renewal: {ratio:,.0f}x")


def whole_command() -> None:
    """The decision figures of all 24 variants, evaluation included."""
    spec = load_spec(SPEC)
    request = DecisionRequest(SHIFT, "cold", 1000, shares=True)

    def run() -> None:
        list(evaluation_decisions(evaluate_spec(spec), request))

    seconds = median_seconds(run, repeats=3)
    plain = median_seconds(lambda: evaluate_spec(spec), repeats=3)
    print(f"evaluate + horizon 8h + shares, 24 variants: {seconds:.3f} s (median)")
    print(f"  plain evaluation: {plain * 1e3:.2f} ms; ratio {seconds / plain:,.0f}x")


if __name__ == "__main__":
    per_variant()
    whole_command()
