"""Warnings and info findings of a valid spec: what triggers them, what they say, and the numbers
in them against hand-computed or independently computed values."""

from __future__ import annotations

import copy
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

import collabassess.engine.check as check
from collabassess.diagnostics import Diagnostic, Severity
from collabassess.engine.check import load_spec, load_spec_data, semantics_gaps
from collabassess.engine.concurrent import EvaluationOptions, solve_variant
from collabassess.engine.evaluate import evaluate_spec
from collabassess.markov.montecarlo import TimedNetwork
from tests.conftest import SPECS, run_cli

#: specs/rrc-internal.yaml (thesis Figure 3.4): cv 1 everywhere, the check A3 absorbed.
FIG34 = yaml.safe_load((SPECS / "rrc-internal.yaml").read_text())
#: Its thesis APR by the closed form (docs/model.md, side by side) ...
FIG34_THESIS = 0.103651
#: ... and its exact concurrent APR with exponential times (tests/test_concurrent.py).
FIG34_CONCURRENT = 0.086187


def _codes(spec_data: dict[str, Any]) -> list[str]:
    return [w.code for w in load_spec_data(spec_data).warnings]


def _only(spec_data: dict[str, Any], code: str) -> Diagnostic:
    (finding,) = [w for w in load_spec_data(spec_data).warnings if w.code == code]
    return finding


def _fig34(**actions: dict[str, Any]) -> dict[str, Any]:
    data = copy.deepcopy(FIG34)
    for name, extra in actions.items():
        data["actions"][name] = {**data["actions"].get(name, {}), **extra}
    return data


class _Recorder:
    """A concurrent method that records the networks it is given and finds no gap."""

    def __init__(self) -> None:
        self.networks: list[TimedNetwork] = []

    def __call__(self, net: TimedNetwork) -> tuple[float, float, str]:
        self.networks.append(net)
        return 1.0, float("inf"), "recorded"


def _two_lanes(
    strategies: dict[str, Any] | None = None, factors: list[str] | None = None
) -> dict[str, Any]:
    """J, then A (left) alongside B (right), then K: joint J and K, no checks.

    With exponential times the concurrent attempt takes 0.2 + E[max(A, B)] + 0.2 s
    and the thesis one 0.2 + max(tA, tB) + 0.2 s.
    """
    return {
        "version": 1,
        "task": {"name": "two-lanes"},
        "agents": {"R": {"type": "robot", "manipulators": ["left", "right"]}},
        "actions": {
            "s": {"kind": "setup", "time": 1.0},
            "fix": {"kind": "troubleshooting", "time": 5.0},
            "J": {"time": 0.2},
            "A": {"time": 10.0},
            "B": {"time": 0.5},
            "K": {"time": 0.2},
            "X": {"time": 1.0},
        },
        "task_plans": {
            "P": {
                "agent": "R",
                "lanes": {"left": ["J", "A", "K"], "right": ["J", "B", "K"]},
                "factors": factors or [],
            }
        },
        "strategies": strategies or {},
    }


# --- detection actions that never fail ------------------------------------------------------


def test_a_check_that_never_fails_is_not_absorbed() -> None:
    assert "detection-absorbed" in _codes(FIG34)
    assert "detection-absorbed" not in _codes(_fig34(A3={"success": 1.0}))


def test_a_check_that_fails_only_with_a_factor_on_still_counts() -> None:
    data = _fig34(A3={"success": 1.0})
    data["strategies"] = {"W": {"effects": [{"change": "A3", "success": 0.9}]}}
    data["task_plans"]["R2"]["factors"] = ["W"]
    finding = _only(data, "detection-absorbed")
    assert "'A3'" in finding.message
    # ... and a factor that keeps it at 1 does not.
    data["strategies"]["W"]["effects"] = [{"change": "A3", "failure_scale": 0.5}]
    assert "detection-absorbed" not in _codes(data)


def test_single_subplan_needs_a_check_that_can_fail() -> None:
    data = yaml.safe_load((SPECS / "hrc-screwing.yaml").read_text())
    assert _codes(data).count("single-subplan") == 2
    for i in range(1, 5):
        data["actions"][f"Check_S{i}"]["success"] = 1.0
    codes = _codes(data)
    assert "single-subplan" not in codes and "detection-absorbed" not in codes


# --- detection-absorbed names the actions alongside ------------------------------------------


