"""Evaluation rows as columns: CSV text (Python or Arrow) and Parquet record batches.

The CSV holds one row per task plan and variant.  Floats are written in
their shortest round-trip form, exactly as Python's ``repr`` writes them, so
a value read back is the value computed.  Two writers give the same bytes:

- the Python one (always there) formats each float with ``repr``;
- the Arrow one (when pyarrow is installed) casts whole columns to text in
  C++.  Arrow's shortest digits are the same as ``repr``'s; only the layout
  differs for integral values ("1" for "1.0", fixed with a vectorised
  suffix) and outside [1e-4, 1e10) (Arrow switches to exponents at other
  magnitudes), where the few values concerned go through ``repr``.

Parquet (pyarrow) keeps the types: booleans for factor levels, float64 with
nulls where the CSV has an empty field (NaN and infinities, e.g. a payback
that never comes), int64 counts and dictionary-encoded text.
"""

from __future__ import annotations

import importlib.util
import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from collabassess.engine.evaluate import Evaluation, PlanEvaluation
from collabassess.engine.options import METHODS
from collabassess.units import SECONDS_PER_HOUR

__all__ = [
    "CSV_CONCURRENT",
    "CSV_ECONOMICS",
    "CSV_MONTE_CARLO",
    "CSV_TAIL",
    "CsvLayout",
    "arrow_available",
    "csv_bytes",
    "csv_rows",
    "layout_of",
    "record_batch",
    "render_csv",
]

CSV_TAIL = ["apr_per_hour", "success", "total_time", "subplans", "pattern"]
CSV_ECONOMICS = [
    "cash_flow_per_second",
    "present_value",
    "net_present_value",
    "discounted_payback_periods",
    "cost_per_part",
]
CSV_MONTE_CARLO = ["mc_apr", "mc_ci_low", "mc_ci_high"]
#: Concurrent semantics: the product chain's size (0: none was built), the method, and the
#: 95 % interval of a Monte Carlo APR (empty for exact answers).
CSV_CONCURRENT = ["state_count", "method", "apr_low", "apr_high"]

#: Arrow writes these magnitudes like repr (apart from integral values).
_ARROW_LIKE_REPR = (1e-4, 1e10)


def arrow_available() -> bool:
    """Whether pyarrow can be imported (without importing it)."""
    return importlib.util.find_spec("pyarrow") is not None


@dataclass(frozen=True)
class CsvLayout:
    """The columns of a sweep's rows: known before any variant is evaluated."""

    factors: tuple[str, ...]
    economics: bool
    concurrent: bool
    simulated: bool

    def header(self) -> list[str]:
        """The column names, in order."""
        names = ["task_plan", *self.factors, "apr", *CSV_TAIL]
        names += CSV_ECONOMICS if self.economics else []
        names += CSV_CONCURRENT if self.concurrent else []
        return names + (CSV_MONTE_CARLO if self.simulated else [])

    def header_line(self) -> str:
        """The header row of the CSV, with its newline."""
        return ",".join(self.header()) + "\n"


def layout_of(
    plan_factors: Iterable[tuple[str, ...]], economics: bool, semantics: str, simulated: bool
) -> CsvLayout:
    """The layout of rows of plans with these factors (first appearance order)."""
    factors: list[str] = []
    for names in plan_factors:
        factors += [f for f in names if f not in factors]
    return CsvLayout(tuple(factors), economics, semantics == "concurrent", simulated)


def _evaluation_layout(evaluation: Evaluation) -> CsvLayout:
    return layout_of(
        (p.factors for p in evaluation.plans),
        evaluation.spec.model.economics is not None,
        evaluation.options.semantics,
        evaluation.options.monte_carlo is not None,
    )


@dataclass(frozen=True)
class _Columns:
    """A plan chunk's columns, typed: levels (None where a factor is not the plan's)."""

    plan_id: str
    rows: int
    levels: list[NDArray[np.bool_] | None]
    floats: list[NDArray[np.float64]]
    float_names: list[str]
    subplans: NDArray[np.int64]
    pattern_codes: NDArray[np.int64]
    patterns: list[str]
    state_count: NDArray[np.int64] | None
    monte_carlo: list[NDArray[np.float64]]
    #: Concurrent semantics: each variant's method (codes into ``methods``) and APR interval.
    method_codes: NDArray[np.int64] | None = None
    methods: tuple[str, ...] = METHODS
    interval: list[NDArray[np.float64]] = field(default_factory=list)


