"""Streaming sweeps: chunked = one pass, streamed outputs = in-memory ones, summaries exact."""

from __future__ import annotations

import io
import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from collabassess.engine.check import load_spec
from collabassess.engine.evaluate import evaluate_spec
from collabassess.engine.sweep import ChunkTask, plan_summaries, sweep_spec
from collabassess.exception import LimitError
from collabassess.plan.variants import select_variants, variant_matrix
from collabassess.report.evaluation import render_json
from collabassess.report.streamed import SweepRequest, check_output_limits, stream_sweep
from collabassess.report.tabular import csv_rows, layout_of, render_csv
from collabassess.streaming import HISTOGRAM_RELATIVE_WIDTH, BestRows, QuantileSketch
from tests.conftest import run_cli

SPECS = Path(__file__).resolve().parent.parent / "specs"


@pytest.fixture(scope="module")
def pih():  # structural strategies (SA inserts an action) and economics
    return load_spec(SPECS / "pih.yaml")


def test_selection_rows_match_the_filtered_variant_matrix() -> None:
    factors = ("A", "B", "C", "D", "E")
    full = variant_matrix(5)
    for levels in ({}, {"B": False}, {"A": True, "E": False}, dict.fromkeys(factors, True)):
        selection = select_variants(factors, levels)
        keep = np.ones(len(full), dtype=bool)
        for name, level in levels.items():
            keep &= full[:, factors.index(name)] == level
        rows = selection.rows(0, selection.count)
        assert selection.count == keep.sum()
        np.testing.assert_array_equal(rows, np.flatnonzero(keep))
        np.testing.assert_array_equal(selection.matrix(rows), full[keep])
        # Any split into chunks gives the same rows in the same order.
        pieces = [selection.rows(s, s + 3) for s in range(0, selection.count, 3)]
        np.testing.assert_array_equal(np.concatenate(pieces), rows)


@pytest.mark.parametrize("chunk", [1, 3, 7, 64])
def test_a_chunked_sweep_equals_the_one_pass_evaluation(pih, chunk: int) -> None:
    full = evaluate_spec(pih)
    swept = sweep_spec(pih, chunk=chunk, top=3)
    for whole, top in zip(full.plans, swept.plans, strict=True):
        order = np.lexsort((np.arange(len(whole.apr)), -whole.apr))[:3]
        np.testing.assert_array_equal(top.rows, np.sort(whole.rows[order]))
        np.testing.assert_array_equal(top.apr, whole.apr[np.sort(order)])  # bit for bit
        for key, values in whole.economics.items():
            np.testing.assert_array_equal(top.economics[key], values[np.sort(order)])
        summary = swept.summaries[whole.plan_id]
        assert summary.variants == len(whole.apr) and summary.shown == 3
        assert summary.best.apr == whole.apr.max() and summary.worst.apr == whole.apr.min()
        assert summary.worst.variant == whole.variant_dict(int(np.argmin(whole.apr)))
        np.testing.assert_array_equal(summary.quartiles, np.quantile(whole.apr, [0.25, 0.5, 0.75]))
        assert summary.quartiles_exact


def test_streamed_csv_equals_the_in_memory_csv_by_both_writers(pih) -> None:
    expected = render_csv(evaluate_spec(pih), arrow=False)
    assert render_csv(evaluate_spec(pih), arrow=True) == expected
    out = io.BytesIO()
    stream_sweep(out, "csv", SweepRequest(pih))
    assert out.getvalue().decode() == expected


def test_streamed_every_variant_json_equals_the_in_memory_document(pih) -> None:
    full = evaluate_spec(pih)
    full.top, full.summaries = 20, plan_summaries(full)
    expected = render_json(full)  # the in-memory renderer: the same envelope and keys
    out = io.BytesIO()
    stream_sweep(out, "json", SweepRequest(pih, every_variant=True))
    assert out.getvalue().decode() == expected
    document = json.loads(expected)
    assert len(document["results"]) == 24 and len(document["ranking"]) == 20
    assert document["summary"]["RD-T1"]["variants"] == 8


