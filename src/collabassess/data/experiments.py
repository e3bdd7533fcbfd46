"""Experiment CSVs (one row per executed action) -> measured information vectors -> APR.

Per experiment: the task plan and variant come from its metadata columns; each
action's mean time is the mean over its attempts, a detection action's success
rate is successes / attempts (an episode stops at its first failed detection
action).  The structure of the variant turns them into equivalent sub-plans and
the same CTMC path as ``evaluate`` gives the APR.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from collabassess.data.table import (
    LINE,
    CsvSource,
    data_error,
    numeric_column,
    read_table,
    source_of,
)
from collabassess.engine import variant_model
from collabassess.levels import parse_level
from collabassess.markov.chain import (
    ChainParameters,
    apr_closed_form,
    generator,
    state_meanings,
    stationary_explicit,
)
from collabassess.markov.summary import ChainTotals
from collabassess.plan.reduce import Reduction, segment_information
from collabassess.spec.load import Spec

CORE_COLUMNS = ("experiment", "replicate", "action", "time", "success")


@dataclass(frozen=True)
class MeasuredSubPlan:
    id: str
    actions: list[str]
    time: float
    success: float


@dataclass
class ExperimentResult(ChainTotals):
    """The measured information and APR of one experiment."""

    experiment: str
    metadata: dict[str, str]
    task_plan: str
    variant: dict[str, bool]
    episodes: int
    subplans: list[MeasuredSubPlan]
    setup_time: float
    troubleshooting_time: float
    action_times: dict[str, float]
    action_success: dict[str, float]
    attempts: dict[str, int]
    apr: float
    states: list[str] = field(default_factory=list)
    state_meanings: list[str] = field(default_factory=list)
    stationary: list[float] = field(default_factory=list)
    unmeasured: list[str] = field(default_factory=list)
    good_products: int = 0
    observed_time: float = 0.0
    episode_good: list[int] = field(default_factory=list, repr=False)
    episode_time: list[float] = field(default_factory=list, repr=False)

    @property
    def throughput(self) -> float:
        """Good products per second of observed (wall-clock) time: the Monte Carlo APR."""
        return self.good_products / self.observed_time if self.observed_time > 0 else 0.0

    def to_dict(self) -> dict[str, Any]:
        out = {k: v for k, v in vars(self).items()
               if k not in {"subplans", "episode_good", "episode_time"}}
        out["subplans"] = [vars(s) for s in self.subplans]
        out["success"] = self.success
        out["total_time"] = self.total_time
        out["apr_per_hour"] = self.apr * 3600
        out["throughput"] = self.throughput
        return out


@dataclass(frozen=True)
class EpisodeSubPlanTime:
    experiment: str
    replicate: str
    subplan: str
    time: float


@dataclass
class MeasuredStudy:
    file: str
    metadata_columns: list[str]
    experiments: list[ExperimentResult]
    subplan_times: list[EpisodeSubPlanTime]


def _variant_of(spec: Spec, file: CsvSource, line: int, meta: dict[str, str],
                columns: list[str]) -> tuple[str, dict[str, bool]]:
    plans = list(spec.model.task_plans)
    if "task_plan" in meta:
        plan_id = meta["task_plan"]
        if plan_id not in spec.model.task_plans:
            raise data_error(file, line, "task_plan", "unknown-task-plan",
                             f"task plan {plan_id!r} is not in the spec",
                             f"task plans: {', '.join(plans)}")
    elif len(plans) == 1:
        plan_id = plans[0]
    else:
        raise data_error(file, 1, None, "missing-column",
                         "the spec has several task plans, so the data needs a task_plan column",
                         f"add a task_plan column with one of {', '.join(plans)}")
    variant = {}
    for factor in spec.model.task_plans[plan_id].factors:
        if factor not in columns:
            raise data_error(file, 1, factor, "missing-column",
                             f"task plan {plan_id!r} has factor {factor!r}, but the data has no "
                             f"column {factor!r}", "add it with on/off (or 1/0) per row")
        level = parse_level(meta[factor])
        if level is None:
            raise data_error(file, line, factor, "bad-level",
                             f"{meta[factor]!r} is not a factor level",
                             "write 1/0, +/-, true/false, on/off or yes/no")
        variant[factor] = level
    return plan_id, variant


def measure_experiments(spec: Spec, path: str | Path,
                        progress: Callable[[int, int, str], None] | None = None
                        ) -> MeasuredStudy:
    """Read a long experiment CSV and compute each experiment's information and APR.

    Raises
    ------
    DataError
        Located (file, row, column) for missing columns, unknown actions, bad
        numbers, success not 0/1, varying metadata, actions outside the
        experiment's variant, an episode that goes on after a failed detection.
    """
    frame = read_table(path, CORE_COLUMNS)
    file = source_of(frame)
    if frame.empty:
        raise data_error(file, 1, None, "no-rows", "the file has a header but no rows",
                         "add one row per executed action")
    columns = [c for c in frame.columns if c != LINE]
    meta_columns = [c for c in columns if c not in CORE_COLUMNS]
    times = numeric_column(frame, "time", file, non_negative=True)
    model = spec.model
    rows: list[dict[str, Any]] = [{str(k): v for k, v in row.items()}
                                  for row in frame.to_dict("records")]
    by_experiment: dict[str, list[int]] = {}
    for i, row in enumerate(rows):
        name = str(row["experiment"]).strip()
        if not name:
            raise data_error(file, int(row[LINE]), "experiment", "empty-cell",
                             "the experiment name is empty", "name every row's experiment")
        action = str(row["action"]).strip()
        if action not in model.actions:
            raise data_error(file, int(row[LINE]), "action", "unknown-action",
                             f"action {action!r} is not in the spec",
                             "use the spec's action ids")
        success = str(row["success"]).strip()
        if success not in {"0", "1", "0.0", "1.0", "true", "false", "True", "False"}:
            raise data_error(file, int(row[LINE]), "success", "bad-success",
                             f"success must be 0 or 1, got {success!r}",
                             "write 1 when the action succeeded, 0 when it failed")
        by_experiment.setdefault(name, []).append(i)
    experiments = []
    episode_times: list[EpisodeSubPlanTime] = []
    for done, (name, members) in enumerate(by_experiment.items()):
        if progress is not None:
            progress(done, len(by_experiment), name)
        result, per_episode = _one_experiment(spec, file, name, [rows[i] for i in members],
                                              [times[i] for i in members], meta_columns,
                                              columns)
        experiments.append(result)
        episode_times.extend(per_episode)
    return MeasuredStudy(str(file), meta_columns, experiments, episode_times)


def _one_experiment(spec: Spec, file: CsvSource, name: str, rows: list[dict[str, Any]],
                    times: list[float], meta_columns: list[str], columns: list[str]
                    ) -> tuple[ExperimentResult, list[EpisodeSubPlanTime]]:
    model = spec.model
    first = rows[0]
    meta = {c: str(first[c]).strip() for c in meta_columns}
    for row in rows[1:]:
        for c in meta_columns:
            if str(row[c]).strip() != meta[c]:
                raise data_error(file, int(row[LINE]), c, "metadata-varies",
                                 f"{c!r} is {str(row[c]).strip()!r} here but {meta[c]!r} on "
                                 f"line {first[LINE]} of the same experiment {name!r}",
                                 "metadata columns must be constant within an experiment")
    plan_id, variant = _variant_of(spec, file, int(first[LINE]), meta, columns)
    chosen = variant_model(spec, plan_id, variant)
    resolved, structure, reduction = chosen.resolved, chosen.structure, chosen.reduction
    if all(model.actions[str(row["action"]).strip()].kind != "manipulation" for row in rows):
        raise data_error(file, int(first[LINE]), "action", "no-episodes",
                         f"experiment {name!r} has only setup and troubleshooting rows: no "
                         "episode ran", "add the rows of its executed manipulation actions")
    allowed = set(structure.actions()) | {resolved.setup, resolved.troubleshooting}
    episodes: dict[str, list[int]] = {}
    for i, row in enumerate(rows):
        action = str(row["action"]).strip()
        if action not in allowed:
            raise data_error(file, int(row[LINE]), "action", "action-not-in-variant",
                             f"{action!r} is not part of task plan {plan_id!r} in this variant "
                             f"({_words(variant)})", "check the experiment's factor columns")
        episodes.setdefault(str(row["replicate"]).strip(), []).append(i)
    sums: dict[str, float] = {}
    attempts: dict[str, int] = {}
    successes: dict[str, int] = {}
    subplan_times: list[EpisodeSubPlanTime] = []
    good = 0
    observed = 0.0
    episode_good: list[int] = []
    episode_time: list[float] = []
    for replicate, members in episodes.items():
        before = observed
        failed_at: int | None = None
        failed_action = ""
        episode_times: dict[str, float] = {}
        for i in members:
            row = rows[i]
            action = str(row["action"]).strip()
            info = model.actions[action]
            ok = str(row["success"]).strip() in {"1", "1.0", "true", "True"}
            if info.kind == "manipulation":
                if failed_at is not None and _follows(reduction, failed_action, action):
                    raise data_error(file, int(row[LINE]), "action", "after-failure",
                                     f"episode {replicate!r} of {name!r} goes on after the "
                                     f"failed detection action on line {failed_at}",
                                     "an episode stops at its first failed detection action")
                if not ok and not info.detection:
                    raise data_error(file, int(row[LINE]), "success", "failure-not-detection",
                                     f"{action!r} is not a detection action, so its failure "
                                     "cannot be observed", "write 1, or make it a detection "
                                     "action in the spec")
                if not ok and failed_at is None:
                    failed_at, failed_action = int(row[LINE]), action
                episode_times[action] = times[i]
            else:
                observed += times[i]  # setup and troubleshooting run alone
            sums[action] = sums.get(action, 0.0) + times[i]
            attempts[action] = attempts.get(action, 0) + 1
            successes[action] = successes.get(action, 0) + int(ok)
        manipulation = 0.0
        for j, elapsed, complete in _segment_times(reduction, episode_times):
            manipulation += elapsed
            if complete:
                subplan_times.append(EpisodeSubPlanTime(name, replicate, f"SP{j + 1}",
                                                        elapsed))
        observed += manipulation
        success = failed_at is None and all(a in episode_times for a in structure.actions())
        good += int(success)
        episode_good.append(int(success))
        episode_time.append(observed - before)
    mean_t = {a: np.array([sums[a] / attempts[a] if a in attempts else nominal])
              for a, nominal in chosen.times.items()}
    rate = {a: np.array([successes[a] / attempts[a] if a in attempts and
                         model.actions[a].detection else nominal])
            for a, nominal in chosen.successes.items()}
    unmeasured = [a for a in structure.actions() if a not in attempts]
    tau, r = segment_information(reduction, mean_t, rate)
    tau, r = tau[0], r[0]
    t0 = float(mean_t[resolved.setup][0])
    t_r = float(mean_t[resolved.troubleshooting][0])
    ids = [f"SP{j + 1}" for j in range(len(tau))]
    if np.any(tau <= 0):
        j = int(np.flatnonzero(tau <= 0)[0])
        raise data_error(file, int(first[LINE]), "time", "subplan-zero-time",
                         f"sub-plan {ids[j]} of experiment {name!r} has a mean time of 0 s",
                         "times must be measured in seconds and > 0")
    params = ChainParameters.of(tau, r, t0, t_r)
    pi = stationary_explicit(generator(params)) if len(tau) < 2000 else np.array([])
    result = ExperimentResult(
        experiment=name, metadata=meta, task_plan=plan_id, variant=variant,
        episodes=len(episodes),
        subplans=[MeasuredSubPlan(ids[j], list(seg.actions), float(tau[j]), float(r[j]))
                  for j, seg in enumerate(reduction.segments)],
        setup_time=t0, troubleshooting_time=t_r,
        action_times={a: float(v[0]) for a, v in mean_t.items()},
        action_success={a: float(v[0]) for a, v in rate.items()},
        attempts=dict(attempts),
        apr=float(apr_closed_form(tau, r, t0, t_r)),
        states=params.states, state_meanings=state_meanings(ids),
        stationary=[float(p) for p in pi], unmeasured=unmeasured,
        good_products=good, observed_time=observed, episode_good=episode_good,
        episode_time=episode_time)
    return result, subplan_times


def _follows(reduction: Reduction, failed: str, action: str) -> bool:
    """True when ``action`` depends on the failed one (it could not have run); actions in
    parallel with it (the other arm of a coordination product) may still finish."""
    import networkx as nx

    return action == failed or bool(nx.has_path(reduction.graph, failed, action))


def _segment_times(reduction: Reduction, measured: dict[str, float]
                   ) -> list[tuple[int, float, bool]]:
    """(index, wall-clock time, complete) of each sub-plan an episode reached: its critical
    path over the actions that ran (a failed sub-plan counts up to its failure)."""
    out = []
    for j, seg in enumerate(reduction.segments):
        if any(a in measured for a in seg.actions):
            t = np.array([[measured.get(a, 0.0) for a in seg.actions]])
            out.append((j, float(seg.time(t)[0]), all(a in measured for a in seg.actions)))
    return out


def _words(variant: dict[str, bool]) -> str:
    return ", ".join(f"{f}={'on' if v else 'off'}" for f, v in variant.items()) or "no factors"
