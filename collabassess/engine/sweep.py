"""Sweeps of any number of variants in bounded memory.

A plan's variants are enumerated lazily in variant order and evaluated in
chunks (2^16 by default); each chunk updates a mergeable tally (the best N
variants, the worst, the APR quartiles) and can be rendered to output rows
where it was computed.  Nothing ever holds every variant: peak memory
depends on the chunk size, not on the number of variants (the exact
quartiles keep 8 bytes a variant up to 2^24 variants; beyond that they are
binned).  When the chunks are done, the N best variants of each plan are
evaluated again in full detail for the outputs that show variants one by one.

Chunks are independent tasks: a :class:`~collabassess.parallel.Runner` runs
them here or on a Dask cluster and hands the outcomes back in order, so every
output is byte-identical however the work was spread (Monte Carlo seeds are
derived per variant, never per chunk or worker).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from collabassess.engine.evaluate import (
    AnswerCache,
    Evaluation,
    PlanEvaluation,
    ShapeCache,
    evaluate_plan,
    plan_levels,
    selected_plans,
)
from collabassess.engine.options import EvaluationOptions
from collabassess.engine.ranking import check_rank_by, rank_scores
from collabassess.exception import LimitError, ParameterError
from collabassess.markov.limits import LOCAL_VARIANT_LIMIT, PER_VARIANT_CHAIN_LIMIT
from collabassess.parallel import LocalRunner, Runner
from collabassess.plan.variants import VariantSelection, select_variants
from collabassess.results import BestVariant, PlanSummary
from collabassess.streaming import HISTOGRAM_RELATIVE_WIDTH, BestRows, QuantileSketch
from collabassess.taskspec.spec import Spec

__all__ = [
    "CHUNK_VARIANTS",
    "DEFAULT_TOP",
    "LOCAL_VARIANT_LIMIT",
    "PER_VARIANT_CHAIN_LIMIT",
    "ChunkOutcome",
    "ChunkTask",
    "ChunkWork",
    "PlanTally",
    "SweepPlan",
    "check_sweep_limits",
    "plan_summaries",
    "plan_sweep",
    "sweep_spec",
]

#: Variants shown per task plan unless told otherwise.
DEFAULT_TOP = 20
#: Variants evaluated per chunk: large enough for numpy to pay its overheads
#: once, small enough that a chunk's arrays stay in cache-friendly tens of MB
#: (measured at 2^20 variants and 80 actions: 2^14 is as fast as 2^16 and
#: halves the peak memory).
CHUNK_VARIANTS = 1 << 14
#: Variants per chunk when every variant solves or simulates its own chain.
PER_VARIANT_CHUNK = 8
#: Variants of any sweep, cluster or not.
CLUSTER_VARIANT_LIMIT = 1 << 40


@dataclass(frozen=True)
class SweepPlan:
    """One task plan of a sweep: its id, factors and selected variants."""

    plan_id: str
    factors: tuple[str, ...]
    selection: VariantSelection

    def variant(self, row: int) -> dict[str, bool]:
        """Variant ``row`` (variant order) as factor -> on."""
        levels = self.selection.matrix(np.array([row], dtype=np.int64))[0]
        return {f: bool(v) for f, v in zip(self.factors, levels, strict=True)}


@dataclass(frozen=True)
class ChunkTask:
    """Selection entries ``start`` ... ``stop`` - 1 of plan ``plan_index``."""

    plan_index: int
    start: int
    stop: int


class PlanTally:
    """A plan's running summary: best ``top`` rows, the worst row and the APR quartiles.

    With ``ranked`` it also keeps the best ``top`` rows by another score (a
    ``--rank-by`` key other than APR): those are the rows shown.
    """

    def __init__(self, expected: int, top: int, *, ranked: bool = False) -> None:
        self.best = BestRows(top)
        self.worst = BestRows(1)  # of -APR: the smallest APR, first in variant order on a tie
        self.quantiles = QuantileSketch(expected)
        self.ranked = BestRows(top) if ranked else None

    def add(
        self,
        apr: NDArray[np.float64],
        rows: NDArray[np.int64],
        scores: NDArray[np.float64] | None = None,
    ) -> None:
        """Take in a chunk's APRs and variant rows (and, when ranked, their scores)."""
        self.best.add(apr, rows)
        self.worst.add(-apr, rows)
        self.quantiles.add(apr)
        if self.ranked is not None and scores is not None:
            self.ranked.add(scores, rows)

    def merge(self, other: PlanTally) -> None:
        """Take in another tally (of other rows of the same plan)."""
        self.best.merge(other.best)
        self.worst.merge(other.worst)
        self.quantiles.merge(other.quantiles)
        if self.ranked is not None and other.ranked is not None:
            self.ranked.merge(other.ranked)

    @property
    def shown(self) -> NDArray[np.int64]:
        """The rows to show: the best ``top`` by the ranking's score."""
        return (self.ranked if self.ranked is not None else self.best).ids

    def summary(self, plan: SweepPlan, shown: int) -> PlanSummary:
        """The plan's :class:`~collabassess.results.PlanSummary`."""
        best_row, worst_row = int(self.best.ids[0]), int(self.worst.ids[0])
        exact = self.quantiles.exact
        return PlanSummary(
            task_plan=plan.plan_id,
            variants=self.quantiles.count,
            shown=shown,
            best=BestVariant(float(self.best.values[0]), plan.variant(best_row)),
            worst=BestVariant(float(-self.worst.values[0]), plan.variant(worst_row)),
            quartiles=self.quantiles.quartiles(),
            quartiles_exact=exact,
            quartiles_relative_error=0.0 if exact else HISTOGRAM_RELATIVE_WIDTH,
        )