def test_parquet_holds_the_csv_values_typed(pih, tmp_path: Path) -> None:
    pq = pytest.importorskip("pyarrow.parquet")
    import csv

    out = io.BytesIO()
    stream_sweep(out, "parquet", SweepRequest(pih))
    table = pq.read_table(io.BytesIO(out.getvalue()))
    rows = list(csv.DictReader(io.StringIO(render_csv(evaluate_spec(pih)))))
    assert table.num_rows == len(rows) == 24
    data = table.to_pylist()
    for typed, text in zip(data, rows, strict=True):
        assert typed["task_plan"] == text["task_plan"]
        for factor in ("SA", "SB", "SC"):
            assert typed[factor] == {"on": True, "off": False, "": None}[text[factor]]
        for key in ("apr", "success", "present_value", "discounted_payback_periods"):
            assert typed[key] == (float(text[key]) if text[key] else None)
        assert typed["subplans"] == int(text["subplans"])
    assert str(table.schema.field("SA").type) == "bool"


finite = st.floats(allow_nan=False, allow_infinity=False)
special = st.sampled_from([0.0, -0.0, 1.0, 1e-4, 9.999999999999999e-05, 1e10, 1e16, 5e-324])


@settings(max_examples=300, deadline=None)
@given(
    st.lists(
        st.one_of(finite, special, st.just(float("nan")), st.just(float("inf"))),
        min_size=1,
        max_size=40,
    )
)
def test_arrow_float_text_is_byte_for_byte_python_repr(values: list[float]) -> None:
    pytest.importorskip("pyarrow")
    from collabassess.report.tabular import _arrow_floats, _python_floats

    array = np.array(values, dtype=float)
    arrow = [v if v is not None else "" for v in _arrow_floats(array).to_pylist()]
    assert arrow == _python_floats(array)


@settings(max_examples=200, deadline=None)
@given(
    st.lists(st.floats(0, 1e6, allow_nan=False), min_size=1, max_size=200),
    st.integers(1, 12),
    st.integers(1, 50),
)
def test_best_rows_and_exact_quartiles_against_a_full_sort(
    values: list[float], size: int, chunk: int
) -> None:
    array = np.array(values)
    ids = np.arange(len(array), dtype=np.int64)
    best = BestRows(size)
    sketch = QuantileSketch(len(array))
    for start in range(0, len(array), chunk):
        best.add(array[start : start + chunk], ids[start : start + chunk])
        sketch.add(array[start : start + chunk])
    order = sorted(range(len(array)), key=lambda i: (-array[i], i))[:size]
    assert best.ids.tolist() == order
    assert sketch.quartiles() == tuple(np.quantile(array, [0.25, 0.5, 0.75]).tolist())


def test_binned_quartiles_are_within_their_stated_error_and_merge_in_any_order() -> None:
    rng = np.random.default_rng(3)
    values = rng.lognormal(-3.5, 0.4, 200_000)
    parts = np.array_split(values, 7)
    one, other = QuantileSketch(len(values), exact_limit=10), QuantileSketch(len(values), 10)
    for part in parts:
        one.add(part)
    for part in parts[::-1]:
        piece = QuantileSketch(len(part), exact_limit=10)
        piece.add(part)
        other.merge(piece)
    assert not one.exact and one.quartiles() == other.quartiles()
    ordered = np.sort(values)
    for q, estimate in zip((0.25, 0.5, 0.75), one.quartiles(), strict=True):
        nearest_rank = ordered[int(np.ceil(q * len(values))) - 1]
        assert abs(estimate - nearest_rank) <= HISTOGRAM_RELATIVE_WIDTH * nearest_rank


