"""No input reaches an internal error: mutated specs and CSVs give exit 0, 1 or 2.

And a spec that ``validate`` accepts is one that ``evaluate`` evaluates, in
every output format.
"""

from __future__ import annotations

import copy
import io
import json
import math
from pathlib import Path
from typing import Any

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy import stats

from tests.conftest import SPECS, run_cli

SKELETON = {
    "version": 1,
    "task": {"name": "fuzz"},
    "agents": {
        "R": {
            "type": "robot",
            "manipulators": ["arm"],
            "cost_per_second": 0.01,
            "investment": 1000.0,
        }
    },
    "actions": {
        "setup": {"kind": "setup", "time": 1.0},
        "fix": {"kind": "troubleshooting", "time": 5.0},
        "A": {"time": 2.0, "success": 0.9, "detection": True},
        "B": {"time": 1.0},
    },
    "task_plans": {"P": {"agent": "R", "sequence": ["A", "B"], "factors": ["S"]}},
    "strategies": {"S": {"effects": [{"change": "A", "time_delta": 0.5, "success": 0.95}]}},
    "economics": {"profit_per_product": 2.0, "interest_rate": 0.01, "periods": 12},
}

ODD_VALUES = st.one_of(
    st.sampled_from(
        [
            0,
            -1,
            1,
            2,
            0.0,
            -0.0,
            1e-320,
            1e-17,
            1e-9,
            0.5,
            1.0 - 1e-16,
            9.999,
            1e9,
            1e12,
            1e15,
            1e308,
            -1e308,
            100_000,
            100_001,
            10**20,
            True,
            False,
            None,
            "",
            "x",
            "1e-3",
            ".inf",
            "A",
            "S",
            [],
            {},
            ["A"],
            {"x": 1},
        ]
    ),
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-(10**6), max_value=10**6),
    st.text(max_size=8),
)


