"""Experiment CSVs (one row per executed action) -> measured information vectors -> APR.

Per experiment: the task plan and variant come from its metadata columns; each
action's mean time is the mean over its attempts, a detection action's success
rate is successes / attempts (an episode stops at its first failed detection
action).  The structure of the variant turns them into equivalent sub-plans and
the same CTMC path as ``evaluate`` gives the APR.

Under the concurrent semantics each action's cv is measured too: the sample
sd (n - 1) of its times in the experiment over their mean, where it ran at
least twice with a mean above 0 (else the spec's cv); ``options.cv`` (``--cv``)
replaces them all.  A measured cv of 0 (every time equal) is a deterministic
time, which the concurrent chain cannot hold: a ``measured-cv-zero`` error.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from collabassess.data.table import (
    LINE,
    CsvSource,
    CsvText,
    data_error,
    data_finding,
    numeric_column,
    read_table,
    source_of,
)
from collabassess.diagnostics import Diagnostic, Severity, closest_name, quoted
from collabassess.engine.concurrent import (
    EvaluationOptions,
    action_cv,
    timed_network,
)
from collabassess.engine.methods import answer_variant
from collabassess.engine.select import VariantModel, variant_model
from collabassess.engine.uncertainty import (
    DEFAULT_CI_LEVEL,
    DEFAULT_DRAWS,
    EpisodeTally,
    apr_draws,
    estimate_interval,
    experiment_generator,
)
from collabassess.exception import DataError, DataWarning, SelectionError
from collabassess.levels import parse_level, variant_words
from collabassess.markov.chain import (
    EXPLICIT_SOLVE_MAX_STATES,
    ChainParameters,
    apr_closed_form,
    generator,
    state_meanings,
    stationary_explicit,
)
from collabassess.parallel import LocalRunner, Runner
from collabassess.plan.reduce import Reduction, depends_on, segment_information
from collabassess.results import (
    ActionCv,
    EpisodeSubPlanTime,
    ExperimentResult,
    MeasuredStudy,
    MeasuredSubPlan,
)
from collabassess.taskspec.spec import Spec
from collabassess.units import SECONDS_PER_HOUR

__all__ = ["CORE_COLUMNS", "Uncertainty", "measure_experiments"]

CORE_COLUMNS = ("experiment", "replicate", "action", "time", "success")
_TRUE = {"1", "1.0", "true", "True"}


def _variant_of(
    spec: Spec, file: CsvSource, line: int, meta: dict[str, str], columns: list[str]
) -> tuple[str, dict[str, bool]]:
    plans = list(spec.model.task_plans)
    if "task_plan" in meta:
        plan_id = meta["task_plan"]
        if plan_id not in spec.model.task_plans:
            raise data_error(
                file,
                line,
                "task_plan",
                "unknown-task-plan",
                f"task plan {quoted(plan_id)} is not in the spec",
                f"task plans: {', '.join(plans)}",
            )
    elif len(plans) == 1:
        plan_id = plans[0]
    else:
        raise data_error(
            file,
            1,
            None,
            "missing-column",
            "the spec has several task plans, so the data needs a task_plan column",
            f"add a task_plan column with one of {', '.join(plans)}",
        )
    variant = {}
    for factor in spec.model.task_plans[plan_id].factors:
        if factor not in columns:
            raise data_error(
                file,
                1,
                factor,
                "missing-column",
                f"task plan {quoted(plan_id)} has factor {quoted(factor)}, but the data has no "
                f"column {quoted(factor)}",
                "add it with on/off (or 1/0) per row",
            )
        variant[factor] = _level(file, line, factor, meta[factor])
    return plan_id, variant


def _level(file: CsvSource, line: int, factor: str, cell: str) -> bool:
    """A factor column's cell as its level, or a located refusal."""
    level = parse_level(cell)
    if level is None:
        raise data_error(
            file,
            line,
            factor,
            "bad-level",
            f"{quoted(cell)} is not a factor level",
            "write 1/0, +/-, true/false, on/off or yes/no",
        )
    return level


