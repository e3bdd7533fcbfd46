"""Behaviours that mutants once changed unnoticed, pinned on public functions and the CLI.

Each test here was written against a survivor of the mutation run that had
been argued equivalent but is not: it changes a result some valid input
reaches.  The oracles are hand computations (exact in binary fractions), the
float64 result of the same values (for float32 input), and the definition of
the IRR (there is none when the cash flow is zero).
"""

from __future__ import annotations

import copy
import json
import math
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from collabassess.analysis import ttest
from collabassess.analysis.whatif import whatif
from collabassess.economics import cashflow
from collabassess.economics.cashflow import EconomicInputs
from collabassess.kinematics import fcam, se3
from collabassess.markov import chain
from collabassess.plan.reduce import Segment
from tests.conftest import run_cli

# --- float32 in, float64 out ---------------------------------------------------------

RNG = np.random.default_rng(22)
TAU32 = RNG.uniform(0.5, 3.0, size=(3, 4)).astype(np.float32)
R32 = RNG.uniform(0.6, 0.99, size=(3, 4)).astype(np.float32)
INPUTS = EconomicInputs(3.25, 0.004, 12000.0, 0.005, 40, 28800.0)


def _rotation32(seed: int) -> np.ndarray:
    phi = np.random.default_rng(seed).normal(size=3) * 0.7
    return se3.exp_so3(phi).astype(np.float32)


ROT32 = _rotation32(1)
POS32 = np.array([0.3, -0.2, 1.1], dtype=np.float32)


def _wide(value: Any) -> Any:
    """The same values as float64 (float32 -> float64 is exact)."""
    if isinstance(value, np.ndarray) and value.dtype == np.float32:
        return value.astype(np.float64)
    if isinstance(value, dict):
        return {k: _wide(v) for k, v in value.items()}
    if isinstance(value, np.floating):
        return np.float64(value)
    return value


def _leaves(result: Any) -> Iterator[Any]:
    if isinstance(result, tuple | list):
        for part in result:
            yield from _leaves(part)
    elif isinstance(result, dict):
        for key in result:
            yield from _leaves(result[key])
    elif hasattr(result, "__dataclass_fields__"):
        for name in result.__dataclass_fields__:
            yield from _leaves(getattr(result, name))
    else:
        yield result


def _retarget(rotation: np.ndarray, position: np.ndarray) -> tuple[Any, Any]:
    robot = fcam.Retargeter(np.eye(3), np.zeros(3), fcam.FINE_MOTION, mirrored=True)
    robot.anchor(ROT32, POS32)
    return robot.update(rotation, position)


def _params32() -> chain.ChainParameters:
    return chain.ChainParameters.of(TAU32[0], R32[0], np.float32(0.7), np.float32(2.3))


CHAIN = Segment(("A", "B", "C", "D"), ((), (0,), (1,), (2,)), (3,), True)
#: A fork: A before B and C, both before D.
FORK = Segment(("A", "B", "C", "D"), ((), (0,), (0,), (1, 2)), (3,), False)


def _lenth(effects: np.ndarray) -> Any:
    from collabassess.analysis.anova import lenth_summary

    return lenth_summary({f"E{i}": e for i, e in enumerate(effects)}, 0.05)


