"""Writing a sweep while it runs: CSV, Parquet and every-variant JSON, chunk by chunk.

Each chunk is rendered where it was evaluated (in this process or on a Dask
worker) and written in variant order as soon as its turn comes, so memory
holds a few chunks, never the sweep.  The renderers are small picklable
objects for that reason.

The streamed JSON is byte-identical to the document built in memory: its
head (everything before ``results``) and tail (ranking, dominance,
summary) come from the same document function with a placeholder where the
variants go.
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, BinaryIO

from collabassess.engine.evaluate import Evaluation, PlanEvaluation
from collabassess.engine.options import EvaluationOptions
from collabassess.engine.sweep import (
    CHUNK_VARIANTS,
    DEFAULT_TOP,
    ChunkRenderer,
    SweepPlan,
    check_sweep_limits,
    plan_sweep,
    sweep_spec,
)
from collabassess.exception import LimitError
from collabassess.parallel import LocalRunner, Runner
from collabassess.report.tabular import (
    CsvLayout,
    csv_bytes,
    layout_of,
    parquet_schema,
    record_batch,
)
from collabassess.taskspec.spec import Spec

__all__ = [
    "EVERY_VARIANT_JSON_LIMIT",
    "SHOWN_LIMIT",
    "STREAMED_FORMATS",
    "SweepRequest",
    "check_output_limits",
    "stream_sweep",
]

#: Formats written chunk by chunk (every variant).
STREAMED_FORMATS = ("csv", "parquet")
#: JSON with every variant in full detail is refused beyond this many variants.
EVERY_VARIANT_JSON_LIMIT = 1 << 20
#: Outputs that show variants one by one (text, Markdown, JSON) show at most this many.
SHOWN_LIMIT = 10_000
#: Rough size of a CSV row per column, for the free-space check (bytes).
_CSV_BYTES_PER_FIELD = 12
_PLACEHOLDER = "@@collabassess-results@@"


@dataclass(frozen=True)
class SweepRequest:
    """What to sweep and how to show it."""

    spec: Spec
    task_plans: list[str] | None = None
    variant_filter: Mapping[str, bool] | None = None
    options: EvaluationOptions = field(default_factory=EvaluationOptions)
    unnamed_off: bool = False
    top: int = DEFAULT_TOP
    every_variant: bool = False
    chunk: int = CHUNK_VARIANTS
    rank_by: str = "apr"

    def plans(self) -> tuple[SweepPlan, ...]:
        """The plans and their selections (names checked)."""
        return plan_sweep(
            self.spec, self.task_plans, self.variant_filter, unnamed_off=self.unnamed_off
        )

    def evaluate(
        self,
        runner: Runner | None = None,
        progress: Callable[[int, int], None] | None = None,
    ) -> Evaluation:
        """The sweep in memory: each plan's ``top`` best variants and the summaries."""
        return sweep_spec(
            self.spec,
            self.task_plans,
            self.variant_filter,
            self.options,
            unnamed_off=self.unnamed_off,
            top=self.top,
            runner=runner,
            progress=progress,
            rank_by=self.rank_by,
        )

    def layout(self, plans: tuple[SweepPlan, ...]) -> CsvLayout:
        """The CSV and Parquet columns."""
        return layout_of(
            (p.factors for p in plans),
            self.spec.model.economics is not None,
            self.options.semantics,
            self.options.monte_carlo is not None,
        )


def check_output_limits(
    request: SweepRequest, output_format: str, folder: Path | None, *, distributed: bool
) -> int:
    """The sweep's variant count, after refusing outputs too large to make.

    Raises
    ------
    LimitError
        With how large the output would be and the option that fits.
    """
    plans = request.plans()
    total = check_sweep_limits(plans, request.options, distributed=distributed)
    if output_format in STREAMED_FORMATS:
        pass
    elif output_format == "json" and request.every_variant:
        if total > EVERY_VARIANT_JSON_LIMIT:
            raise LimitError(
                f"--all would write {total:,} variants in full detail as JSON (several KB "
                "each); write every variant with -f parquet or -f csv, or drop --all for "
                f"the top {request.top} per task plan"
            )
    else:
        shown = (
            total
            if request.every_variant
            else sum(min(request.top, p.selection.count) for p in plans)
        )
        if shown > SHOWN_LIMIT:
            raise LimitError(
                f"{shown:,} variants shown one by one are too many to read (at most "
                f"{SHOWN_LIMIT:,}); lower --top, or write every variant with -f csv or "
                "-f parquet"
            )
    if output_format == "csv" and folder is not None:
        columns = len(request.layout(plans).header())
        need = total * columns * _CSV_BYTES_PER_FIELD
        free = shutil.disk_usage(folder).free
        if need > free:
            raise LimitError(
                f"the CSV of {total:,} variants needs about {need / 1e9:.1f} GB and "
                f"{folder} has {free / 1e9:.1f} GB free; use -f parquet (about a third "
                "of the size), fix some factors with --where, or write elsewhere"
            )
    return total