def measure_experiments(
    spec: Spec,
    path: str | Path | CsvText,
    progress: Callable[[int, int, str], None] | None = None,
    options: EvaluationOptions | None = None,
    task_plans: list[str] | None = None,
    uncertainty: Uncertainty | None = None,
    runner: Runner | None = None,
) -> MeasuredStudy:
    """Read a long experiment CSV and compute each experiment's information and APR.

    The measured information goes through the chain of ``options.semantics``
    (the thesis chain of equivalent sub-plans by default); with ``task_plans``
    only the experiments of those task plans are kept.  Each APR gets the
    bootstrap interval of :mod:`collabassess.engine.uncertainty` at
    ``uncertainty.level`` (default 0.95, 2000 draws, seed 2026).  Experiments are
    independent tasks: a ``runner`` (local processes, a Dask cluster) spreads
    them, with results identical to a run here.

    Raises
    ------
    DataError
        Located (file, row, column) for missing columns, unknown actions, bad
        numbers, success not 0/1, varying metadata, actions outside the
        experiment's variant, an episode that goes on after a failed detection,
        an action with two rows in one episode.

    Warns
    -----
    DataWarning
        An episode that stops with no failed check while later episodes of its
        experiment follow: likely rows lost.  It is counted as a cut-off last
        episode is (its passed checks as successes, its times; in the
        throughput, no product), so lost rows bias the success rates and the
        APR up; the finding is also in the experiment's ``findings``.
    """
    frame = read_table(path, CORE_COLUMNS)
    file = source_of(frame)
    if frame.empty:
        raise data_error(
            file,
            1,
            None,
            "no-rows",
            "the file has a header but no rows",
            "add one row per executed action",
        )
    columns = [c for c in frame.columns if c != LINE]
    meta_columns = [c for c in columns if c not in CORE_COLUMNS]
    times = numeric_column(frame, "time", file, non_negative=True)
    model = spec.model
    rows: list[dict[str, Any]] = [
        {str(k): v for k, v in row.items()} for row in frame.to_dict("records")
    ]
    by_experiment = _rows_by_experiment(rows, model.actions, file)
    _check_task_plans(spec, task_plans)
    experiments = []
    episode_times: list[EpisodeSubPlanTime] = []
    tasks = [
        _ExperimentTask(
            spec,
            file,
            name,
            [rows[i] for i in members],
            [times[i] for i in members],
            meta_columns,
            columns,
            options or EvaluationOptions(),
            uncertainty or Uncertainty(),
        )
        for name, members in by_experiment.items()
    ]
    for done, (result, per_episode) in enumerate((runner or LocalRunner()).map(_run_task, tasks)):
        if progress is not None:
            progress(done + 1, len(tasks), result.experiment)
        if task_plans and result.task_plan not in task_plans:
            continue
        for finding in result.findings:
            warnings.warn(finding.render(), DataWarning, stacklevel=2)
        experiments.append(result)
        episode_times.extend(per_episode)
    return MeasuredStudy(str(file), meta_columns, experiments, episode_times)


def _action_id_hint(action: str, actions: Any) -> str:
    """Use the spec's action ids: the closest one first, where the id looks like a typo."""
    close = closest_name(action, actions)
    return (
        f"did you mean {quoted(close)}? use the spec's action ids"
        if close
        else ("use the spec's action ids")
    )