def test_detection_absorbed_names_only_lanes_that_run_alongside_the_check() -> None:
    # Lane L3 ends at the coordination product that opens the other lanes: it has
    # finished before the check C runs, so only E (lane L2) runs alongside C.
    data: dict[str, Any] = {
        "version": 1,
        "task": {"name": "finished-lane"},
        "agents": {"R": {"type": "robot", "manipulators": ["L1", "L2", "L3"]}},
        "actions": {
            "s": {"kind": "setup", "time": 1.0},
            "fix": {"kind": "troubleshooting", "time": 5.0},
            "A": {"time": 1.0},
            "B": {"time": 1.0},
            "Z": {"time": 1.0},
            "C": {"time": 1.0, "success": 0.9, "detection": True},
            "D": {"time": 1.0},
            "E": {"time": 3.0},
        },
        "task_plans": {
            "P": {
                "agent": "R",
                "lanes": {"L1": ["A", "C", "D"], "L2": ["B", "E"], "L3": ["Z"]},
                "coordination": [["A", "B", "Z"]],
            }
        },
    }
    finding = _only(data, "detection-absorbed")
    assert "(E of lane L2 runs alongside it)" in finding.message
    assert "L3" not in finding.message


def test_detection_absorbed_names_the_spanning_actions_of_every_lane() -> None:
    spec = load_spec(SPECS / "hrc-screwing.yaml")
    by_check = {
        (w.path[1], w.message.split("'")[1]): w.message
        for w in spec.warnings
        if w.code == "detection-absorbed"
    }
    assert "(H_Rel of lane OP runs alongside it)" in by_check[("single-arm", "Check_S1")]
    assert (
        "(Drive_S3 ... Home_R of lane UR.right and H_Rel of lane OP run alongside it)"
        in by_check[("dual-arm", "Check_S2")]
    )
    rrc = load_spec(SPECS / "rrc-internal.yaml")
    (absorbed,) = [w for w in rrc.warnings if w.code == "detection-absorbed"]
    assert "(A4 of lane right runs alongside it)" in absorbed.message


# --- no-op strategies -----------------------------------------------------------------------


def test_a_strategy_that_inserts_and_removes_an_action_is_a_no_op() -> None:
    strategies = {"S": {"effects": [{"insert": "X", "after": "A"}, {"remove": "X"}]}}
    finding = _only(_two_lanes(strategies, ["S"]), "no-op-strategy")
    assert finding.path == ("strategies", "S") and "'S'" in finding.message
    assert "removes again" in finding.hint and "A, X" not in finding.hint


def test_a_structural_strategy_that_changes_the_shape_is_not_a_no_op() -> None:
    strategies = {"S": {"effects": [{"insert": "X", "after": "A"}]}}
    assert "no-op-strategy" not in _codes(_two_lanes(strategies, ["S"]))


@pytest.mark.parametrize("applied", [False, True])
def test_a_replace_then_replace_back_is_a_no_op_applied_or_as_a_factor(applied: bool) -> None:
    strategies = {"S": {"effects": [{"replace": "B", "with": "X"}, {"replace": "X", "with": "B"}]}}
    data = _two_lanes(strategies, [] if applied else ["S"])
    if applied:
        data["task_plans"]["P"]["apply"] = ["S"]
    assert "no-op-strategy" in _codes(data)


def test_a_change_to_the_same_value_is_a_no_op_and_a_real_change_is_not() -> None:
    same = {"S": {"effects": [{"change": "A", "time": 10.0}]}}
    assert "no-op-strategy" in _codes(_two_lanes(same, ["S"]))
    other = {"S": {"effects": [{"change": "A", "time": 9.0}]}}
    assert "no-op-strategy" not in _codes(_two_lanes(other, ["S"]))


def test_a_change_that_matters_only_with_another_factor_on_is_not_a_no_op() -> None:
    # S sets B to 0.5 s, its own time, unless T has changed it first: S matters only with T on.
    strategies = {
        "T": {"effects": [{"change": "B", "time": 2.0}]},
        "S": {"effects": [{"change": "B", "time": 0.5}]},
    }
    assert "no-op-strategy" not in _codes(_two_lanes(strategies, ["T", "S"]))


# --- cv-assumed -----------------------------------------------------------------------------


def test_cv_assumed_is_info_for_parallel_lanes_without_any_cv() -> None:
    (finding,) = [
        w for w in load_spec(SPECS / "rrc-internal.yaml").warnings if w.code == "cv-assumed"
    ]
    assert finding.severity is Severity.INFO and finding.path == ("task_plans", "R2")
    assert "exponential times (cv 1) assumed" in finding.message
    assert "defaults.cv" in finding.hint and finding.line == 24