@dataclass
class ChunkOutcome:
    """What a chunk gives back: its tally and, with a renderer, its rendered rows."""

    plan_index: int
    tally: PlanTally
    payload: Any = None


#: Renders one evaluated chunk (CSV text, an Arrow record batch, JSON items ...).
ChunkRenderer = Callable[[PlanEvaluation], Any]


@dataclass
class ChunkWork:
    """Evaluates chunks of a sweep; sent once to each worker of a cluster."""

    spec: Spec
    plans: tuple[SweepPlan, ...]
    options: EvaluationOptions
    top: int
    renderer: ChunkRenderer | None = None
    shapes: ShapeCache = field(default_factory=dict)
    #: Concurrent answers found so far (in this process): the variants shown at the end
    #: are not answered a second time.
    answers: AnswerCache = field(default_factory=dict)
    rank_by: str = "apr"

    def evaluate(self, task: ChunkTask) -> PlanEvaluation:
        """The chunk's variants, evaluated."""
        plan = self.plans[task.plan_index]
        rows = plan.selection.rows(task.start, task.stop)
        return evaluate_plan(
            self.spec,
            plan.plan_id,
            options=self.options,
            rows=rows,
            shapes=self.shapes,
            answers=self.answers,
        )

    def __call__(self, task: ChunkTask) -> ChunkOutcome:
        """Evaluate, tally and render one chunk."""
        evaluation = self.evaluate(task)
        ranked = self.rank_by != "apr"
        tally = PlanTally(len(evaluation.rows), self.top, ranked=ranked)
        scores = rank_scores(evaluation, self.rank_by) if ranked else None
        tally.add(evaluation.apr, evaluation.rows, scores)
        payload = self.renderer(evaluation) if self.renderer is not None else None
        return ChunkOutcome(task.plan_index, tally, payload)


def plan_sweep(
    spec: Spec,
    task_plans: list[str] | None = None,
    variant_filter: Mapping[str, bool] | None = None,
    *,
    unnamed_off: bool = False,
) -> tuple[SweepPlan, ...]:
    """The plans of a sweep and their selected variants, checked, before any work.

    Raises
    ------
    SelectionError
        A task plan or factor the spec does not have.
    """
    plans = []
    for name in selected_plans(spec, task_plans, variant_filter):
        factors = tuple(spec.model.task_plans[name].factors)
        levels = plan_levels(spec, name, variant_filter, unnamed_off)
        plans.append(SweepPlan(name, factors, select_variants(factors, levels)))
    return tuple(plans)


def check_sweep_limits(
    plans: tuple[SweepPlan, ...], options: EvaluationOptions, *, distributed: bool
) -> int:
    """The number of variants of the sweep, after checking it against the limits.

    Raises
    ------
    LimitError
        The sweep is too large for one machine (or for any), with the option
        that makes it fit.
    """
    total = sum(p.selection.count for p in plans)
    per_variant = options.semantics == "concurrent" or options.monte_carlo is not None
    what = (
        "each solving or simulating its own chain" if per_variant else "under the thesis semantics"
    )
    if total > CLUSTER_VARIANT_LIMIT:
        raise LimitError(
            f"the sweep has {total:,} variants, more than {CLUSTER_VARIANT_LIMIT:,} on any "
            "cluster; fix some factors with where='FACTOR=on|off' (each halves it)",
            parameter="where",
        )
    local_limit = PER_VARIANT_CHAIN_LIMIT if per_variant else LOCAL_VARIANT_LIMIT
    if not distributed and total > local_limit:
        raise LimitError(
            f"the sweep has {total:,} variants {what}; one machine takes at most "
            f"{local_limit:,}: fix some factors with where='FACTOR=on|off', or spread the "
            "chunks over a Dask cluster with scheduler='ADDRESS'",
            parameter="where",
        )
    return total


