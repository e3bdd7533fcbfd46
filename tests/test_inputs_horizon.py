"""Parts per shift over the input draws (``evaluate --input-draws N --horizon T``)."""

from __future__ import annotations

import csv
import io
import json

import numpy as np
import pytest

from collabassess.api import from_dict
from collabassess.engine.evaluate import evaluate_spec
from collabassess.engine.inputs import draw_inputs, input_uncertainty, model_with, ranged_inputs
from collabassess.engine.uncertainty import percentile_interval
from collabassess.markov.chain import ChainParameters
from collabassess.markov.transient import (
    count_distribution,
    expected_products,
    expected_products_batch,
    parts_in_horizon,
)
from collabassess.taskspec.spec import Spec
from tests.conftest import SPECS, run_cli
from tests.test_inputs import _spec_data


@pytest.mark.parametrize("start", ["cold", "steady"])
def test_block_exponential_equals_the_mean_of_the_count_law(start: str) -> None:
    rng = np.random.default_rng(19)
    for m in (1, 2, 4):
        for seconds in (5.0, 300.0, 5000.0):
            p = ChainParameters.of(
                rng.uniform(0.3, 6.0, m), rng.uniform(0.5, 1.0, m), *rng.uniform(0.2, 9.0, 2)
            )
            law = count_distribution(p, seconds, "cold" if start == "cold" else "steady")
            mean = float(np.arange(len(law.probabilities)) @ law.probabilities)
            assert expected_products(p, seconds, start) == pytest.approx(mean, rel=1e-9)


def test_a_stack_gives_each_chain_its_own_value() -> None:
    rng = np.random.default_rng(3)
    tau, r = rng.uniform(0.5, 4.0, (6, 3)), rng.uniform(0.7, 1.0, (6, 3))
    t0, t_r = rng.uniform(0.5, 2.0, 6), rng.uniform(2.0, 9.0, 6)
    stacked = expected_products_batch(tau, r, t0, t_r, 900.0)
    one_by_one = [
        expected_products(ChainParameters.of(tau[i], r[i], t0[i], t_r[i]), 900.0) for i in range(6)
    ]
    assert stacked == pytest.approx(one_by_one, rel=1e-13)


def _ranged() -> dict[str, object]:
    data = _spec_data(
        success={"value": 0.9, "low": 0.8, "high": 0.95},
        time={"value": 3.0, "low": 2.5, "high": 4.0},
    )
    return data


@pytest.mark.parametrize("start", ["cold", "steady"])
def test_parts_interval_equals_a_direct_per_draw_computation(start: str) -> None:
    spec, draws, seconds = from_dict(_ranged()), 25, 600.0
    u = input_uncertainty(
        spec,
        draws,
        rng=np.random.default_rng(7),
        horizon=seconds,
        start="cold" if start == "cold" else "steady",
    )
    inputs = ranged_inputs(spec.model)
    values = draw_inputs(inputs, draws, np.random.default_rng(7))
    direct: dict[str, list[float]] = {}
    for row in values:
        drawn = Spec(model_with(spec.model, inputs, row), spec.source, spec.warnings)
        for plan in evaluate_spec(drawn).plans:
            group, k = plan.group_of(0)
            p = ChainParameters.of(
                group.tau[k], group.r[k], float(group.setup_time[k]),
                float(group.troubleshooting_time[k]),
            )  # fmt: skip
            h = parts_in_horizon(
                p, seconds, "cold" if start == "cold" else "steady", method="exact"
            )
            direct.setdefault(plan.plan_id, []).append(h.expected)
    assert u.horizon == seconds and u.start == start
    for v in u.variants:
        expected = np.array(direct[v.plan_id])
        assert v.parts_median == pytest.approx(float(np.median(expected)), rel=1e-9)
        assert v.parts_interval == pytest.approx(percentile_interval(expected, u.level), rel=1e-9)
        if start == "steady":  # E[N(T)] = T APR, draw by draw
            assert v.parts_median == pytest.approx(seconds * v.apr_median, rel=1e-12)
    nominal = {p.plan_id: p for p in u.evaluation.plans}
    for v in u.variants:
        assert v.parts_nominal is not None
        if start == "steady":
            assert v.parts_nominal == pytest.approx(
                seconds * float(nominal[v.plan_id].apr[0]), rel=1e-12
            )


def test_without_a_horizon_the_parts_are_none() -> None:
    u = input_uncertainty(from_dict(_ranged()), 5, rng=np.random.default_rng(0))
    assert u.horizon is None
    assert all(v.parts_median is None and v.parts_interval is None for v in u.variants)


def test_cli_text_json_and_csv() -> None:
    spec = str(SPECS / "kitting-ranges.yaml")
    args = ["evaluate", spec, "-q", "--input-draws", "40", "--horizon", "8h"]
    text = run_cli(*args)
    assert text.returncode == 0, text.stderr
    assert "parts = E[N(T)] in 8 h from a cold start" in text.stdout
    as_json = run_cli(*args, "--from", "steady", "-f", "json")
    assert as_json.returncode == 0, as_json.stderr
    doc = json.loads(as_json.stdout)["input_uncertainty"]
    assert doc["horizon"] == {"seconds": 28800.0, "from": "steady"}
    for v in doc["variants"]:
        assert v["parts_low"] <= v["parts_median"] <= v["parts_high"]
        assert v["parts_median"] == pytest.approx(28800 * v["apr_median"], rel=1e-12)
    as_csv = run_cli(*args, "-f", "csv")
    rows = list(csv.DictReader(io.StringIO(as_csv.stdout)))
    assert len(rows) == 2 and all(float(r["input_parts_low"]) > 0 for r in rows)
    refused = run_cli(*args, "--target", "1900")
    assert refused.returncode == 2 and "--target" in refused.stderr