def test_limits_are_refused_before_any_work(pih, monkeypatch: pytest.MonkeyPatch) -> None:
    from collabassess.engine import sweep as sweep_module
    from collabassess.engine.concurrent import EvaluationOptions
    from collabassess.report import streamed

    monkeypatch.setattr(sweep_module, "PER_VARIANT_CHAIN_LIMIT", 10)
    concurrent = SweepRequest(pih, options=EvaluationOptions(semantics="concurrent"))
    with pytest.raises(LimitError, match=r"24 variants.*where=.*scheduler="):
        check_output_limits(concurrent, "text", None, distributed=False)
    assert check_output_limits(concurrent, "text", None, distributed=True) == 24
    monkeypatch.setattr(streamed, "EVERY_VARIANT_JSON_LIMIT", 20)
    with pytest.raises(LimitError, match=r"-f parquet or -f csv"):
        check_output_limits(SweepRequest(pih, every_variant=True), "json", None, distributed=False)
    monkeypatch.setattr(streamed, "SHOWN_LIMIT", 5)
    with pytest.raises(LimitError, match=r"lower --top"):
        check_output_limits(SweepRequest(pih, top=2), "text", None, distributed=False)


def test_chunk_tasks_evaluate_the_rows_they_name(pih) -> None:
    from collabassess.engine.sweep import ChunkWork, plan_sweep

    plans = plan_sweep(pih)
    work = ChunkWork(pih, plans, evaluate_spec(pih).options, 2)
    outcome = work(ChunkTask(1, 2, 5))
    full = evaluate_spec(pih, ["RD-T2"]).plans[0]
    np.testing.assert_array_equal(outcome.tally.quantiles._values[:3], full.apr[2:5])
    assert outcome.plan_index == 1


def test_cli_top_all_and_their_refusals(tmp_path: Path) -> None:
    spec = str(SPECS / "pih.yaml")
    shown = json.loads(run_cli("evaluate", spec, "-f", "json", "--top", "2").stdout)
    assert [s["shown"] for s in shown["summary"].values()] == [2, 2, 2, 2]
    assert len(shown["results"]) == 8 and len(shown["ranking"]) == 2
    every = json.loads(run_cli("evaluate", spec, "-f", "json", "--all").stdout)
    assert len(every["results"]) == 24
    for args, message in (
        (["-f", "csv", "--top", "3"], "--top has no effect here: -f csv holds every variant"),
        (["-f", "parquet"], "-f parquet writes a binary file: give -o FILE"),
        (["--top", "0"], "--top must be at least 1"),
        (["--all", "--top", "3"], "--all shows every variant"),
    ):
        result = run_cli("evaluate", spec, *args)
        assert result.returncode == 2 and message in result.stderr, (args, result.stderr)
    target = tmp_path / "sweep.csv"
    done = run_cli("evaluate", spec, "-f", "csv", "-o", str(target))
    assert done.returncode == 0 and target.read_text() == render_csv(evaluate_spec(load_spec(spec)))
    again = run_cli("evaluate", spec, "-f", "csv", "-o", str(target))
    assert again.returncode == 2 and "exists" in again.stderr


def test_an_unreachable_scheduler_is_an_error_within_seconds() -> None:
    pytest.importorskip("distributed")
    import socket
    import time

    with socket.socket() as probe:  # a port nobody listens on
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    start = time.monotonic()
    result = run_cli("evaluate", str(SPECS / "pih.yaml"), "--scheduler", f"tcp://127.0.0.1:{port}")
    assert result.returncode == 2
    assert "cannot reach a Dask scheduler" in result.stderr and "dask scheduler" in result.stderr
    assert time.monotonic() - start < 30


def test_csv_rows_of_an_empty_chunk_are_empty(pih) -> None:
    plan = evaluate_spec(pih).plans[0]
    layout = layout_of([plan.factors], True, "thesis", False)
    assert csv_rows(plan, layout).count("\n") == 8


def test_a_study_refuses_a_sweep_it_would_hold_in_memory(tmp_path: Path) -> None:
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benchmarks"))
    from _common import write_chain_spec

    spec = write_chain_spec(tmp_path / "big.yaml", 20, 5, factors=14)  # 16,384 variants
    result = run_cli("report", str(spec), "-o", str(tmp_path / "report"))
    assert result.returncode == 2
    assert "16,384" in result.stderr and "evaluate" in result.stderr
    assert not (tmp_path / "report").exists()  # refused before anything was written
    top = json.loads(run_cli("evaluate", str(spec), "-f", "json", "--top", "3").stdout)
    assert top["summary"]["P"]["variants"] == 16_384 and len(top["results"]) == 3