def _tasks(plans: tuple[SweepPlan, ...], chunk: int) -> Iterator[ChunkTask]:
    for index, plan in enumerate(plans):
        for start in range(0, plan.selection.count, chunk):
            yield ChunkTask(index, start, min(start + chunk, plan.selection.count))


def sweep_spec(
    spec: Spec,
    task_plans: list[str] | None = None,
    variant_filter: Mapping[str, bool] | None = None,
    options: EvaluationOptions | None = None,
    *,
    unnamed_off: bool = False,
    top: int = DEFAULT_TOP,
    chunk: int = CHUNK_VARIANTS,
    renderer: ChunkRenderer | None = None,
    sink: Callable[[Any], None] | None = None,
    runner: Runner | None = None,
    progress: Callable[[int, int], None] | None = None,
    rank_by: str = "apr",
) -> Evaluation:
    """Sweep the selected variants in chunks; the result shows each plan's ``top`` best.

    ``renderer`` turns each evaluated chunk into output (run where the chunk
    was computed); ``sink`` receives those outputs in variant order, plan by
    plan; ``progress(done, total)`` is told the variants done after each
    chunk (chunks of at most PER_VARIANT_CHUNK variants when each variant
    solves or simulates its own chain, so that it is told often).  The
    returned :class:`Evaluation` holds, per plan, its ``top`` best variants by
    ``rank_by`` (in variant order) evaluated in full, and ``summaries`` of all.

    Raises
    ------
    SelectionError, LimitError, SpecInvalid
        Bad names; a sweep too large (before any work); a finding that only
        shows up on a variant.
    """
    if top < 1 or chunk < 1:
        wrong = "top" if top < 1 else "chunk"
        raise ParameterError(f"top={top} and chunk={chunk} must be at least 1", parameter=wrong)
    options = options or EvaluationOptions()
    runner = runner or LocalRunner()
    check_rank_by(spec, rank_by)
    plans = plan_sweep(spec, task_plans, variant_filter, unnamed_off=unnamed_off)
    check_sweep_limits(plans, options, distributed=not isinstance(runner, LocalRunner))
    ranked = rank_by != "apr"
    tallies = [PlanTally(p.selection.count, top, ranked=ranked) for p in plans]
    work = ChunkWork(spec, plans, options, top, renderer, rank_by=rank_by)
    if options.semantics == "concurrent" or options.monte_carlo is not None:
        chunk = min(chunk, PER_VARIANT_CHUNK)
    tasks = list(_tasks(plans, chunk))
    total, done = sum(p.selection.count for p in plans), 0
    for task, outcome in zip(tasks, runner.map(work, tasks), strict=True):
        tallies[outcome.plan_index].merge(outcome.tally)
        if sink is not None:
            sink(outcome.payload)
        done += task.stop - task.start
        if progress is not None:
            progress(done, total)
    shown = [
        evaluate_plan(
            spec,
            p.plan_id,
            options=options,
            rows=np.sort(t.shown),
            shapes=work.shapes,
            answers=work.answers,
        )
        for p, t in zip(plans, tallies, strict=True)
    ]
    summaries = {
        p.plan_id: t.summary(p, len(s.rows)) for p, t, s in zip(plans, tallies, shown, strict=True)
    }
    return Evaluation(spec, shown, options, summaries=summaries, top=top, rank_by=rank_by)


def plan_summaries(evaluation: Evaluation) -> dict[str, PlanSummary]:
    """The sweep's summaries, or (for an evaluation of every variant) made from its arrays."""
    if evaluation.summaries:
        return evaluation.summaries
    out = {}
    for plan in evaluation.plans:
        tally = PlanTally(len(plan.rows), 1)
        tally.add(plan.apr, plan.rows)
        sweep_plan = SweepPlan(plan.plan_id, plan.factors, VariantSelection(len(plan.factors)))
        out[plan.plan_id] = tally.summary(sweep_plan, len(plan.rows))
    return out