def _rows_by_experiment(
    rows: list[dict[str, Any]], actions: Any, file: CsvSource
) -> dict[str, list[int]]:
    """The row indices of each experiment, in file order.

    Every row's experiment name, action and success are checked on the way
    (located errors).
    """
    by_experiment: dict[str, list[int]] = {}
    for i, row in enumerate(rows):
        name = str(row["experiment"]).strip()
        if not name:
            raise data_error(
                file,
                int(row[LINE]),
                "experiment",
                "empty-cell",
                "the experiment name is empty",
                "name every row's experiment",
            )
        action = str(row["action"]).strip()
        if action not in actions:
            raise data_error(
                file,
                int(row[LINE]),
                "action",
                "unknown-action",
                f"action {quoted(action)} is not in the spec",
                _action_id_hint(action, actions),
            )
        success = str(row["success"]).strip()
        if success not in {"0", "1", "0.0", "1.0", "true", "false", "True", "False"}:
            raise data_error(
                file,
                int(row[LINE]),
                "success",
                "bad-success",
                f"success must be 0 or 1, got {quoted(success)}",
                "write 1 when the action succeeded, 0 when it failed",
            )
        by_experiment.setdefault(name, []).append(i)
    return by_experiment


def _check_task_plans(spec: Spec, task_plans: list[str] | None) -> None:
    """Refuse a ``task_plans`` selection naming a plan the spec does not have."""
    for name in task_plans or ():
        if name not in spec.model.task_plans:
            raise SelectionError(
                "task_plan",
                name,
                "is not a task plan of this spec; it has " + ", ".join(spec.model.task_plans),
            )


@dataclass
class _Tally:
    """What the episodes of one experiment add up to, action by action."""

    sums: dict[str, float] = field(default_factory=dict)
    attempts: dict[str, int] = field(default_factory=dict)
    successes: dict[str, int] = field(default_factory=dict)
    subplan_times: list[EpisodeSubPlanTime] = field(default_factory=list)
    episode_good: list[int] = field(default_factory=list)
    episode_time: list[float] = field(default_factory=list)
    #: Running total of observed time, s (episode times are differences of it).
    observed: float = 0.0
    #: Per episode: action -> [time summed, attempts, successes] (for the bootstrap).
    per_episode: list[dict[str, list[float]]] = field(default_factory=list)
    #: Per action: (time, line) of every row, in file order (for its cv).
    observations: dict[str, list[tuple[float, int]]] = field(default_factory=dict)

    def count(self, action: str, time: float, ok: bool, line: int = 0) -> None:
        self.observations.setdefault(action, []).append((time, line))
        self.sums[action] = self.sums.get(action, 0.0) + time
        self.attempts[action] = self.attempts.get(action, 0) + 1
        self.successes[action] = self.successes.get(action, 0) + int(ok)
        entry = self.per_episode[-1].setdefault(action, [0.0, 0, 0])
        entry[0] += time
        entry[1] += 1
        entry[2] += int(ok)

    def episode_tally(self) -> EpisodeTally:
        """The per-episode observations as arrays, action by action."""
        actions = list(self.attempts)

        def column(k: int, dtype: type) -> dict[str, Any]:
            return {
                a: np.array([e.get(a, [0.0, 0, 0])[k] for e in self.per_episode], dtype=dtype)
                for a in actions
            }

        return EpisodeTally(column(0, float), column(1, np.int64), column(2, np.int64))


@dataclass(frozen=True)
class _Experiment:
    """The rows of one experiment with what it is: task plan, variant and its model."""

    file: CsvSource
    name: str
    rows: list[dict[str, Any]]
    times: list[float]
    meta: dict[str, str]
    plan_id: str
    variant: dict[str, bool]
    chosen: VariantModel

    def action(self, i: int) -> str:
        return str(self.rows[i]["action"]).strip()

    def line(self, i: int) -> int:
        return int(self.rows[i][LINE])


def _check_metadata(
    file: CsvSource,
    name: str,
    rows: list[dict[str, Any]],
    meta: dict[str, str],
    variant: dict[str, bool],
) -> None:
    """Every row of an experiment has its first row's metadata (``meta``).

    A factor column holds the same *level* on every row, however it is
    spelled (``on`` and ``1`` agree), and a cell that is no level is refused
    as such on its own line; the first row's were read into ``variant``.
    The other columns (``task_plan`` among them) are compared first: a row
    of another task plan is that, not a bad level of the first row's plan.
    """
    first = rows[0]
    in_order = sorted(meta, key=lambda c: c in variant)  # factors last (a stable sort)
    for row in rows[1:]:
        for c in in_order:
            cell, expected = str(row[c]).strip(), meta[c]
            if c in variant:
                same = _level(file, int(row[LINE]), c, cell) == variant[c]
            else:
                same = cell == expected
            if not same:
                raise data_error(
                    file,
                    int(row[LINE]),
                    c,
                    "metadata-varies",
                    f"{quoted(c)} is {quoted(cell)} here but {quoted(expected)} on "
                    f"line {first[LINE]} of the same experiment {quoted(name)}",
                    "metadata columns must be constant within an experiment",
                )


