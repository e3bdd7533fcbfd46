"""Planning more trials: the preposterior simulation against brute force and exact Beta maths."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import integrate, stats

from collabassess.analysis.trials import study_evidence
from collabassess.data.experiments import measure_experiments
from collabassess.engine import trials as tr
from collabassess.engine.check import load_spec_text
from collabassess.engine.trials import TrialGoal, plan_trials, run_sheet_order
from collabassess.exception import AnalysisError
from collabassess.taskspec.spec import Spec
from tests.conftest import run_cli

#: One plan: setup S, pick A, check C, place E; the experiments differ only in C's success.
SPEC = """
version: 1
task: {name: one-check, goal: Pick check and place.}
agents:
  R1: {type: robot, manipulators: [arm]}
actions:
  S: {kind: setup, time: 2.0}
  T: {kind: troubleshooting, time: 8.0}
  A: {time: 1.0}
  C: {time: 0.5, success: 0.9, detection: true}
  E: {time: 0.5}
task_plans:
  P:
    agent: R1
    pattern: non-collaboration
    sequence: [A, C, E]
"""


def _episodes(name: str, outcomes: list[int], jitter: float = 0.0, seed: int = 0) -> str:
    """One experiment's rows: setup first, then A, C and (after a success) E, or T and S."""
    rng = np.random.default_rng(seed)
    rows = [f"{name},1,S,2.0,1"]
    for k, ok in enumerate(outcomes, start=1):
        a = 1.0 + jitter * rng.uniform(-1, 1)
        rows += [f"{name},{k},A,{a},1", f"{name},{k},C,0.5,{ok}"]
        rows += [f"{name},{k},E,0.5,1"] if ok else [f"{name},{k},T,8.0,1", f"{name},{k},S,2.0,1"]
    return "\n".join(rows) + "\n"


@pytest.fixture(scope="module")
def spec() -> Spec:
    return load_spec_text(SPEC, "one-check.yaml")


def _study(spec: Spec, tmp_path: Path, *experiments: str) -> Path:
    path = tmp_path / "runs.csv"
    path.write_text("experiment,replicate,action,time,success\n" + "".join(experiments))
    return path


def _p_first_better(a1: float, b1: float, a2: float, b2: float) -> float:
    """P(p1 > p2) for independent Beta(a1, b1) and Beta(a2, b2), by quadrature."""
    value, _ = integrate.quad(
        lambda x: stats.beta.pdf(x, a1, b1) * stats.beta.cdf(x, a2, b2), 0, 1, limit=200
    )
    return float(value)


@pytest.mark.slow
def test_assurance_agrees_with_brute_force_beta_futures(spec: Spec, tmp_path: Path) -> None:
    # With fixed times the APR rises with C's success alone, so P(best) of the
    # first is P(p1 > p2) of two Beta posteriors: exact by quadrature.  Brute
    # force imagines each future episode by episode and decides it exactly.
    s1, f1, s2, f2, extra = 9, 1, 7, 3, 12
    path = _study(
        spec,
        tmp_path,
        _episodes("e1", [1] * s1 + [0] * f1),
        _episodes("e2", [1] * s2 + [0] * f2),
    )
    evidence = study_evidence(spec, measure_experiments(spec, path))
    futures = 200
    plan = plan_trials(
        evidence,
        TrialGoal("p-best", 0.9),
        assurance=0.999,
        simulations=futures,
        draws=1000,
        max_extra=extra,
        contender_share=0.0,
    )
    (point,) = [p for p in plan.points if p.extra == extra]
    rng = np.random.default_rng(7)
    brute_futures = 3000
    p1 = rng.beta(s1 + 0.5, f1 + 0.5, brute_futures)
    p2 = rng.beta(s2 + 0.5, f2 + 0.5, brute_futures)
    k1, k2 = rng.binomial(extra, p1), rng.binomial(extra, p2)
    # A future is decided by its success counts alone: one quadrature per pair.
    first = {
        pair: _p_first_better(
            s1 + pair[0] + 0.5,
            f1 + extra - pair[0] + 0.5,
            s2 + pair[1] + 0.5,
            f2 + extra - pair[1] + 0.5,
        )
        for pair in set(zip(k1.tolist(), k2.tolist(), strict=True))
    }
    met = [max(first[pair], 1 - first[pair]) >= 0.9 for pair in zip(k1, k2, strict=True)]
    brute = float(np.mean(met))
    spread = np.sqrt(brute * (1 - brute) / futures + brute * (1 - brute) / brute_futures)
    # The margin also covers the 1000 inner draws' noise in deciding a future near 0.9.
    assert point.assurance == pytest.approx(brute, abs=4 * spread + 0.03)
    # No new data: the goal is met or not by today's posterior, exactly.
    now = _p_first_better(s1 + 0.5, f1 + 0.5, s2 + 0.5, f2 + 0.5)
    assert plan.probability_best_now["e1"] == pytest.approx(now, abs=0.02)


