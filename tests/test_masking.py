"""The masking case study: recognition, optimisation targets, outputs and reproducibility."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from collabassess.cases.masking.study import run_masking
from collabassess.cases.masking.teach import _monotone_path, correct_cycle, rms_error
from collabassess.engine.check import load_spec
from collabassess.engine.evaluate import evaluate_spec
from tests.conftest import SPECS, run_cli


@pytest.fixture(scope="module")
def outcome():
    return run_masking(2026)


def test_demonstration_size_and_fcam_path(outcome) -> None:
    demo = outcome.demonstration
    assert demo.waypoints == 3327
    assert [b for _, b in demo.buttons][:2] == ["B1", "B2"] and demo.buttons[-1][1] == "menu"
    # the recorded poses follow the rings in the workpiece frame
    s1 = demo.skill == 1
    radius = np.hypot(demo.position[s1, 0], demo.position[s1, 1])
    assert np.all(np.abs(radius - np.array([0.12, 0.10, 0.08])[demo.ring[s1]]) < 0.003)


def test_recognition_targets(outcome) -> None:
    r = outcome.results["recognition"]
    assert r["corrected_accuracy"] >= 0.95
    assert r["corrected_accuracy"] >= r["svc_accuracy"]


def test_optimisation_targets(outcome) -> None:
    r = outcome.results
    assert r["rms_reduction"] >= 0.75
    assert r["tape_attached"] == 1.0
    assert len(r["rms"]) == 6
    taping = outcome.taping
    assert r["rms"][0] == pytest.approx(rms_error(outcome.demonstration.force[taping], 7.1))


def test_force_regulation_law_on_one_waypoint() -> None:
    # p <- p - R [k_e (f - f_bar), 0, 0]: 2 N too much with k_e = 0.0544 mm/N moves the tool
    # 0.1088 mm back along its x axis.
    from collabassess.cases.masking.teach import Y_AXIS
    from collabassess.kinematics.se3 import exp_so3

    rotation = exp_so3(np.array([0.0, 0.0, 0.4]))
    step = rotation[:, 0] * (0.0544e-3 * (9.1 - 7.1))
    assert np.linalg.norm(step) == pytest.approx(0.1088e-3)
    assert np.allclose(exp_so3(-np.radians(3.5) * Y_AXIS) @ Y_AXIS, Y_AXIS)


def test_cycle_correction_is_the_best_forward_only_labelling() -> None:
    rng = np.random.default_rng(0)
    scores = rng.normal(size=(9, 3))
    path = _monotone_path(scores)
    assert np.all(np.diff(path) >= 0)
    best = max(
        (sum(scores[t, lab] for t, lab in enumerate(labels)), labels)
        for labels in _forward_labellings(9)
    )
    assert sum(scores[t, lab] for t, lab in enumerate(path)) == pytest.approx(best[0])
    noisy = np.zeros((12, 4))
    truth = [0, 0, 1, 1, 1, 2, 2, 3, 3, 0, 1, 2]
    for t, s in enumerate(truth):
        noisy[t, min(s, 2)] = 1.0
    noisy[3, 0] = 1.5  # an SVC slip back to S0 inside taping
    cutter = np.array([s == 3 for s in truth])
    assert correct_cycle(noisy, cutter).tolist() == truth


def _forward_labellings(n: int):
    for a in range(n + 1):
        for b in range(a, n + 1):
            yield tuple([0] * a + [1] * (b - a) + [2] * (n - b))


@pytest.mark.slow  # two full masking simulations: 1.5 min
def test_cli_outputs_and_same_seed_identical(tmp_path: Path) -> None:
    outs = []
    for name in ("a", "b"):
        out = tmp_path / name
        result = run_cli("simulate", "masking", "--out", str(out), "-q", timeout=300)
        assert result.returncode == 0, result.stderr
        outs.append(out)
    for name in (
        "demonstration.csv",
        "episodes.csv",
        "user_study.csv",
        "results.json",
        "report.md",
        "plots/force_per_episode.png",
        "plots/skills.png",
    ):
        assert (outs[0] / name).read_bytes() == (outs[1] / name).read_bytes(), name
    doc = json.loads((outs[0] / "results.json").read_text())
    assert {
        "seed",
        "rms",
        "rms_reduction",
        "recognition",
        "waypoints",
        "tape_attached",
        "user_study",
    } <= set(doc)
    time_test = doc["user_study"]["teaching_time"]
    assert time_test["test"] == "paired" and time_test["alpha"] == 0.01
    assert time_test["verdict"] == "differs" and time_test["mean_a"] > time_test["mean_b"]
    header = (outs[0] / "demonstration.csv").read_text().splitlines()[0]
    assert header.endswith("true_skill,svc_skill,corrected_skill")
    assert "simulated" in (outs[0] / "report.md").read_text().lower()


def test_masking_spec_is_hrc_indirect() -> None:
    evaluation = evaluate_spec(load_spec(SPECS / "masking.yaml"))
    patterns = {p.plan_id: p.groups[0].pattern for p in evaluation.plans}
    assert patterns == {"teach": "hrc-indirect", "replay": "non-collaboration"}
    assert evaluation.plans[0].groups[0].systems == {"COBOT": "single-arm", "OP": "human"}
    # the operator's cost counts while they teach
    assert evaluation.plans[0].economic_inputs.system_cost_per_second == pytest.approx(0.013)