def _columns(plan: PlanEvaluation, layout: CsvLayout) -> _Columns:
    n = len(plan.variants)
    success, total = np.empty(n), np.empty(n)
    count = np.empty(n, dtype=np.int64)
    codes = np.empty(n, dtype=np.int64)
    patterns: list[str] = []
    for g in plan.groups:
        success[g.rows] = np.prod(g.r, axis=1)
        total[g.rows] = g.tau.sum(axis=1) + g.setup_time + g.troubleshooting_time
        count[g.rows] = g.subplan_count
        if g.pattern not in patterns:
            patterns.append(g.pattern)
        codes[g.rows] = patterns.index(g.pattern)
    where = {f: i for i, f in enumerate(plan.factors)}
    levels = [plan.variants[:, where[f]] if f in where else None for f in layout.factors]
    floats = [plan.apr, plan.apr * SECONDS_PER_HOUR, success, total]
    names = ["apr", "apr_per_hour", "success", "total_time"]
    if layout.economics:
        for key in CSV_ECONOMICS:
            floats.append(plan.economics.get(key, np.full(n, np.nan)))
            names.append(key)
    state_count, method_codes, interval = None, None, []
    if layout.concurrent:
        answers = plan.concurrent or []
        state_count = np.array([a.state_count or 0 for a in answers], np.int64)
        method_codes = np.array([METHODS.index(a.method) for a in answers], np.int64)
        bounds = [a.apr_ci or (math.nan, math.nan) for a in answers]
        interval = [np.array([b[0] for b in bounds]), np.array([b[1] for b in bounds])]
    simulated = []
    if layout.simulated and plan.monte_carlo is not None:
        for key in ("apr", "ci_low", "ci_high"):
            simulated.append(np.array([getattr(m, key) for m in plan.monte_carlo], float))
    return _Columns(
        plan.plan_id, n, levels, floats, names, count, codes, patterns, state_count, simulated,
        method_codes, METHODS, interval,
    )  # fmt: skip


def _python_floats(values: NDArray[np.float64]) -> list[str]:
    """Shortest round-trip text of each value; empty for NaN and infinities."""
    text = list(map(repr, values.tolist()))
    if not np.all(np.isfinite(values)):
        for i in np.flatnonzero(~np.isfinite(values)):
            text[i] = ""
    return text


def _python_rows(c: _Columns) -> str:
    n = c.rows
    columns: list[list[str]] = [[c.plan_id] * n]
    for level in c.levels:
        columns.append([""] * n if level is None else np.where(level, "on", "off").tolist())
    floats = [_python_floats(v) for v in c.floats]
    columns += floats[:1] + floats[1:4]
    columns.append(list(map(str, c.subplans.tolist())))
    columns.append(np.array(c.patterns, dtype=object)[c.pattern_codes].tolist())
    columns += floats[4:]
    if c.state_count is not None and c.method_codes is not None:
        columns.append(list(map(str, c.state_count.tolist())))
        columns.append(np.array(c.methods, dtype=object)[c.method_codes].tolist())
        columns += [_python_floats(v) for v in c.interval]
    columns += [_python_floats(v) for v in c.monte_carlo]
    # Ids are restricted to letters, digits, '_' and '-', so no field needs quoting.
    return "".join(",".join(row) + "\n" for row in zip(*columns, strict=True))


# Arrow arrays are made from numpy buffers: pa.array() would import pandas (0.2 s)
# to ask whether its argument is a pandas object.


def _numbers(values: NDArray[Any]) -> Any:
    """An Arrow array sharing a numpy array's memory (float64, int64, int32 or int8)."""
    import pyarrow as pa

    kind = {"f8": pa.float64(), "i8": pa.int64(), "i4": pa.int32(), "i1": pa.int8()}
    values = np.ascontiguousarray(values)
    arrow_type = kind[values.dtype.str[1:]]
    return pa.Array.from_buffers(arrow_type, len(values), [None, pa.py_buffer(values)])


def _validity(valid: NDArray[np.bool_]) -> Any:
    import pyarrow as pa

    return pa.py_buffer(np.packbits(valid, bitorder="little"))