@pytest.mark.parametrize(
    "change",
    [
        lambda d: d["actions"]["A4"].update(cv=0.2),
        lambda d: d["actions"]["A0"].update(time_sd=0.1),
        lambda d: d.update(defaults={"cv": 1.0}),  # cv 1 said explicitly: nothing assumed
    ],
)
def test_cv_assumed_goes_once_a_cv_is_given(change: Any) -> None:
    data = copy.deepcopy(FIG34)
    change(data)
    assert "cv-assumed" not in _codes(data)


def test_cv_assumed_stays_with_empty_defaults_and_not_for_one_lane() -> None:
    data = copy.deepcopy(FIG34)
    data["defaults"] = {}
    assert "cv-assumed" in _codes(data)
    assert not load_spec(SPECS / "non-collaboration.yaml").warnings


def test_info_findings_never_change_the_exit_code(tmp_path: Path) -> None:
    data = copy.deepcopy(FIG34)
    data["actions"]["A3"]["success"] = 1.0  # no absorbed check
    target = tmp_path / "x.yaml"
    target.write_text(yaml.safe_dump(data))
    gap = ["--ignore", "semantics-gap"]
    assert run_cli("validate", str(target), "--strict").returncode == 1  # the gap warns
    strict = run_cli("validate", str(target), "--strict", *gap)
    assert strict.returncode == 0, strict.stdout
    assert "info[cv-assumed]" in strict.stdout
    assert (
        strict.stdout.splitlines()[-1] == "ok: 1 file(s) valid; 0 warning(s), 1 info in 1 file(s)"
    )
    doc = json.loads(run_cli("validate", str(target), "-f", "json", *gap).stdout)
    counts = doc["counts"]
    assert (doc["valid"], counts["errors"], counts["warnings"], counts["infos"]) == (True, 0, 0, 1)
    assert doc["warnings"] == []  # the envelope lists the warnings; an info is not one
    assert doc["diagnostics"][0]["severity"] == "info"
    github = run_cli("validate", str(target), "-f", "github", *gap).stdout
    assert github.startswith("::notice file=") and github.count("\n") == 1
    evaluated = run_cli("evaluate", str(target), "--strict", *gap, "-o", str(tmp_path / "r.json"))
    assert evaluated.returncode == 0 and "cv-assumed" not in evaluated.stderr


# --- semantics-gap --------------------------------------------------------------------------


def test_semantics_gap_with_one_deterministic_action_simulates_the_others_as_gamma() -> None:
    # A1 (time_sd 0) is joint and first: every attempt runs it whole, so its
    # distribution does not change the concurrent APR, the exact 0.086187 with
    # exponential times.  Deterministic times everywhere would have hidden the gap.
    data = _fig34(A1={"time_sd": 0.0})
    finding = _only(data, "semantics-gap")
    message = finding.message
    thesis = float(evaluate_spec(load_spec_data(data)).plans[0].apr[0])
    assert f"{thesis:.6g}" == str(FIG34_THESIS)
    # The gap is clear at once: the pilot's whole interval lies beyond 2 %.
    assert "a Monte Carlo of the concurrent semantics (4,000 attempts)" in message
    assert f"APR {FIG34_THESIS} 1/s" in message
    simulated, half = map(float, message.split("attempts) ")[1].split(" 1/s")[0].split(" ± "))
    # The exact chain (exponential times; A1's distribution cannot matter) is the oracle.
    assert abs(simulated - FIG34_CONCURRENT) <= 1.5 * half  # 95 % half-width, shown to 2 digits
    assert 0 < half < 0.02 * FIG34_CONCURRENT  # exponential times: about 1 % at 4,000
    change = float(message.split("1/s (")[1].split(" %")[0])
    assert change == pytest.approx(100 * (simulated - FIG34_THESIS) / FIG34_THESIS, abs=0.05)
    assert change == pytest.approx(-16.8, abs=0.5)