def test_posterior_today_is_the_beta_posterior_through_the_chain(
    spec: Spec, tmp_path: Path
) -> None:
    # With fixed times APR(p) = p / (11.5 - 9.5 p) rises with C's success p, so
    # today's APR draws have the quantiles of APR at Beta(36.5, 4.5)'s quantiles.
    path = _study(spec, tmp_path, _episodes("e1", [1] * 36 + [0] * 4), _episodes("e2", [1] * 40))
    (first, _) = study_evidence(spec, measure_experiments(spec, path))
    future = tr._imagine(first, 1, 1, np.random.default_rng(1))
    ours = tr._apr_after(first, future, 0, 40000, np.random.default_rng(2))[0]
    for q in (0.025, 0.5, 0.975):
        p = stats.beta.ppf(q, 36.5, 4.5)
        assert np.quantile(ours, q) == pytest.approx(p / (11.5 - 9.5 * p), rel=0.005)


@given(
    per_attempt=st.lists(st.floats(0.1, 10), min_size=2, max_size=12),
    a=st.lists(st.integers(0, 3), min_size=12, max_size=12),
    extra=st.integers(0, 5),
)
@settings(max_examples=25, deadline=None)
def test_prefix_sums_give_the_augmented_spread(
    per_attempt: list[float], a: list[int], extra: int
) -> None:
    # The expanded sum sum_i (T_i - m a_i)^2 from prefix sums equals the one
    # computed directly on the observed episodes plus the first `extra` futures.
    counts = np.array(a[: len(per_attempt)], np.int64)
    counts[0] = max(counts[0], 1)
    t = counts * np.array(per_attempt)
    tally = tr.EpisodeTally({"A": t}, {"A": counts}, {"A": counts})
    evidence = tr.ExperimentEvidence("e", None, "S", "T", {"A": False}, tally, {"A": 1.0}, {})  # type: ignore[arg-type]
    future = tr._imagine(evidence, 3, 5, np.random.default_rng(0))
    picks = np.random.default_rng(0).integers(0, len(t), size=(3, 5))
    draws = tr._time_draws(evidence, future, "A", extra, 20000, np.random.default_rng(5))
    for k in range(3):
        times = np.concatenate([t, t[picks[k, :extra]]])
        attempts = np.concatenate([counts, counts[picks[k, :extra]]]).astype(float)
        mean = times.sum() / attempts.sum()
        sd = np.sqrt(((times - mean * attempts) ** 2).sum()) / attempts.sum()
        if sd < mean / 4:  # else the truncation at a positive time moves the moments
            assert np.mean(draws[k]) == pytest.approx(mean, rel=0.01)
            # The expanded sum cancels: where the true spread is 0 (equal per-attempt
            # times) it leaves about sqrt(eps) * mean, hence the absolute floor.
            assert np.std(draws[k]) == pytest.approx(sd, rel=0.05, abs=1e-6 * mean)
        assert np.all(draws[k] > 0)


def test_a_clear_winner_needs_no_more_trials(spec: Spec, tmp_path: Path) -> None:
    path = _study(spec, tmp_path, _episodes("good", [1] * 30), _episodes("bad", [1, 0] * 15))
    plan = plan_trials(study_evidence(spec, measure_experiments(spec, path)), simulations=40)
    assert plan.extra == 0
    assert plan.points[0].assurance == 1.0 and plan.contenders == ["good"]


def test_more_episodes_raise_the_assurance(spec: Spec, tmp_path: Path) -> None:
    path = _study(
        spec, tmp_path, _episodes("e1", [1] * 9 + [0]), _episodes("e2", [1] * 7 + [0] * 3)
    )
    evidence = study_evidence(spec, measure_experiments(spec, path))
    plan = plan_trials(
        evidence, TrialGoal("p-best", 0.95), assurance=0.6, simulations=100, max_extra=256
    )
    assert plan.extra is not None and plan.extra > 0
    by_extra = {p.extra: p.assurance for p in plan.points}
    assert by_extra[0] < 0.6 <= by_extra[plan.extra]
    # Below the answer every tried size fell short; the answer is the first that met it.
    assert all(a < 0.6 for n, a in by_extra.items() if n < plan.extra)
    assert by_extra[max(by_extra)] > by_extra[min(by_extra)]


def test_half_width_assurance_agrees_with_exact_beta_quantiles(spec: Spec, tmp_path: Path) -> None:
    # e1 (9 of 10 checks passed) is the only uncertain one: e2's 400 passes give
    # it a narrow interval in every future.  With fixed times APR(p) =
    # p / (11.5 - 9.5 p) rises with C's success p, so its interval is APR at
    # the Beta posterior's quantiles: a future with k passes in n is decided
    # exactly.
    path = _study(spec, tmp_path, _episodes("e1", [1] * 9 + [0]), _episodes("e2", [1] * 400))
    evidence = study_evidence(spec, measure_experiments(spec, path))
    plan = plan_trials(
        evidence, TrialGoal("half-width", 0.25), simulations=100, draws=1000, max_extra=128
    )
    assert plan.extra is not None and plan.contenders == ["e1", "e2"]

    def apr(p: np.ndarray) -> np.ndarray:
        return p / (11.5 - 9.5 * p)

    rng = np.random.default_rng(11)
    for point in plan.points:
        n = point.extra
        k = rng.binomial(n, rng.beta(9.5, 1.5, 4000))
        low, mid, high = (apr(stats.beta.ppf(q, 9.5 + k, 1.5 + n - k)) for q in (0.025, 0.5, 0.975))
        exact = float(np.mean((high - low) / 2 / mid <= 0.25))
        spread = np.sqrt(exact * (1 - exact) / 100 + exact * (1 - exact) / 4000)
        assert point.assurance == pytest.approx(exact, abs=4 * spread + 0.04), n


