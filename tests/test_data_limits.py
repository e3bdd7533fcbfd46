"""The data path at its limits: zero-time sub-plans, large chains, concurrent options."""

from __future__ import annotations

from pathlib import Path

import pytest

from collabassess.data.experiments import Uncertainty, measure_experiments
from collabassess.engine.check import load_spec, load_spec_data
from collabassess.engine.concurrent import EvaluationOptions
from collabassess.exception import ChainError, DataError
from collabassess.markov.chain import EXPLICIT_SOLVE_MAX_STATES
from collabassess.taskspec.spec import Spec
from tests.conftest import SPECS
from tests.test_data_anova_edges import _identical_episodes
from tests.test_data_exact import SERIES_SPEC, _csv

FEW = Uncertainty(draws=100)


def test_the_zero_time_sub_plan_is_named(tmp_path: Path) -> None:
    """SP1 takes 0.75 s, SP2 (B and D measured at 0 s) none: SP2 is the one named."""
    from collabassess.engine.check import load_spec_text

    spec = load_spec_text(SERIES_SPEC, "two-checks.yaml")
    rows = [("1", "A", "0.5", "1"), ("1", "C", "0.25", "1"), ("1", "B", "0", "1")]
    rows += [("1", "D", "0", "1"), ("1", "E", "0.5", "1")]
    path = tmp_path / "runs.csv"
    path.write_text(_csv(rows))
    with pytest.raises(DataError) as info:
        measure_experiments(spec, path, uncertainty=FEW)
    (d,) = info.value.diagnostics
    assert d.code == "subplan-zero-time" and "sub-plan SP2 of experiment 'e1'" in d.message


def _lane_of(subplans: int) -> Spec:
    """One lane of subplans - 1 certain checks and a last action: that many sub-plans."""
    actions: dict[str, dict[str, object]] = {
        "S": {"kind": "setup", "time": 1.0},
        "T": {"kind": "troubleshooting", "time": 1.0},
    }
    sequence = []
    for i in range(subplans - 1):
        actions[f"D{i}"] = {"time": 1.0, "success": 1.0, "detection": True}
        sequence.append(f"D{i}")
    actions["E"] = {"time": 1.0}
    sequence.append("E")
    document = {
        "version": 1,
        "task": {"name": "long", "goal": "many checks"},
        "agents": {"R": {"type": "robot", "manipulators": ["arm"]}},
        "actions": actions,
        "task_plans": {"P": {"agent": "R", "pattern": "non-collaboration", "sequence": sequence}},
    }
    return load_spec_data(document, "long.yaml")


def _one_episode(spec: Spec, path: Path) -> Path:
    rows = ["experiment,replicate,action,time,success"]
    rows += [f"e1,1,{a},1.0,1" for a in spec.model.task_plans["P"].sequence]
    path.write_text("\n".join(rows) + "\n")
    return path


def test_past_the_explicit_solve_limit_pi_is_not_listed(tmp_path: Path) -> None:
    """1999 sub-plans make 2001 states, one past the limit: APR = 1/1999 s, pi left out."""
    assert EXPLICIT_SOLVE_MAX_STATES == 2000
    spec = _lane_of(1999)
    (result,) = measure_experiments(
        spec, _one_episode(spec, tmp_path / "r.csv"), uncertainty=FEW
    ).experiments
    assert result.stationary == [] and len(result.states) == 2001
    assert result.apr == pytest.approx(1 / 1999, rel=1e-12)


@pytest.mark.slow
def test_at_the_explicit_solve_limit_pi_is_listed(tmp_path: Path) -> None:
    """1998 sub-plans make exactly 2000 states: solved explicitly, pi = tau_j / 1998."""
    spec = _lane_of(1998)
    (result,) = measure_experiments(
        spec, _one_episode(spec, tmp_path / "r.csv"), uncertainty=FEW
    ).experiments
    assert len(result.stationary) == 2000
    assert result.stationary[1] == pytest.approx(1 / 1998, rel=1e-9)
    assert result.stationary[0] == 0.0 and result.stationary[-1] == 0.0


def test_concurrent_options_reach_the_measured_chain(tmp_path: Path) -> None:
    """Less variable times shorten E[max] of the parallel arms: APR rises as cv falls,
    towards the thesis value (max of means); past 2000 states the chain is not listed."""
    spec = load_spec(SPECS / "rrc-internal.yaml")
    path = _identical_episodes(tmp_path / "runs.csv", 5)

    def measured(**options: object):
        chosen = EvaluationOptions(semantics="concurrent", **options)  # type: ignore[arg-type]
        (result,) = measure_experiments(spec, path, options=chosen, uncertainty=FEW).experiments
        return result

    exponential, half = measured(cv=1.0), measured(cv=0.5)
    (thesis,) = measure_experiments(spec, path, uncertainty=FEW).experiments
    assert exponential.apr < half.apr < thesis.apr
    assert len(half.states) == len(half.stationary) == 138
    # A state limit below the whole chain's size is solved by parts (its forks are
    # parallel chains), and gives the same APR; only the state list is not kept.
    small = measured(cv=0.5, max_states=10)
    assert small.apr == pytest.approx(half.apr, rel=1e-10) and small.states == []
    with pytest.raises(ChainError, match="states"):
        measured(cv=1.0, max_states=2)
    narrow = measured(cv=0.2)
    assert narrow.states == [] and narrow.stationary == []
    assert half.apr < narrow.apr < thesis.apr


def test_a_fast_cell_under_a_second(tmp_path: Path) -> None:
    """Five actions of 0.1 s, all passing: one product in 0.5 s, throughput 2 per s;
    the sub-plans are named SP1..SP3 in order."""
    from collabassess.engine.check import load_spec_text

    spec = load_spec_text(SERIES_SPEC, "two-checks.yaml")
    rows = [("1", a, "0.1", "1") for a in ("A", "C", "B", "D", "E")]
    path = tmp_path / "runs.csv"
    path.write_text(_csv(rows))
    (result,) = measure_experiments(spec, path, uncertainty=FEW).experiments
    assert result.observed_time == pytest.approx(0.5, rel=1e-15)
    assert result.throughput == pytest.approx(2.0, rel=1e-15)
    assert [s.id for s in result.subplans] == ["SP1", "SP2", "SP3"]