def test_semantics_gap_that_only_one_information_factor_opens_is_found() -> None:
    # F makes B as long as A: thesis 1 / (0.2 + 10 + 0.2), concurrent with
    # E[max of two exponentials of mean 10] = 15: 1 / 15.4.  G alone, or with
    # every factor off, the lanes are unbalanced and the gap stays under 2 %.
    strategies = {
        "F": {"effects": [{"change": "B", "time": 10.0}]},
        "G": {"effects": [{"change": "A", "time_scale": 1.01}]},
    }
    finding = _only(_two_lanes(strategies, ["F", "G"]), "semantics-gap")
    thesis, concurrent = 1 / 10.4, 1 / 15.4
    assert finding.message.startswith(
        f"task plan 'P' in variant F=on,G=off: the thesis semantics gives APR {thesis:.6g} 1/s, "
        f"the concurrent semantics {concurrent:.6g} 1/s (-32.5 %)"
    )
    assert 100 * (concurrent - thesis) / thesis == pytest.approx(-32.47, abs=0.005)
    # With both on: E[max(A, B)] = 10.1 + 10 - 1 / (1/10.1 + 1/10) = 15.0751 s, -32.2 %: smaller.
    both = 1 / (0.4 + 10.1 + 10 - 1 / (1 / 10.1 + 1 / 10))
    assert 100 * (both - 1 / 10.5) * 10.5 == pytest.approx(-32.15, abs=0.005)
    off = 1 / (0.4 + 10.5 - 1 / (1 / 10 + 1 / 0.5))  # E[max] = 10 + 0.5 - 1/(0.1 + 2)
    assert abs(off * 10.4 - 1) < 0.02


def test_semantics_gap_worst_variant_matches_the_concurrent_evaluation() -> None:
    strategies = {"F": {"effects": [{"change": "B", "time": 10.0}]}}
    spec = load_spec_data(_two_lanes(strategies, ["F"]))
    plan = evaluate_spec(spec, ["P"], {"F": True}, EvaluationOptions(semantics="concurrent"))
    assert float(plan.plans[0].apr[0]) == pytest.approx(1 / 15.4, rel=1e-9)


def test_semantics_gap_takes_the_runs_cv() -> None:
    spec = load_spec(SPECS / "rrc-internal.yaml")
    (finding,) = semantics_gaps(spec, cv=0.3)
    exact = evaluate_spec(spec, options=EvaluationOptions(semantics="concurrent", cv=0.3))
    apr = float(exact.plans[0].apr[0])
    assert f"the concurrent semantics {apr:.6g} 1/s" in finding.message
    assert round(apr, 5) == 0.09953  # docs/model.md, side by side: cv 0.3
    assert "(-4.0 %)" in finding.message
    assert not semantics_gaps(spec, cv=0.05)  # nearly deterministic: within 2 %


def test_semantics_gap_uses_the_given_concurrent_method() -> None:
    spec = load_spec(SPECS / "rrc-internal.yaml")
    seen: list[TimedNetwork] = []

    def half(net: TimedNetwork) -> tuple[float, float, str]:
        seen.append(net)
        return FIG34_THESIS / 2, 0.0, "a stub"

    (finding,) = semantics_gaps(spec, cv=0.7, concurrent_apr=half)
    assert "a stub 0.0518255 1/s (-50.0 %)" in finding.message
    assert f"{FIG34_THESIS / 2:.6g}" == "0.0518255"
    (net,) = seen  # one structure, no information factor: one network
    assert np.all(net.cv == 0.7) and net.setup_cv == 0.7
    # A method whose interval covers the difference does not warn.
    assert not semantics_gaps(spec, concurrent_apr=lambda n: (FIG34_THESIS / 2, 1.0, "wide"))


def test_the_default_method_is_exact_where_the_chain_is_small() -> None:
    spec = load_spec(SPECS / "rrc-internal.yaml")
    captured = _Recorder()
    semantics_gaps(spec, concurrent_apr=captured)
    (net,) = captured.networks
    apr, margin, how = check.exact_then_monte_carlo(net)
    assert (margin, how) == (0.0, "the concurrent semantics")
    assert apr == pytest.approx(solve_variant(net).solution.apr, rel=1e-12)
    assert round(apr, 6) == FIG34_CONCURRENT


def test_semantics_gap_budget_says_what_it_left_out(monkeypatch: pytest.MonkeyPatch) -> None:
    # Seven structural factors: 128 structures with parallel lanes, twice the budget.
    actions = {f"X{i}": {"time": 0.1} for i in range(7)}
    strategies = {f"S{i}": {"effects": [{"insert": f"X{i}", "after": "A"}]} for i in range(7)}
    data = _two_lanes(strategies, list(strategies))
    data["actions"].update(actions)
    spec = load_spec_data(data)
    (finding,) = [w for w in spec.warnings if w.code == "semantics-gap-unchecked"]
    assert finding.severity is Severity.INFO
    assert check.GAP_BUDGET == 64
    assert finding.message == (
        "task plan 'P': the semantics-gap check stopped at its budget of 64 concurrent "
        "evaluations per spec: 64 of its 128 structures with parallel lanes were not checked"
    )
    cheap = _Recorder()
    semantics_gaps(spec, concurrent_apr=cheap)
    assert len(cheap.networks) == 64
    # A budget that covers every structure but not every information variant.
    monkeypatch.setattr(check, "GAP_BUDGET", 3)
    two = load_spec_data(
        _two_lanes(
            {
                "F": {"effects": [{"change": "B", "time": 10.0}]},
                "G": {"effects": [{"change": "A", "time_scale": 1.01}]},
            },
            ["F", "G"],
        )
    )
    (partly,) = [w for w in two.warnings if w.code == "semantics-gap-unchecked"]
    assert partly.message.endswith(
        "budget of 3 concurrent evaluations per spec: 1 in only some of their information variants"
    )


