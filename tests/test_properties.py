"""Property-based tests (hypothesis): random specs, invariants of the model, mutations."""

from __future__ import annotations

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import collabassess
from collabassess.api import from_dict, validate_files
from collabassess.engine.evaluate import evaluate_spec
from collabassess.simulate.episodes import rows_to_csv, simulate_episodes
from tests.conftest import SPECS

times = st.floats(min_value=0.05, max_value=50, allow_nan=False)
rates = st.floats(min_value=0.01, max_value=1.0, allow_nan=False)


@st.composite
def random_specs(draw: st.DrawFn) -> dict:
    two_lanes = draw(st.booleans())
    n = draw(st.integers(2, 9))
    actions: dict[str, dict] = {
        "setup": {"kind": "setup", "time": draw(times)},
        "fix": {"kind": "troubleshooting", "time": draw(times)},
    }
    ids = [f"A{i}" for i in range(n)]
    for i, a in enumerate(ids):
        detection = i < n - 1 and draw(st.booleans())
        entry = {"time": draw(times)}
        if detection:
            entry.update(detection=True, success=draw(rates))
        actions[a] = entry
    if two_lanes:
        split = draw(st.integers(1, n - 1))
        joint = ids[-1]
        actions[joint] = {"time": draw(times)}  # a joint final action, never a detection
        lanes = (
            {"left": [*ids[:split], joint], "right": [*ids[split:-1], joint]}
            if split < n - 1
            else {"left": [*ids[:split], joint], "right": [joint]}
        )
        plan = {"agent": "R", "lanes": lanes}
    else:
        plan = {"agent": "R", "sequence": ids}
    return {
        "version": 1,
        "task": {"name": "random"},
        "agents": {"R": {"type": "robot", "manipulators": ["left", "right"]}},
        "actions": actions,
        "task_plans": {"P": plan},
    }


def _apr(data: dict) -> tuple[float, np.ndarray, np.ndarray]:
    evaluation = evaluate_spec(from_dict(data))
    result = collabassess.variant_results(evaluation)[0]
    tau = np.array([s.time for s in result.subplans])
    assert abs(sum(result.stationary) - 1.0) < 1e-12
    return result.apr, tau, np.array(result.stationary)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(random_specs())
def test_model_invariants(data: dict) -> None:
    apr, tau, _ = _apr(data)
    assert apr > 0
    assert apr <= 1.0 / tau.sum() * (1 + 1e-12)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(random_specs(), st.data())
def test_apr_monotone_in_success_and_time(data: dict, pick: st.DataObject) -> None:
    apr, _, _ = _apr(data)
    detections = [a for a, v in data["actions"].items() if v.get("detection")]
    if detections:
        a = pick.draw(st.sampled_from(detections))
        better = {
            **data,
            "actions": {
                **data["actions"],
                a: {
                    **data["actions"][a],
                    "success": min(1.0, data["actions"][a]["success"] + 0.05),
                },
            },
        }
        gain = better["actions"][a]["success"] - data["actions"][a]["success"]
        improved = _apr(better)[0]
        if gain > 1e-9:
            assert improved > apr
        else:  # under the resolution of a double (0.9999999999999999 -> 1): a few ulps either way
            assert improved == pytest.approx(apr, rel=1e-15)
    manip = [a for a, v in data["actions"].items() if v.get("kind") is None]
    a = pick.draw(st.sampled_from(manip))
    slower = {
        **data,
        "actions": {
            **data["actions"],
            a: {**data["actions"][a], "time": data["actions"][a]["time"] + 1.0},
        },
    }
    assert _apr(slower)[0] <= apr * (1 + 1e-12)  # parallel slack can absorb it


BASE = (SPECS / "rrc-external.yaml").read_text()


@settings(
    max_examples=80,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
@given(st.data())
def test_mutated_specs_give_diagnostics_not_tracebacks(tmp_path_factory, data) -> None:
    text = BASE
    lines = text.splitlines()
    kind = data.draw(
        st.sampled_from(
            ["delete_char", "delete_line", "duplicate_line", "replace_value", "swap_lines"]
        )
    )
    i = data.draw(st.integers(0, len(lines) - 1))
    if kind == "delete_char" and lines[i]:
        j = data.draw(st.integers(0, len(lines[i]) - 1))
        lines[i] = lines[i][:j] + lines[i][j + 1 :]
    elif kind == "delete_line":
        del lines[i]
    elif kind == "duplicate_line":
        lines.insert(i, lines[i])
    elif kind == "swap_lines":
        k = data.draw(st.integers(0, len(lines) - 1))
        lines[i], lines[k] = lines[k], lines[i]
    else:
        token = data.draw(
            st.sampled_from(
                ["-1", "0", "nan", "x", "[]", "{}", "2.5", "~", "!!python/none", "1e400"]
            )
        )
        if ":" in lines[i]:
            head, _, _ = lines[i].partition(":")
            lines[i] = f"{head}: {token}"
    path = tmp_path_factory.mktemp("mut") / "spec.yaml"
    path.write_text("\n".join(lines) + "\n")
    outcome = validate_files([path])  # must not raise
    for d in outcome.diagnostics:
        assert d.file == str(path) and d.code and d.message


def test_same_seed_same_simulation_bytes() -> None:
    from collabassess.engine.check import load_spec

    spec = load_spec(SPECS / "pih.yaml")

    def run(seed: int) -> str:
        rows = simulate_episodes(spec, "RD-T1", {"SA": True}, 50, np.random.default_rng(seed))
        return rows_to_csv(rows)

    assert run(7) == run(7) and run(7) != run(8)


def test_yaml_round_trip_of_bundled_spec_evaluates_identically() -> None:
    from collabassess.engine.check import load_spec

    spec = load_spec(SPECS / "pih.yaml")
    data = yaml.safe_load((SPECS / "pih.yaml").read_text())
    rebuilt = from_dict(data)
    a = evaluate_spec(spec).plans[0].apr
    b = evaluate_spec(rebuilt).plans[0].apr
    assert np.array_equal(a, b)
