"""A trials plan as text, as a JSON document and as a randomised run sheet (CSV)."""

from __future__ import annotations

import csv
import io
from collections.abc import Mapping
from typing import Any

from collabassess.engine.trials import TrialPlan, run_sheet_order

__all__ = ["run_sheet_csv", "trials_dict", "trials_text"]


def _goal_words(plan: TrialPlan) -> str:
    goal = plan.goal
    if goal.kind == "half-width":
        return (
            f"every experiment's {100 * goal.ci_level:g} % APR interval within "
            f"±{100 * goal.level:g} % of its median"
        )
    within = f" (within {100 * goal.margin:g} % of the best counts as best)" if goal.margin else ""
    return f"the leader's P(best) ≥ {goal.level:g}{within}"


def _shares(shares: Mapping[str, float], floor: float = 0.0005) -> str:
    kept = sorted(((n, p) for n, p in shares.items() if p >= floor), key=lambda kv: -kv[1])
    return ", ".join(f"{n} {p:.3f}" for n, p in kept) or "-"


def trials_text(plan: TrialPlan) -> str:
    """The plan as the lines a user reads: goal, where the study stands, tried sizes, the answer."""
    lines = [
        f"Goal: {_goal_words(plan)}, in {100 * plan.assurance_target:g} % of "
        f"{plan.simulations} imagined futures ({plan.draws} posterior draws each).",
        f"Now: P(best) {_shares(plan.probability_best_now)}.",
        f"Contenders (given more episodes): {', '.join(plan.contenders)}.",
        "",
        f"{'more episodes each':>18}  {'assurance':>9}  leads in the futures",
    ]
    for point in plan.points:
        lines.append(f"{point.extra:>18}  {point.assurance:>9.3f}  {_shares(point.leads)}")
    lines.append("")
    lines.append(_answer(plan))
    return "\n".join(lines) + "\n"


def _answer(plan: TrialPlan) -> str:
    if plan.extra == 0:
        return "Plan: no more episodes: the data already meet the goal."
    if plan.extra is not None:
        total = plan.extra * len(plan.contenders)
        return (
            f"Plan: {plan.extra} more episodes of each contender ({total} in all), "
            "run in the order of the run sheet."
        )
    best = max(p.assurance for p in plan.points)
    margin = plan.goal.margin
    if plan.goal.kind != "p-best":
        hint = "loosen --level or raise --max-extra"
    elif margin > 0:
        hint = (
            f"the leaders may be equal within {100 * margin:g} %: widen --margin (counting "
            "more experiments near the best as best), or raise --max-extra"
        )
    else:
        hint = (
            "the leaders may be practically equal: give --margin (e.g. 0.02) to count "
            "experiments within 2 % of the best as best, or raise --max-extra"
        )
    return (
        f"Plan: even {plan.max_extra} more episodes of each contender reach only "
        f"{100 * best:.1f} % assurance; {hint}."
    )


def trials_dict(plan: TrialPlan) -> dict[str, Any]:
    """The plan as a JSON-ready mapping (keys listed in the docs)."""
    return {
        "goal": {
            "kind": plan.goal.kind,
            "level": plan.goal.level,
            "ci_level": plan.goal.ci_level,
            "margin": plan.goal.margin,
        },
        "assurance_target": plan.assurance_target,
        "simulations": plan.simulations,
        "draws": plan.draws,
        "max_extra": plan.max_extra,
        "probability_best_now": plan.probability_best_now,
        "contenders": plan.contenders,
        "extra_episodes": plan.extra,
        "points": [
            {"extra": p.extra, "assurance": p.assurance, "leads": p.leads} for p in plan.points
        ],
    }


def run_sheet_csv(
    plan: TrialPlan,
    metadata: Mapping[str, Mapping[str, str]],
    episodes: Mapping[str, int],
    seed: int,
) -> str:
    """The randomised run sheet: one row per further episode, in the order to run them.

    Columns: ``run`` (1, 2, ...), ``experiment``, ``replicate`` (numbered on
    from the episodes the experiment already has) and the experiment's metadata
    columns, so a finished sheet's rows extend the experiment CSV.
    """
    columns = list(dict.fromkeys(c for m in metadata.values() for c in m))
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(["run", "experiment", "replicate", *columns])
    for run, name, k in run_sheet_order(plan.contenders, plan.extra or 0, seed):
        meta = metadata.get(name, {})
        writer.writerow([run, name, episodes.get(name, 0) + k, *(meta.get(c, "") for c in columns)])
    return out.getvalue()