def test_variants_with_the_same_information_are_evaluated_once() -> None:
    # G touches A, but sets it to its own time: F alone, G alone = off, F and G = F alone.
    strategies = {
        "F": {"effects": [{"change": "B", "time": 10.0}]},
        "G": {"effects": [{"change": "A", "time": 10.0}]},
    }
    spec = load_spec_data(_two_lanes(strategies, ["F", "G"]))
    calls = _Recorder()
    semantics_gaps(spec, concurrent_apr=calls)
    assert sorted(float(n.time[n.actions.index("B")]) for n in calls.networks) == [0.5, 10.0]


def test_pih_has_no_gap_and_its_check_stays_cheap() -> None:
    spec = load_spec(SPECS / "pih.yaml")
    assert [w.code for w in spec.warnings] == []


def test_the_pilot_settles_clear_variants_and_the_full_run_decides_the_rest(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    spec = load_spec(SPECS / "pih.yaml")  # cv 0.03: chains too large, every variant simulated
    runs: list[tuple[int, float, float]] = []
    simulate = check._simulated

    def recorded(net: TimedNetwork, episodes: int) -> tuple[float, float, str]:
        result = simulate(net, episodes)
        runs.append((episodes, result[0], result[1]))
        return result

    monkeypatch.setattr(check, "_simulated", recorded)
    assert semantics_gaps(spec) == []
    # RD-T1 and RD-T2: two structures each (SA), with SB, SC touching their actions:
    # off, SB, SC, both = 4 variants per structure, 16 in all, each piloted first.
    # With the checks averaged out (cv 0.03) every pilot is narrow enough to settle.
    assert [r[0] for r in runs] == [check.GAP_PILOT_EPISODES] * 16
    assert all(0 < half < 1e-3 * apr for _, apr, half in runs)


@pytest.mark.parametrize(
    ("pilot", "episodes"),
    [
        ((0.995, 0.001), [4_000]),  # wholly within 2 %: no gap
        ((0.900, 0.010), [4_000]),  # wholly beyond 2 %: a gap
        ((1.060, 0.030), [4_000]),  # beyond 2 % above the thesis APR too
        ((0.982, 0.004), [4_000, 40_000]),  # straddles 0.98: the full run decides
        ((1.019, 0.002), [4_000, 40_000]),  # straddles 1.02
    ],
)
def test_the_pilot_settles_only_an_interval_on_one_side_of_the_line(
    monkeypatch: pytest.MonkeyPatch, pilot: tuple[float, float], episodes: list[int]
) -> None:
    asked: list[int] = []

    def simulated(net: object, count: int) -> tuple[float, float, str]:
        asked.append(count)
        return (*pilot, "simulated") if count == check.GAP_PILOT_EPISODES else (0.5, 0.0, "full")

    def no_exact_chain(nets: list[object], max_states: int) -> list[float | None]:
        return [None] * len(nets)  # too many phases, for each

    monkeypatch.setattr(check, "_simulated", simulated)
    monkeypatch.setattr("collabassess.engine.concurrent.exact_concurrent_aprs", no_exact_chain)
    (answer,) = check._concurrent_answers([object()], [1.0], None)  # type: ignore[list-item]
    assert asked == episodes
    assert answer == ((*pilot, "simulated") if len(episodes) == 1 else (0.5, 0.0, "full"))


def test_the_documented_gap_settings_are_the_code_s() -> None:
    text = (SPECS.parent / "docs" / "model.md").read_text()
    assert (check.GAP_BUDGET, check.GAP_PILOT_EPISODES, check.GAP_EPISODES) == (64, 4_000, 40_000)
    assert check.GAP_MAX_STATES == 20_000 and check.GAP_THRESHOLD == 0.02
    for phrase in (
        "At most 64 concurrent evaluations are spent per spec",
        "4,000 attempts first",
        "40,000 attempts for the others",
        "at most 20,000 states",
        "more than 2 %",
    ):
        assert phrase in text, phrase