def _episodes_of(spec: Spec, exp: _Experiment) -> dict[str, list[int]]:
    """Row indices per replicate; refuses actions outside the experiment's variant."""
    actions = spec.model.actions
    if all(actions[exp.action(i)].kind != "manipulation" for i in range(len(exp.rows))):
        raise data_error(
            exp.file,
            exp.line(0),
            "action",
            "no-episodes",
            f"experiment {quoted(exp.name)} has only setup and troubleshooting rows: "
            "no episode ran",
            "add the rows of its executed manipulation actions",
        )
    chosen = exp.chosen
    allowed = set(chosen.structure.actions()) | {
        chosen.resolved.setup,
        chosen.resolved.troubleshooting,
    }
    episodes: dict[str, list[int]] = {}
    for i, row in enumerate(exp.rows):
        if exp.action(i) not in allowed:
            raise data_error(
                exp.file,
                exp.line(i),
                "action",
                "action-not-in-variant",
                f"{quoted(exp.action(i))} is not part of task plan {quoted(exp.plan_id)} in "
                f"this variant ({variant_words(exp.variant, ', ') or 'no factors'})",
                "check the experiment's factor columns",
            )
        episodes.setdefault(str(row["replicate"]).strip(), []).append(i)
    return episodes


def _walk_episode(
    spec: Spec,
    exp: _Experiment,
    replicate: str,
    members: list[int],
    tally: _Tally,
    needs: dict[str, set[str]],
) -> str | None:
    """Count one episode's rows; record its sub-plan times, its time and whether it yielded.

    Returns the first measured action (one the experiment records somewhere)
    that the episode stopped before, when no check is seen to fail, or may
    have failed unrecorded: the episode was cut off.
    """
    reduction = exp.chosen.reduction
    before = tally.observed
    tally.per_episode.append({})
    failed_at: int | None = None
    failed_action = ""
    ran: dict[str, float] = {}
    for i in members:
        action = exp.action(i)
        info = spec.model.actions[action]
        ok = str(exp.rows[i]["success"]).strip() in _TRUE
        if info.kind == "manipulation":
            if failed_at is not None and depends_on(reduction, failed_action, action):
                raise data_error(
                    exp.file,
                    exp.line(i),
                    "action",
                    "after-failure",
                    f"episode {quoted(replicate)} of {quoted(exp.name)} goes on after the "
                    f"failed detection action on line {failed_at}",
                    "an episode stops at its first failed detection action",
                )
            if not ok and not info.detection:
                raise data_error(
                    exp.file,
                    exp.line(i),
                    "success",
                    "failure-not-detection",
                    f"{quoted(action)} is not a detection action, so its failure cannot be "
                    "observed",
                    "write 1, or make it a detection action in the spec",
                )
            if not ok and failed_at is None:
                failed_at, failed_action = exp.line(i), action
            if action in ran:
                raise _repeated(exp, replicate, members, i)
            ran[action] = exp.times[i]
        else:
            tally.observed += exp.times[i]  # setup and troubleshooting run alone
        tally.count(action, exp.times[i], ok, exp.line(i))
    manipulation = 0.0
    for j, elapsed, complete in _segment_times(reduction, ran):
        manipulation += elapsed
        if complete:
            tally.subplan_times.append(
                EpisodeSubPlanTime(exp.name, replicate, f"SP{j + 1}", elapsed)
            )
    checks = (a for a in exp.chosen.structure.actions() if spec.model.actions[a].detection)
    # A check the data never shows may have failed unrecorded: troubleshooting is no gap then.
    failed = failed_at is not None or any(a not in needs for a in checks)
    lost = _lost_row(exp, replicate, members, ran, needs, failed=failed)
    if lost is not None:
        raise lost
    good = failed_at is None and all(a in ran for a in exp.chosen.structure.actions())
    tally.observed += manipulation
    tally.episode_good.append(int(good))
    tally.episode_time.append(tally.observed - before)
    if failed or not ran:  # a failure, or setup and troubleshooting rows alone
        return None
    return next((a for a in needs if a not in ran), None)  # needs is in plan order