def _booleans(values: NDArray[np.bool_], valid: NDArray[np.bool_] | None = None) -> Any:
    import pyarrow as pa

    bits = _validity(values)
    mask = None if valid is None else _validity(valid)
    return pa.Array.from_buffers(pa.bool_(), len(values), [mask, bits])


def _strings(words: list[str]) -> Any:
    """An Arrow string array of ``words``."""
    import pyarrow as pa

    encoded = [w.encode("utf-8") for w in words]
    offsets = np.zeros(len(encoded) + 1, dtype=np.int32)
    np.cumsum([len(w) for w in encoded], out=offsets[1:])
    data = b"".join(encoded)
    return pa.Array.from_buffers(
        pa.string(), len(encoded), [None, pa.py_buffer(offsets), pa.py_buffer(data)]
    )


def _constant_strings(word: str, count: int) -> Any:
    import pyarrow as pa

    encoded = word.encode("utf-8")
    offsets = np.arange(count + 1, dtype=np.int32) * len(encoded)
    return pa.Array.from_buffers(
        pa.string(), count, [None, pa.py_buffer(offsets), pa.py_buffer(encoded * count)]
    )


def _kernels() -> Any:
    """Arrow's compute registry: ``call_function`` and the option classes.

    Importing ``pyarrow.compute`` writes a documented Python wrapper for each
    of its several hundred functions (0.12 s CPU, a tenth of a whole 2^16
    sweep); the registry those wrappers call is the small ``pyarrow._compute``
    extension, which is taken directly when it is there.
    """
    try:
        import pyarrow._compute as kernels
    except ImportError:  # a pyarrow that moved it: the public module holds the same names
        import pyarrow.compute as kernels
    return kernels


def _compute(name: str, *arguments: Any, options: Any = None) -> Any:
    """Arrow's compute function ``name`` on ``arguments``, called through its registry."""
    return _kernels().call_function(name, list(arguments), options)


def _to_text(values: NDArray[np.float64]) -> Any:
    """Arrow's own text of a float64 column (shortest round-trip digits)."""
    import pyarrow as pa

    cast = _kernels().CastOptions.safe(pa.string())
    return _compute("cast", _numbers(values), options=cast)


def _arrow_floats(values: NDArray[np.float64]) -> Any:
    """The text of a float column as Arrow strings, byte for byte ``repr`` (null: empty)."""
    import pyarrow as pa

    n = len(values)
    text = _to_text(values)
    finite = np.isfinite(values)
    magnitude = np.abs(values)
    integral = finite & (values == np.floor(values)) & (magnitude < _ARROW_LIKE_REPR[1])
    if integral.any():
        suffixed = _compute(
            "binary_join_element_wise", text, _constant_strings(".0", n), _constant_strings("", n)
        )
        text = _compute("if_else", _booleans(integral), suffixed, text)
    low, high = _ARROW_LIKE_REPR
    elsewhere = finite & (values != 0) & ((magnitude < low) | (magnitude >= high))
    if elsewhere.any():
        patched = _strings([repr(v) for v in values[elsewhere].tolist()])
        text = _compute("replace_with_mask", text, _booleans(elsewhere), patched)
    if not finite.all():
        text = _compute("if_else", _booleans(~finite), pa.nulls(n, pa.string()), text)
    return text


def _dictionary(codes: NDArray[np.int64], words: list[str]) -> Any:
    import pyarrow as pa

    return pa.DictionaryArray.from_arrays(_numbers(codes.astype(np.int32)), _strings(words))


def _arrow_text_columns(c: _Columns) -> list[Any]:
    import pyarrow as pa

    n = c.rows
    columns = [_dictionary(np.zeros(n, np.int64), [c.plan_id])]
    for level in c.levels:
        if level is None:
            columns.append(pa.nulls(n, pa.string()))
        else:
            off = (~level).astype(np.int64)
            columns.append(_dictionary(off, ["on", "off"]))
    floats = [_arrow_floats(v) for v in c.floats]
    columns += floats[:4]
    columns.append(_numbers(c.subplans))
    columns.append(_dictionary(c.pattern_codes, c.patterns))
    columns += floats[4:]
    if c.state_count is not None and c.method_codes is not None:
        columns.append(_numbers(c.state_count))
        columns.append(_dictionary(c.method_codes, list(c.methods)))
        columns += [_arrow_floats(v) for v in c.interval]
    columns += [_arrow_floats(v) for v in c.monte_carlo]
    return columns