@given(
    names=st.lists(st.text("abc", min_size=1, max_size=3), min_size=1, max_size=4, unique=True),
    extra=st.integers(0, 6),
    seed=st.integers(0, 2**32 - 1),
)
@settings(max_examples=50, deadline=None)
def test_run_sheet_is_a_permutation(names: list[str], extra: int, seed: int) -> None:
    sheet = run_sheet_order(names, extra, seed)
    assert [run for run, _, _ in sheet] == list(range(1, len(names) * extra + 1))
    assert sorted((e, k) for _, e, k in sheet) == sorted(
        (e, k) for e in names for k in range(1, extra + 1)
    )
    assert sheet == run_sheet_order(names, extra, seed)


@pytest.mark.parametrize(
    ("goal", "kwargs", "message"),
    [
        (TrialGoal(), {"assurance": 1.0}, "assurance=1.0 must lie in"),
        (TrialGoal(), {"simulations": 5}, "at least 20 simulations"),
        (TrialGoal(), {"max_extra": 0}, "max_extra=0 must be at least 1"),
    ],
)
def test_bad_planning_options_are_refused(
    spec: Spec, tmp_path: Path, goal: TrialGoal, kwargs: dict[str, float], message: str
) -> None:
    path = _study(spec, tmp_path, _episodes("e1", [1] * 5), _episodes("e2", [1, 0] * 3))
    evidence = study_evidence(spec, measure_experiments(spec, path))
    with pytest.raises(AnalysisError, match=message):
        plan_trials(evidence, goal, **kwargs)  # type: ignore[arg-type]
    with pytest.raises(AnalysisError, match="fewer than 2"):
        plan_trials(evidence[:1], goal)
    with pytest.raises(AnalysisError, match=r"margin=1\.5 must lie"):
        TrialGoal(margin=1.5)


def test_cli_plan_and_run_sheet(spec: Spec, tmp_path: Path) -> None:
    (tmp_path / "spec.yaml").write_text(SPEC)
    _study(spec, tmp_path, _episodes("e1", [1] * 9 + [0]), _episodes("e2", [1] * 7 + [0] * 3))
    args = ["trials", "spec.yaml", "--data", "runs.csv", "--simulations", "40", "--seed", "3"]
    result = run_cli(*args, "--run-sheet", "sheet.csv", "-f", "json", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    document = json.loads(result.stdout)
    extra, contenders = document["extra_episodes"], document["contenders"]
    assert extra > 0 and contenders == ["e1", "e2"]
    rows = (tmp_path / "sheet.csv").read_text().splitlines()
    assert rows[0] == "run,experiment,replicate"
    assert len(rows) - 1 == extra * len(contenders)
    # The sheet numbers replicates on from the ones the file has.
    assert min(int(r.split(",")[2]) for r in rows[1:]) == 11
    text = run_cli(*args, cwd=tmp_path)
    assert f"Plan: {extra} more episodes of each contender" in text.stdout
    again = run_cli(*args, "--run-sheet", "sheet.csv", cwd=tmp_path)
    assert again.returncode != 0 and "--force" in again.stderr
    bad = run_cli("trials", "spec.yaml", "--data", "runs.csv", "--level", "2", cwd=tmp_path)
    assert bad.returncode == 2 and "must lie in (0, 1)" in bad.stderr
    assert "Traceback" not in bad.stderr + again.stderr


def test_a_plan_that_reaches_nothing_says_so_and_writes_no_run_sheet(
    spec: Spec, tmp_path: Path
) -> None:
    """Two equal experiments with --margin given: the hint widens it (it asked to give it)."""
    (tmp_path / "spec.yaml").write_text(SPEC)
    _study(spec, tmp_path, _episodes("e1", [1] * 7 + [0] * 3), _episodes("e2", [1] * 7 + [0] * 3))
    args = ["trials", "spec.yaml", "--data", "runs.csv", "--simulations", "40", "--seed", "3"]
    done = run_cli(*args, "--margin", "0.001", "--max-extra", "4", "--run-sheet", "s.csv",
                   cwd=tmp_path)  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert "the leaders may be equal within 0.1 %: widen --margin" in done.stdout
    assert "give --margin" not in done.stdout
    assert "no run sheet written to s.csv: no plan reaches the goal" in done.stderr
    assert not (tmp_path / "s.csv").exists()