@dataclass(frozen=True)
class _CsvChunk:
    layout: CsvLayout

    def __call__(self, plan: PlanEvaluation) -> bytes:
        return csv_bytes(plan, self.layout)


@dataclass(frozen=True)
class _ArrowChunk:
    layout: CsvLayout

    def __call__(self, plan: PlanEvaluation) -> Any:
        return record_batch(plan, self.layout)


@dataclass(frozen=True)
class _JsonChunk:
    explicit: bool
    with_generator: bool

    def __call__(self, plan: PlanEvaluation) -> bytes:
        # The JSON layer (documents, verdict, levers) is loaded only for JSON: a CSV or
        # Parquet sweep starts faster without it.
        from collabassess.engine.materialise import variant_results
        from collabassess.report.jsonout import json_ready
        from collabassess.report.serialize import variant_dict

        items = []
        for result in variant_results(plan, explicit=self.explicit):
            text = json.dumps(
                json_ready(variant_dict(result, with_generator=self.with_generator)),
                indent=2,
                allow_nan=False,
            )
            items.append("    " + text.replace("\n", "\n    "))
        return ",\n".join(items).encode("utf-8")


@dataclass(frozen=True)
class _BytesSink:
    handle: BinaryIO

    def __call__(self, payload: bytes) -> None:
        self.handle.write(payload)


def _json_parts(evaluation: Evaluation, listed: int) -> tuple[str, str]:
    from collabassess.report.documents import evaluation_document
    from collabassess.report.jsonout import json_document

    text = json_document(
        "evaluate",
        evaluation_document(evaluation, with_generator=True, results=[_PLACEHOLDER], listed=listed),
        evaluation.spec.warnings,
    )
    head, tail = text.split(f'    "{_PLACEHOLDER}"')
    return head, tail


def _json_writer(
    handle: BinaryIO, request: SweepRequest, total: int
) -> tuple[ChunkRenderer, Callable[[Any], None]]:
    from collabassess.report.serialize import detail_flags

    head, _ = _json_parts(
        Evaluation(request.spec, [], request.options, rank_by=request.rank_by), total
    )
    handle.write(head.encode("utf-8"))
    with_generator, explicit = detail_flags(total, True, True)
    first = [True]

    def sink(payload: bytes) -> None:
        if not first[0]:
            handle.write(b",\n")
        first[0] = False
        handle.write(payload)

    return _JsonChunk(explicit, with_generator), sink


def stream_sweep(
    handle: BinaryIO,
    output_format: str,
    request: SweepRequest,
    runner: Runner | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> Evaluation:
    """Sweep and write every variant to ``handle`` as CSV, Parquet or JSON, in variant order.

    Returns the sweep's evaluation (each plan's top variants and the summaries).
    """
    runner = runner or LocalRunner()
    plans = request.plans()
    layout = request.layout(plans)
    writer: Any = None
    total = sum(p.selection.count for p in plans)
    renderer: ChunkRenderer
    sink: Callable[[Any], None]
    if output_format == "csv":
        handle.write(layout.header_line().encode("utf-8"))
        renderer, sink = _CsvChunk(layout), _BytesSink(handle)
    elif output_format == "parquet":
        import pyarrow.parquet as pq

        writer = pq.ParquetWriter(handle, parquet_schema(layout))
        renderer, sink = _ArrowChunk(layout), writer.write_batch
    else:
        renderer, sink = _json_writer(handle, request, total)
    try:
        evaluation = sweep_spec(
            request.spec,
            request.task_plans,
            request.variant_filter,
            request.options,
            unnamed_off=request.unnamed_off,
            top=request.top,
            chunk=request.chunk,
            renderer=renderer,
            sink=sink,
            runner=runner,
            progress=progress,
            rank_by=request.rank_by,
        )
    finally:
        if writer is not None:
            writer.close()
    if output_format == "json":
        handle.write(_json_parts(evaluation, total)[1].encode("utf-8"))
    return evaluation