def _lost_row(
    exp: _Experiment,
    replicate: str,
    members: list[int],
    ran: dict[str, float],
    needs: dict[str, set[str]],
    *,
    failed: bool,
) -> DataError | None:
    """A row an episode must have lost, or None.

    An action cannot run before the actions it waits for (``needs``: the
    ones the experiment measures somewhere, upstream of it in the plan), and
    troubleshooting follows only a failed check (``failed``: one was recorded,
    or the plan has a check the data never shows).  Either gap, left as it is,
    would bias the measured success rates and the APR (a failed check's row
    lost, a mistyped replicate).  An episode cut off at its end is no gap: it
    yields no product, and its actions' times count.
    """
    for i in members:
        action = exp.action(i)
        if action == exp.chosen.resolved.troubleshooting and not failed:
            return data_error(
                exp.file,
                exp.line(i),
                "action",
                "troubleshooting-without-failure",
                f"episode {quoted(replicate)} of {quoted(exp.name)} has a troubleshooting "
                "row but no failed detection action",
                "add the failed check's row (success 0), or check the replicate column",
            )
        waited = sorted(needs.get(action, set()) - ran.keys())  # none for setup rows
        if waited:
            return data_error(
                exp.file,
                exp.line(i),
                "action",
                "missing-row",
                f"episode {quoted(replicate)} of {quoted(exp.name)} runs {quoted(action)} "
                f"but has no row for {quoted(waited[0])}, which it waits for",
                "add the missing row, or check the replicate column",
            )
    return None


def _repeated(exp: _Experiment, replicate: str, members: list[int], i: int) -> DataError:
    """An action's second row in one episode: an attempt runs each action once.

    Counted, it would be one more attempt of the action and move its mean time.
    """
    action = exp.action(i)
    first = next(k for k in members if exp.action(k) == action)
    return data_error(
        exp.file,
        exp.line(i),
        "action",
        "repeated-row",
        f"episode {quoted(replicate)} of {quoted(exp.name)} has a second row for "
        f"{quoted(action)} (the first is on line {exp.line(first)}): an attempt runs each "
        "action once",
        "remove the repeated row, or check the replicate column (a new attempt is a new replicate)",
    )


def _cut_off(exp: _Experiment, replicate: str, members: list[int], cut_before: str) -> Diagnostic:
    """The warning about an episode that stops with no failed check while later episodes follow.

    At the end of an experiment that is a recording stopped; in the middle,
    more likely its last rows were lost.  Either way the checks it passed
    count as successes and its actions' times count, while the chain never
    sees an attempt that yielded nothing: if rows were lost (a failed check's
    among them), the success rates and the APR come out too high, and only
    the observed throughput counts the episode as one without a product.
    """
    last = members[-1]
    return data_finding(
        exp.file,
        exp.line(last),
        "action",
        "cut-off-episode",
        f"episode {quoted(replicate)} of {quoted(exp.name)} stops after "
        f"{quoted(exp.action(last))} before {quoted(cut_before)} ran, with no failed check, "
        "though later episodes follow: its passed checks count as successes, so if rows "
        "were lost the success rates and the APR are too high",
        "if its last rows were lost, add them; if a check failed, add its row with success 0",
        Severity.WARNING,
    )