def _paths(node: Any, prefix: tuple = ()) -> list[tuple]:
    out = [prefix] if prefix else []
    if isinstance(node, dict):
        for k, v in node.items():
            out += _paths(v, (*prefix, k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            out += _paths(v, (*prefix, i))
    return out


def _mutate(doc: dict, path: tuple, value: Any, delete: bool) -> dict:
    doc = copy.deepcopy(doc)
    node = doc
    for part in path[:-1]:
        node = node[part]
    if delete and isinstance(node, dict):
        node.pop(path[-1], None)
    else:
        node[path[-1]] = value
    return doc


def _yaml(doc: dict) -> str:
    text = io.StringIO()
    yaml.safe_dump(doc, text, sort_keys=False, allow_unicode=True)
    return text.getvalue().replace("nan", ".nan").replace(" inf", " .inf")


def _check(result, *codes: int) -> None:
    assert result.returncode in codes, (result.returncode, result.stderr[-1500:])
    assert "internal error" not in result.stderr and "Traceback" not in result.stderr


BASES = {
    "skeleton": SKELETON,
    "rrc-internal": yaml.safe_load((SPECS / "rrc-internal.yaml").read_text()),
    "hrc-direct": yaml.safe_load((SPECS / "hrc-direct.yaml").read_text()),
}


@pytest.mark.slow
@settings(
    max_examples=300,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
@given(data=st.data())
def test_mutated_specs_never_reach_an_internal_error(tmp_path: Path, data) -> None:
    base = BASES[data.draw(st.sampled_from(sorted(BASES)))]
    path = data.draw(st.sampled_from(_paths(base)))
    doc = _mutate(base, path, data.draw(ODD_VALUES), data.draw(st.booleans()))
    spec = tmp_path / "spec.yaml"
    spec.write_text(_yaml(doc))
    checked = run_cli("validate", str(spec))
    _check(checked, 0, 1, 2)
    for fmt in ("text", "json", "csv"):
        result = run_cli("evaluate", str(spec), "-f", fmt)
        # validate ok means evaluate works.
        _check(result, 0) if checked.returncode == 0 else _check(result, 2)


@pytest.mark.parametrize(
    "economics",
    [
        {"profit_per_product": 2.0, "interest_rate": 1.0e-17, "periods": 12},
        {"profit_per_product": 2.0, "interest_rate": 9, "periods": 400},
        {"profit_per_product": 2.0, "interest_rate": 0.005, "periods": 100_000},
        {"profit_per_product": 2.0, "interest_rate": 0.005, "periods": 1000},
    ],
)
def test_economics_at_the_edges_evaluate(tmp_path: Path, economics: dict) -> None:
    spec = tmp_path / "spec.yaml"
    spec.write_text(_yaml({**SKELETON, "economics": economics}))
    for command in (["validate"], ["evaluate", "-f", "json"]):
        _check(run_cli(*command, str(spec)), 0)


@pytest.mark.parametrize(
    ("where", "value", "code"),
    [
        (("agents", "R", "cost_per_second"), 1.0e308, "out-of-range"),
        (("actions", "A", "time"), 1.0e308, "out-of-range"),
        (("strategies", "S", "effects", 0, "time_delta"), 1e300, "out-of-range"),
    ],
)
def test_values_that_would_overflow_are_refused_at_validation(
    tmp_path: Path, where, value, code: str
) -> None:
    spec = tmp_path / "spec.yaml"
    spec.write_text(_yaml(_mutate(SKELETON, where, value, False)))
    result = run_cli("validate", str(spec))
    _check(result, 1)
    assert f"error[{code}]" in result.stdout and ":" in result.stdout.split(" ")[0]


def _runs_csv() -> str:
    import numpy as np

    from collabassess.engine.check import load_spec
    from collabassess.simulate.episodes import rows_to_csv, simulate_episodes

    spec = load_spec(SPECS / "non-collaboration.yaml")
    rows = []
    for k, plan in enumerate(("P1", "P2")):
        rows += simulate_episodes(spec, plan, {}, 6, np.random.default_rng(k), f"e{k}")
    return rows_to_csv(
        rows, {"e0": {"task_plan": "P1", "level": "off"}, "e1": {"task_plan": "P2", "level": "on"}}
    )


RUNS = _runs_csv()
CELL_VALUES = st.one_of(
    st.sampled_from(
        [
            "",
            "x",
            "-1",
            "0",
            "1",
            "2",
            "nan",
            "inf",
            "1e308",
            "1e-320",
            "P9",
            "#1",
            "A1",
            '"',
            ",",
            "on",
            "maybe",
        ]
    ),
    st.text(max_size=6),
)


@pytest.mark.slow
@settings(
    max_examples=200,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
@given(data=st.data())
def test_mutated_csvs_never_reach_an_internal_error(tmp_path: Path, data) -> None:
    lines = RUNS.splitlines()
    kind = data.draw(st.sampled_from(["cell", "drop-line", "truncate", "header"]))
    if kind == "cell":
        row = data.draw(st.integers(0, len(lines) - 1))
        cells = lines[row].split(",")
        cells[data.draw(st.integers(0, len(cells) - 1))] = data.draw(CELL_VALUES)
        lines[row] = ",".join(cells)
    elif kind == "drop-line":
        del lines[data.draw(st.integers(0, len(lines) - 1))]
    elif kind == "truncate":
        lines = lines[: data.draw(st.integers(0, 4))]
    else:
        lines[0] = lines[0].replace(
            data.draw(st.sampled_from(lines[0].split(","))), data.draw(CELL_VALUES), 1
        )
    runs = tmp_path / "runs.csv"
    runs.write_text("\n".join(lines) + "\n")
    _check(
        run_cli(
            "evaluate", str(SPECS / "non-collaboration.yaml"), "--data", str(runs), "-f", "csv"
        ),
        0,
        2,
    )
    for command in (
        [
            "ttest",
            str(runs),
            "--response",
            "time",
            "--group",
            "experiment",
            "--a",
            "e0",
            "--b",
            "e1",
            "--where",
            "action=A1",
        ],
        [
            "ttest",
            str(runs),
            "--response",
            "time",
            "--group",
            "experiment",
            "--a",
            "e0",
            "--b",
            "e1",
            "--where",
            "subplan=SP3",
        ],
        ["anova", str(runs), "--factors", "level", "--response", "time"],
        ["compare", str(runs), "--by", "experiment", "--response", "time"],
    ):
        _check(run_cli(*command), 0, 2)


def test_header_only_csv_with_where(tmp_path: Path) -> None:
    runs = tmp_path / "sp.csv"
    runs.write_text("experiment,replicate,subplan,time\n")
    result = run_cli(
        "ttest",
        str(runs),
        "--response",
        "time",
        "--group",
        "experiment",
        "--a",
        "12",
        "--b",
        "16",
        "--where",
        "subplan=SP3",
    )
    _check(result, 2)
    assert "no row has experiment" in result.stderr


def test_huge_response_is_refused_with_its_row(tmp_path: Path) -> None:
    table = tmp_path / "r.csv"
    table.write_text("A,B,y\n0,0,1\n1,0,2\n0,1,1e308\n1,1,4\n")
    result = run_cli("anova", str(table), "--factors", "A,B", "--response", "y", "--terms", "A,B")
    _check(result, 2)
    assert ":4:3:" in result.stderr and "too large" in result.stderr
    assert not math.isinf(1e308)


def test_tiny_responses_are_refused_with_their_row(tmp_path: Path) -> None:
    """Values below 1e-150 square to 0: the t-test read 1e-300 and 2e-300 as constant.

    The statistics are scale-free, so the same data times 1e300 (accepted)
    is the answer those rows stand for; 1e-150 itself is still read.
    """
    table = tmp_path / "tiny.csv"
    table.write_text("g,y\na,1e-300\na,2e-300\nb,3e-300\nb,5e-300\n")
    args = ["ttest", str(table), "--response", "y", "--group", "g", "--a", "a", "--b", "b"]
    result = run_cli(*args)
    _check(result, 2)
    assert ":2:2:" in result.stderr and "too-small" in result.stderr and "rescale" in result.stderr
    table.write_text("g,y\na,1e-150\na,2e-150\nb,3e-150\nb,5e-150\n")
    scaled = json.loads(run_cli(*args, "-f", "json").stdout)
    assert scaled["t"] == pytest.approx(stats.ttest_ind([1, 2], [3, 5]).statistic, rel=1e-12)
    anova = tmp_path / "tiny-anova.csv"
    anova.write_text("A,B,y\n0,0,1e-170\n1,0,2e-170\n0,1,1e-170\n1,1,4e-170\n")
    result = run_cli("anova", str(anova), "--factors", "A,B", "--response", "y", "--terms", "A,B")
    _check(result, 2)
    assert ":2:3:" in result.stderr and "too-small" in result.stderr


@settings(
    max_examples=15,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
@given(data=st.data())
def test_a_quick_sample_of_mutated_specs(tmp_path: Path, data) -> None:
    """A few of the mutants of the slow test, so that the quick suite has one too."""
    test_mutated_specs_never_reach_an_internal_error.hypothesis.inner_test(tmp_path, data)


@settings(
    max_examples=10,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
@given(data=st.data())
def test_a_quick_sample_of_mutated_csvs(tmp_path: Path, data) -> None:
    test_mutated_csvs_never_reach_an_internal_error.hypothesis.inner_test(tmp_path, data)