CASES: dict[str, tuple[Callable[..., Any], tuple[Any, ...]]] = {
    "segment_time_chain": (CHAIN.time, (TAU32,)),
    "segment_time_fork": (FORK.time, (TAU32,)),
    "lenth_summary": (_lenth, (np.array([1.1, -2.3, 4.7, 0.3, -11.9, 0.8], dtype=np.float32),)),
    "apr_closed_form": (chain.apr_closed_form, (TAU32, R32, np.float32(0.7), np.float32(2.3))),
    "attempt_time": (chain.attempt_time, (TAU32, R32, np.float32(0.7), np.float32(2.3))),
    "stationary_closed_form_batch": (
        chain.stationary_closed_form_batch,
        (TAU32, R32, np.float32(0.7), np.float32(2.3)),
    ),
    "stationary_explicit": (
        chain.stationary_explicit,
        (chain.generator(_params32()).astype(np.float32),),
    ),
    "cash_flow_per_second": (
        cashflow.cash_flow_per_second,
        (R32[:, 0] / 7, R32, TAU32 / 100, R32[:, 1] / 50, INPUTS),
    ),
    "failure_flow_cost": (
        cashflow.failure_flow_cost,
        (np.full((3, 6), 1 / 6, dtype=np.float32), TAU32, R32, TAU32 / 10),
    ),
    "present_value": (cashflow.present_value, (np.float32(0.0015411), INPUTS)),
    "discounted_payback": (cashflow.discounted_payback, (R32[:, 0] / 100, INPUTS)),
    "irr": (cashflow.irr, (np.float32(0.0015411), INPUTS)),
    "whatif": (whatif, (TAU32[0], R32[0], np.float32(0.7), np.float32(2.3), 1, 0.995)),
    "two_sample": (ttest.two_sample, (TAU32[0], TAU32[1])),
    "welch": (lambda a, b: ttest.two_sample(a, b, welch=True), (TAU32[0], TAU32[2])),
    "paired": (ttest.paired, (TAU32[0], TAU32[1])),
    "hat": (se3.hat, (POS32,)),
    "exp_so3": (se3.exp_so3, (POS32,)),
    "log_so3": (se3.log_so3, (ROT32,)),
    "exp_se3": (se3.exp_se3, (np.concatenate([POS32, POS32[::-1]]),)),
    "log_se3": (se3.log_se3, (se3.exp_se3(np.arange(6) / 7).astype(np.float32),)),
    "twist_to_scipy": (se3.twist_to_scipy, (np.arange(6, dtype=np.float32) / 3,)),
    "twist_from_scipy": (se3.twist_from_scipy, (np.arange(6, dtype=np.float32) / 3,)),
    "y_up_to_z_up": (fcam.y_up_to_z_up, (ROT32, POS32)),
    "heading": (fcam.heading, (ROT32,)),
    "calibration": (fcam.Calibration.from_pose(_rotation32(2)).apply, (ROT32, POS32)),
    "mirror": (fcam.mirror, (ROT32, POS32)),
    "retarget": (_retarget, (_rotation32(3), POS32 * 2)),
    "capture_hand": (
        fcam.capture_hand,
        (POS32, ROT32, _rotation32(4), _rotation32(5), np.float32(0.3), np.float32(0.25), 0.1),
    ),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_float32_input_gives_the_float64_result_of_the_same_values(name: str) -> None:
    """Converted at the boundary: float32 input computes exactly as its float64 copy."""
    function, args = CASES[name]
    narrow = list(_leaves(function(*args)))
    wide = list(_leaves(function(*(_wide(a) for a in args))))
    assert len(narrow) == len(wide)
    numbers = 0
    for got, want in zip(narrow, wide, strict=True):
        if isinstance(want, np.ndarray | float | np.floating):
            numbers += 1
            assert np.asarray(got).dtype == np.float64, name
            np.testing.assert_array_equal(got, want)
        else:
            assert got == want
    assert numbers > 0


# --- the IRR when there is nothing to return ---------------------------------------


@pytest.mark.parametrize("investment", [0.0, 100.0])
@pytest.mark.parametrize("flow", [0.0, -1e-9])
def test_no_irr_without_a_positive_cash_flow(investment: float, flow: float) -> None:
    """NPV(r) = P A(r) - I has no root to report when P <= 0 (for I = 0 it is 0 everywhere)."""
    inputs = EconomicInputs(0.0, 0.0, investment, 0.01, 40, 28800.0)
    assert math.isnan(cashflow.irr(flow, inputs))


@pytest.mark.parametrize("periods", [1, 40])
def test_no_irr_when_the_first_flow_repays_the_investment(periods: int) -> None:
    """P >= I: the IRR would be infinite, so there is none (P = I included)."""
    inputs = EconomicInputs(0.0, 0.0, 28800.0, 0.01, periods, 28800.0)
    assert math.isnan(cashflow.irr(1.0, inputs))
    assert math.isnan(cashflow.irr(2.0, inputs))


FREE: dict[str, Any] = {
    "version": 1,
    "task": {"name": "nothing-to-earn"},
    "agents": {"R": {"type": "robot", "manipulators": ["arm"]}},
    "actions": {
        "setup": {"kind": "setup", "time": 2},
        "recover": {"kind": "troubleshooting", "time": 8},
        "A": {"time": 6},
        "B": {"time": 2, "success": 0.75, "detection": True},
        "C": {"time": 1},
    },
    "task_plans": {"P": {"agent": "R", "sequence": ["A", "B", "C"], "factors": ["S"]}},
    "strategies": {"S": {"name": "Nothing", "effects": [{"change": "B", "time_scale": 0.5}]}},
    "economics": {
        "profit_per_product": 0,
        "interest_rate": 0.01,
        "periods": 40,
        "seconds_per_period": 28800,
    },
}


def _irr_values(document: Any) -> Iterator[Any]:
    if isinstance(document, dict):
        for key, value in document.items():
            if key == "internal_rate_of_return":
                yield value
            else:
                yield from _irr_values(value)
    elif isinstance(document, list):
        for value in document:
            yield from _irr_values(value)


@pytest.mark.parametrize(("semantics", "investment"), [("thesis", 0), ("concurrent", 5000)])
def test_zero_profit_and_zero_costs_print_no_irr(
    tmp_path: Path, semantics: str, investment: int
) -> None:
    """Nothing earned, nothing spent, 40 periods: every IRR is null and the run succeeds.

    With an investment, NPV(-1 + 1e-12) = 0 * A - I is NaN (A overflows at 40
    periods), so the refusal of P <= 0 must come before any bracket is tried.
    """
    spec = tmp_path / "free.yaml"
    data = copy.deepcopy(FREE)
    data["defaults"] = {"cv": 0.5}
    data["agents"]["R"]["investment"] = investment
    spec.write_text(yaml.safe_dump(data))
    done = run_cli("evaluate", str(spec), "-f", "json", "--semantics", semantics)
    assert done.returncode == 0, done.stderr
    values = list(_irr_values(json.loads(done.stdout)))
    assert values and all(v is None for v in values)


# --- the what-if of a sub-plan made certain ------------------------------------------

BINARY = """\
version: 1
task: {name: binary-fractions}
agents:
  R: {type: robot, manipulators: [arm]}
actions:
  setup: {kind: setup, time: 0.5}
  recover: {kind: troubleshooting, time: 0.25}
  A: {time: 1.0}
  B: {time: 0.5, success: 0.5, detection: true}
  C: {time: 0.25}
task_plans:
  P: {agent: R, sequence: [A, B, C]}
defaults: {cv: 0.5}
"""


@pytest.mark.parametrize("semantics", ["thesis", "concurrent"])
def test_whatif_success_one_on_binary_fraction_times(tmp_path: Path, semantics: str) -> None:
    """SP1 = A,B (1.5 s, r 0.5), SP2 = C (0.25 s); t0 0.5, tR 0.25.

    E = 1.5 + 0.5 * 0.25 + 0.5 * 0.75 = 2, APR = 0.5 / 2 = 0.25; with r = 1:
    E0 = 1.75, so dt* = (1 / 0.25 - 1.75) / 1 = 2.25 s.  A sequence has the same
    means under both semantics.
    """
    spec = tmp_path / "binary.yaml"
    spec.write_text(BINARY)
    done = run_cli(
        "whatif", str(spec), "--subplan", "SP1", "--success", "1", "--semantics", semantics,
        "-f", "json",
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout)
    assert result["apr_base"] == pytest.approx(0.25, rel=1e-13)
    assert result["apr_new_at_zero"] == pytest.approx(1 / 1.75, rel=1e-13)
    assert result["breakeven_delta_t"] == pytest.approx(2.25, rel=1e-13)


# --- the stationary distribution at the explicit-solve limit -------------------------


@pytest.mark.parametrize(("subplans", "listed"), [(4, True), (5, False)])
def test_pi_is_listed_up_to_the_explicit_solve_limit(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, subplans: int, listed: bool
) -> None:
    """The boundary of the slow 2000-state test, quick: with the limit at 6 states,
    4 sub-plans (6 states) list pi = tau_j / 4 for each SPj, 5 (7 states) do not."""
    from collabassess.data import experiments
    from tests.test_data_limits import FEW, _lane_of, _one_episode

    monkeypatch.setattr(experiments, "EXPLICIT_SOLVE_MAX_STATES", 6)
    spec = _lane_of(subplans)
    path = _one_episode(spec, tmp_path / "r.csv")
    (result,) = experiments.measure_experiments(spec, path, uncertainty=FEW).experiments
    assert len(result.states) == subplans + 2
    assert result.apr == pytest.approx(1 / subplans, rel=1e-12)
    if listed:
        assert result.stationary == pytest.approx([0.0] + [1 / subplans] * subplans + [0.0])
    else:
        assert result.stationary == []


# --- other dtypes and warnings on the ANOVA and IRR paths ----------------------------


def _two_by_two() -> tuple[np.ndarray, np.ndarray]:
    levels = np.array([[a, b] for _ in range(3) for a in (0, 1) for b in (0, 1)], dtype=bool)
    y = np.array([28, 36, 18, 31, 25, 32, 19, 30, 27, 32, 23, 29], dtype=np.float32) / 3
    return y, levels


def test_factorial_anova_reads_float32_responses_and_numeric_levels_as_float64_and_bool() -> None:
    """float32 y is converted to float64 first; 0/1 levels (int or float) read as False/True."""
    from collabassess.analysis.anova import factorial_anova
    from collabassess.report.serialize import anova_dict

    y, levels = _two_by_two()
    reference = anova_dict(factorial_anova(y.astype(np.float64), levels, ["A", "B"]))
    assert anova_dict(factorial_anova(y, levels, ["A", "B"])) == reference
    for numeric in (levels.astype(np.int64), levels.astype(np.float64)):
        assert anova_dict(factorial_anova(y.astype(np.float64), numeric, ["A", "B"])) == reference


def test_anova_and_irr_raise_no_warning() -> None:
    """No deprecated numpy call on the way (a warning would reach the user's terminal)."""
    import warnings

    from collabassess.analysis.anova import factorial_anova

    y, levels = _two_by_two()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        factorial_anova(y, levels, ["A", "B"])
        factorial_anova(y[:4], levels[:4], ["A", "B"], terms=[("A",), ("B",)])
        for investment in (5.0, 7.0):  # IRR 0.5 and -0.25: both brackets
            cashflow.irr(3 / 28800, EconomicInputs(0, 0, investment, 0.01, 1, 28800.0))


@pytest.mark.parametrize(("investment", "rate"), [(5.0, 0.5), (7.0, -0.25), (4.0, 2.0)])
def test_irr_of_one_period_in_closed_form(investment: float, rate: float) -> None:
    """N = 1: P (1 + 1 / (1 + r)) = I gives r = (2P - I) / (I - P), exact here (P = 3)."""
    inputs = EconomicInputs(0.0, 0.0, investment, 0.01, 1, 28800.0)
    assert (2 * 3 - investment) / (investment - 3) == rate
    assert cashflow.irr(3 / 28800, inputs) == pytest.approx(rate, rel=4e-15, abs=4e-15)