def _waits_for(exp: _Experiment) -> dict[str, set[str]]:
    """For each action the experiment measures, the nearest measured actions upstream of it.

    Actions the data never shows and coordination nodes are looked through
    (one pass in topological order).
    An episode in which each action that ran has these has every measured
    action upstream of it, by induction along the plan.  The actions are keyed
    in plan (topological) order.
    """
    kinds = exp.chosen.resolved
    measured = {exp.action(i) for i in range(len(exp.rows))} - {kinds.setup, kinds.troubleshooting}
    graph = exp.chosen.reduction.graph
    order = graph.topological_order() or []
    nearest: dict[str, set[str]] = {}
    for node in order:
        nearest[node] = set().union(
            *({p} if p in measured else nearest[p] for p in graph.predecessors(node))
        )
    return {a: nearest[a] for a in order if a in measured}  # in plan order: see _walk_episode


def _one_experiment(
    spec: Spec,
    file: CsvSource,
    name: str,
    rows: list[dict[str, Any]],
    times: list[float],
    meta_columns: list[str],
    columns: list[str],
    options: EvaluationOptions,
    uncertainty: Uncertainty,
) -> tuple[ExperimentResult, list[EpisodeSubPlanTime]]:
    meta = {c: str(rows[0][c]).strip() for c in meta_columns}
    plan_id, variant = _variant_of(spec, file, int(rows[0][LINE]), meta, columns)
    _check_metadata(file, name, rows, meta, variant)
    exp = _Experiment(
        file, name, rows, times, meta, plan_id, variant, variant_model(spec, plan_id, variant)
    )
    tally = _Tally()
    episodes = _episodes_of(spec, exp)
    needs = _waits_for(exp)
    findings = []
    for k, (replicate, members) in enumerate(episodes.items()):
        cut_before = _walk_episode(spec, exp, replicate, members, tally, needs)
        if cut_before is not None and k < len(episodes) - 1:
            findings.append(_cut_off(exp, replicate, members, cut_before))
    cvs = _action_cvs(spec, exp, tally, options) if options.semantics == "concurrent" else {}
    result = dataclasses.replace(
        _result(spec, exp, tally, len(episodes), options, cvs), findings=tuple(findings)
    )
    return _with_interval(spec, exp, tally, result, options, uncertainty), tally.subplan_times


@dataclass(frozen=True)
class _ExperimentTask:
    spec: Spec
    file: CsvSource
    name: str
    rows: list[dict[str, Any]]
    times: list[float]
    meta_columns: list[str]
    columns: list[str]
    options: EvaluationOptions
    uncertainty: Uncertainty


def _run_task(task: _ExperimentTask) -> tuple[ExperimentResult, list[EpisodeSubPlanTime]]:
    return _one_experiment(
        task.spec,
        task.file,
        task.name,
        task.rows,
        task.times,
        task.meta_columns,
        task.columns,
        task.options,
        task.uncertainty,
    )


@dataclass(frozen=True)
class Uncertainty:
    """How the APR intervals are drawn: level, number of draws, seed."""

    level: float = DEFAULT_CI_LEVEL
    draws: int = DEFAULT_DRAWS
    seed: int = 2026


def _with_interval(
    spec: Spec,
    exp: _Experiment,
    tally: _Tally,
    result: ExperimentResult,
    options: EvaluationOptions,
    uncertainty: Uncertainty,
) -> ExperimentResult:
    chosen = exp.chosen
    episodes = tally.episode_tally()
    draws = apr_draws(
        spec.model,
        chosen.reduction,
        chosen.resolved.setup,
        chosen.resolved.troubleshooting,
        episodes,
        chosen.times,
        chosen.successes,
        draws=uncertainty.draws,
        rng=experiment_generator(uncertainty.seed, exp.name),
        options=options,
        cvs=_solved_cvs(result.action_cv, options),
    )
    return dataclasses.replace(
        result,
        apr_ci=estimate_interval(result.apr, draws, uncertainty.level),
        ci_level=uncertainty.level,
        apr_draws=draws,
        episode_tally=episodes,
    )


