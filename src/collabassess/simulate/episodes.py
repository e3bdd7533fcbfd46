"""Nominal episodes of a task-plan variant, written as the experiment CSV of DESIGN §3.2.

Each action's time is drawn from a gamma distribution with the action's mean
and ``time_sd`` (exponential when no spread is given); each detection action
succeeds with its success rate.  An episode runs the equivalent sub-plans in
order and stops at the first failed detection action, which is followed by
troubleshooting and setup; a successful episode hands the product on and the
next one starts at once (the CTMC of the model).  Randomness comes only from
the generator passed in.
"""

from __future__ import annotations

import io
from dataclasses import dataclass

import numpy as np

from collabassess.engine import variant_information
from collabassess.plan.reduce import reduce_structure
from collabassess.plan.variants import build_structure, resolve_plan
from collabassess.spec.load import Spec


@dataclass(frozen=True)
class EpisodeRow:
    experiment: str
    replicate: int
    action: str
    time: float
    success: int


def _draw(rng: np.random.Generator, mean: float, sd: float | None) -> float:
    if mean <= 0:
        return 0.0
    if sd is None:
        return float(rng.exponential(mean))
    if sd == 0:
        return mean
    shape = (mean / sd) ** 2
    return float(rng.gamma(shape, mean / shape))


def simulate_episodes(spec: Spec, task_plan: str, variant: dict[str, bool], episodes: int,
                      rng: np.random.Generator, experiment: str = "e1") -> list[EpisodeRow]:
    """Rows (one per executed action) of ``episodes`` episodes of one variant."""
    model = spec.model
    resolved = resolve_plan(model, task_plan)
    enabled = resolved.applied + tuple(f for f in resolved.factors if variant.get(f))
    structure = build_structure(model, resolved, enabled)
    reduction = reduce_structure(structure, lambda a: model.actions[a].detection)
    row = np.array([[variant.get(f, False) for f in resolved.factors]], dtype=bool)
    times, succ = variant_information(spec, resolved, structure.actions(),
                                      row.reshape(1, -1))
    rows: list[EpisodeRow] = []
    setup, trouble = resolved.setup, resolved.troubleshooting
    for episode in range(1, episodes + 1):
        if episode == 1:
            rows.append(EpisodeRow(experiment, episode, setup,
                                   _draw(rng, float(times[setup][0]),
                                         model.actions[setup].time_sd), 1))
        failed = False
        for segment in reduction.segments:
            for action in segment.actions:
                info = model.actions[action]
                ok = (not info.detection) or bool(rng.random() < float(succ[action][0]))
                rows.append(EpisodeRow(experiment, episode, action,
                                       _draw(rng, float(times[action][0]), info.time_sd),
                                       int(ok)))
                if not ok:
                    failed = True
                    break
            if failed:
                break
        if failed:
            for action in (trouble, setup):
                rows.append(EpisodeRow(experiment, episode, action,
                                       _draw(rng, float(times[action][0]),
                                             model.actions[action].time_sd), 1))
    return rows


def rows_to_csv(rows: list[EpisodeRow], metadata: dict[str, dict[str, str]] | None = None
                ) -> str:
    """The long CSV; ``metadata`` maps experiment -> extra columns (constant per experiment)."""
    columns = sorted({c for m in (metadata or {}).values() for c in m})
    out = io.StringIO()
    out.write(",".join(["experiment", "replicate", "action", "time", "success", *columns])
              + "\n")
    for r in rows:
        extra = [(metadata or {}).get(r.experiment, {}).get(c, "") for c in columns]
        out.write(",".join([r.experiment, str(r.replicate), r.action, repr(r.time),
                            str(r.success), *extra]) + "\n")
    return out.getvalue()