def _arrow_rows(c: _Columns) -> bytes:
    import io

    import pyarrow as pa
    import pyarrow.csv as pcsv

    columns = _arrow_text_columns(c)
    batch = pa.RecordBatch.from_arrays(columns, names=[f"c{i}" for i in range(len(columns))])
    out = io.BytesIO()
    pcsv.write_csv(batch, out, pcsv.WriteOptions(include_header=False, quoting_style="none"))
    return out.getvalue()


def csv_bytes(plan: PlanEvaluation, layout: CsvLayout, *, arrow: bool | None = None) -> bytes:
    """The CSV rows (no header) of an evaluated plan or chunk, UTF-8.

    ``arrow`` picks the writer (default: Arrow when pyarrow is installed);
    both give the same bytes.
    """
    columns = _columns(plan, layout)
    use_arrow = arrow_available() if arrow is None else arrow
    if use_arrow and columns.rows:
        return _arrow_rows(columns)
    return _python_rows(columns).encode("utf-8")


def csv_rows(plan: PlanEvaluation, layout: CsvLayout, *, arrow: bool | None = None) -> str:
    """:func:`csv_bytes` as text."""
    return csv_bytes(plan, layout, arrow=arrow).decode("utf-8")


def render_csv(evaluation: Evaluation, *, arrow: bool | None = None) -> str:
    """One row per task plan and variant: task_plan, factor columns (on/off), apr, the rest."""
    layout = _evaluation_layout(evaluation)
    return layout.header_line() + "".join(
        csv_rows(plan, layout, arrow=arrow) for plan in evaluation.plans
    )


def _arrow_typed_floats(values: NDArray[np.float64]) -> Any:
    import pyarrow as pa

    finite = np.isfinite(values)
    if finite.all():
        return _numbers(values)
    buffers = [_validity(finite), pa.py_buffer(np.ascontiguousarray(values))]
    return pa.Array.from_buffers(pa.float64(), len(values), buffers)


def record_batch(plan: PlanEvaluation, layout: CsvLayout) -> Any:
    """The rows of an evaluated plan or chunk as a typed Arrow record batch (for Parquet)."""
    import pyarrow as pa

    c = _columns(plan, layout)
    n = c.rows
    arrays = [_dictionary(np.zeros(n, np.int64), [c.plan_id])]
    arrays += [pa.nulls(n, pa.bool_()) if lv is None else _booleans(lv) for lv in c.levels]
    floats = [_arrow_typed_floats(v) for v in c.floats]
    arrays += [*floats[:4], _numbers(c.subplans), _dictionary(c.pattern_codes, c.patterns)]
    arrays += floats[4:]
    if c.state_count is not None and c.method_codes is not None:
        arrays.append(_numbers(c.state_count))
        arrays.append(_dictionary(c.method_codes, list(c.methods)))
        arrays += [_arrow_typed_floats(v) for v in c.interval]
    arrays += [_arrow_typed_floats(v) for v in c.monte_carlo]
    return pa.RecordBatch.from_arrays(arrays, schema=parquet_schema(layout))


def parquet_schema(layout: CsvLayout) -> Any:
    """The Arrow schema of :func:`record_batch` for ``layout``."""
    import pyarrow as pa

    text = pa.dictionary(pa.int32(), pa.string())
    fields = [pa.field("task_plan", text, nullable=False)]
    fields += [pa.field(f, pa.bool_()) for f in layout.factors]
    fields += [pa.field(name, pa.float64()) for name in ("apr", *CSV_TAIL[:3])]
    fields += [pa.field("subplans", pa.int64()), pa.field("pattern", text)]
    fields += [pa.field(k, pa.float64()) for k in (CSV_ECONOMICS if layout.economics else [])]
    if layout.concurrent:
        fields += [pa.field("state_count", pa.int64()), pa.field("method", text)]
        fields += [pa.field(k, pa.float64()) for k in CSV_CONCURRENT[2:]]
    fields += [pa.field(k, pa.float64()) for k in (CSV_MONTE_CARLO if layout.simulated else [])]
    return pa.schema(fields)