def _action_cvs(
    spec: Spec, exp: _Experiment, tally: _Tally, options: EvaluationOptions
) -> dict[str, ActionCv]:
    """Each action's cv for the concurrent chain: ``--cv``, else measured, else the spec's.

    Raises
    ------
    DataError
        ``measured-cv-zero``: an action of the network ran at least twice, always
        for the same time > 0.
    """
    chosen = exp.chosen
    network = set(chosen.structure.actions())
    out = {}
    for a in _every_action(chosen):
        seen = tally.observations.get(a, [])
        times = np.array([t for t, _ in seen])
        if options.cv is not None:
            out[a] = ActionCv(float(options.cv), "override", len(seen))
        elif len(times) >= 2 and times.mean() > 0:
            if a in network and bool(np.all(times == times[0])):
                raise _zero_cv(exp, a, float(times[0]), len(times), seen[0][1])
            cv = float(times.std(ddof=1) / times.mean())
            out[a] = ActionCv(cv, "measured", len(seen))
        else:
            out[a] = ActionCv(action_cv(spec.model, a), "spec", len(seen))
    return out


def _zero_cv(exp: _Experiment, action: str, time: float, n: int, line: int) -> DataError:
    return data_error(
        exp.file,
        line,
        "time",
        "measured-cv-zero",
        f"action {quoted(action)} took {time:g} s in each of its {n} runs in experiment "
        f"{quoted(exp.name)}: its measured cv is 0, a deterministic time, which the concurrent "
        "chain cannot hold",
        "fix every cv with cv=..., record the times at their real resolution, or evaluate "
        "with semantics='thesis'",
    )


def _solved_cvs(cvs: dict[str, ActionCv], options: EvaluationOptions) -> dict[str, float] | None:
    """The per-action cvs the concurrent chain takes (none: ``--cv`` applies to all)."""
    return None if options.cv is not None else {a: c.cv for a, c in cvs.items()}


def _concurrent(
    spec: Spec,
    exp: _Experiment,
    info: tuple[dict[str, Any], dict[str, Any]],
    options: EvaluationOptions,
    cvs: dict[str, ActionCv],
) -> tuple[float, list[str], NDArray[np.float64]]:
    """APR, states (when few enough to list) and stationary distribution of the chain."""
    chosen = exp.chosen
    mean_t, rate = info
    net = timed_network(
        spec.model,
        chosen.reduction,
        {a: float(v[0]) for a, v in mean_t.items()},
        {a: float(v[0]) for a, v in rate.items()},
        chosen.resolved.setup,
        chosen.resolved.troubleshooting,
        options.cv,
        cvs=_solved_cvs(cvs, options),
    )
    answer = answer_variant(net, options, where=f"experiment {quoted(exp.name)}")
    if answer.states is None or answer.stationary is None:
        return answer.apr, [], np.array([])
    return answer.apr, list(answer.states), answer.stationary


def _measured_information(
    spec: Spec, chosen: VariantModel, tally: _Tally
) -> tuple[dict[str, NDArray[np.float64]], dict[str, NDArray[np.float64]]]:
    """Each action's mean time and success rate as measured.

    The time is the mean over attempts; a detection action's success is
    successes / attempts; an action never attempted keeps its nominal values.
    """
    attempts = tally.attempts
    mean_t = {
        a: np.array([tally.sums[a] / attempts[a] if a in attempts else nominal])
        for a, nominal in chosen.times.items()
    }
    rate = {
        a: np.array(
            [
                tally.successes[a] / attempts[a]
                if a in attempts and spec.model.actions[a].detection
                else nominal
            ]
        )
        for a, nominal in chosen.successes.items()
    }
    return mean_t, rate


def _refuse_zero_times(exp: _Experiment, tau: NDArray[np.float64], ids: list[str]) -> None:
    """A sub-plan measured at 0 s has no rate: refuse it, located at the experiment."""
    if np.any(tau <= 0):
        j = int(np.flatnonzero(tau <= 0)[0])
        raise data_error(
            exp.file,
            exp.line(0),
            "time",
            "subplan-zero-time",
            f"sub-plan {ids[j]} of experiment {quoted(exp.name)} has a mean time of 0 s",
            "times must be measured in seconds and > 0",
        )


def _result(
    spec: Spec,
    exp: _Experiment,
    tally: _Tally,
    episodes: int,
    options: EvaluationOptions,
    cvs: dict[str, ActionCv],
) -> ExperimentResult:
    """Measured information -> equivalent sub-plans -> chain -> APR.

    An action's time is its mean over attempts; a detection action's success
    is successes / attempts; unmeasured actions keep their nominal values.
    """
    chosen, attempts = exp.chosen, tally.attempts
    mean_t, rate = _measured_information(spec, chosen, tally)
    tau, r = segment_information(chosen.reduction, mean_t, rate)
    tau, r = tau[0], r[0]
    t0 = float(mean_t[chosen.resolved.setup][0])
    t_r = float(mean_t[chosen.resolved.troubleshooting][0])
    ids = [f"SP{j + 1}" for j in range(len(tau))]
    _refuse_zero_times(exp, tau, ids)
    params = ChainParameters.of(tau, r, t0, t_r)
    states, meanings = params.states, state_meanings(ids)
    pi = (
        stationary_explicit(generator(params))
        if len(tau) + 2 <= EXPLICIT_SOLVE_MAX_STATES
        else np.array([])
    )
    apr = float(apr_closed_form(tau, r, t0, t_r))
    if options.semantics == "concurrent":
        apr, states, pi = _concurrent(spec, exp, (mean_t, rate), options, cvs)
        meanings = list(states)
    subplans = [
        MeasuredSubPlan(ids[j], list(seg.actions), float(tau[j]), float(r[j]))
        for j, seg in enumerate(chosen.reduction.segments)
    ]
    good, observed = sum(tally.episode_good), tally.observed
    return ExperimentResult(
        experiment=exp.name,
        metadata=exp.meta,
        task_plan=exp.plan_id,
        variant=exp.variant,
        episodes=episodes,
        subplans=subplans,
        setup_time=t0,
        troubleshooting_time=t_r,
        action_times={a: float(v[0]) for a, v in mean_t.items()},
        action_success={a: float(v[0]) for a, v in rate.items()},
        attempts=dict(attempts),
        apr=apr,
        states=states,
        state_meanings=meanings,
        stationary=[float(p) for p in pi],
        unmeasured=_unmeasured(chosen, attempts),
        good_products=good,
        observed_time=observed,
        success=math.prod(s.success for s in subplans),
        total_time=sum(s.time for s in subplans) + t0 + t_r,
        apr_per_hour=apr * SECONDS_PER_HOUR,
        throughput=good / observed if observed > 0 else 0.0,
        episode_good=tally.episode_good,
        episode_time=tally.episode_time,
        semantics=options.semantics,
        action_cv=cvs,
    )


def _every_action(chosen: VariantModel) -> list[str]:
    """The variant's actions in plan order, then its setup and troubleshooting actions."""
    every = [*chosen.structure.actions(), chosen.resolved.setup, chosen.resolved.troubleshooting]
    return list(dict.fromkeys(every))


def _unmeasured(chosen: VariantModel, attempts: dict[str, int]) -> list[str]:
    """The variant's actions, setup and troubleshooting included, that no row measured."""
    return [a for a in _every_action(chosen) if a not in attempts]


def _segment_times(
    reduction: Reduction, measured: dict[str, float]
) -> list[tuple[int, float, bool]]:
    """(index, wall-clock time, complete) of each sub-plan an episode reached.

    The time is the critical path over the actions that ran (a failed
    sub-plan counts up to its failure).
    """
    out = []
    for j, seg in enumerate(reduction.segments):
        if any(a in measured for a in seg.actions):
            t = np.array([[measured.get(a, 0.0) for a in seg.actions]])
            out.append((j, float(seg.time(t)[0]), all(a in measured for a in seg.actions)))
    return out
