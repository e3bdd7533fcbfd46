"""APR intervals from finite trials, P(best), and t-tests on constant samples."""

from __future__ import annotations

import csv
import functools
import io
import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from collabassess.analysis.compare import probability_best
from collabassess.data.experiments import Uncertainty, measure_experiments
from collabassess.data.table import CsvText
from collabassess.engine.check import load_spec
from collabassess.engine.evaluate import evaluate_spec
from collabassess.simulate.episodes import rows_to_csv, simulate_episodes
from collabassess.taskspec.spec import Spec
from tests.conftest import run_cli

SPECS = Path(__file__).resolve().parent.parent / "specs"


def _runs(spec, experiments: int, episodes: int, seed: int) -> str:
    rng = np.random.default_rng(seed)
    plan = next(iter(spec.model.task_plans))
    rows = []
    for k in range(experiments):
        rows += simulate_episodes(spec, plan, {}, episodes, rng, experiment=f"e{k}")
    return rows_to_csv(rows, {f"e{k}": {"task_plan": plan} for k in range(experiments)})


def test_intervals_cover_the_true_apr_about_as_often_as_their_level() -> None:
    # The oracle is the truth: experiments simulated from the spec's own information,
    # whose chain APR is known, should hold it inside their 90 % interval ~90 % of the time.
    spec = load_spec(SPECS / "non-collaboration.yaml")
    truth = float(evaluate_spec(spec, [next(iter(spec.model.task_plans))]).plans[0].apr[0])
    study = measure_experiments(
        spec, CsvText("sim.csv", _runs(spec, 300, 25, 7)), uncertainty=Uncertainty(0.9, 400, 11)
    )
    inside = [e.apr_ci[0] <= truth <= e.apr_ci[1] for e in study.experiments]
    coverage = float(np.mean(inside))
    assert 0.85 <= coverage <= 0.95, coverage  # 300 experiments: +-0.05 is 3 standard errors
    widths = [e.apr_ci[1] - e.apr_ci[0] for e in study.experiments]
    wider = measure_experiments(
        spec, CsvText("sim.csv", _runs(spec, 300, 25, 7)), uncertainty=Uncertainty(0.99, 400, 11)
    )
    assert np.median([e.apr_ci[1] - e.apr_ci[0] for e in wider.experiments]) > np.median(widths)


def test_draws_are_reproducible_and_per_experiment() -> None:
    spec = load_spec(SPECS / "non-collaboration.yaml")
    text = _runs(spec, 3, 20, 3)
    one = measure_experiments(spec, CsvText("a.csv", text), uncertainty=Uncertainty(seed=5))
    two = measure_experiments(spec, CsvText("a.csv", text), uncertainty=Uncertainty(seed=5))
    for a, b in zip(one.experiments, two.experiments, strict=True):
        np.testing.assert_array_equal(a.apr_draws, b.apr_draws)
        assert len(a.apr_draws) == 2000 and a.ci_level == 0.95
    # An experiment's draws do not depend on which other experiments are in the file.
    alone = measure_experiments(
        spec,
        CsvText("b.csv", "\n".join(line for line in text.splitlines() if ",e1," not in line)),
        uncertainty=Uncertainty(seed=5),
    )
    np.testing.assert_array_equal(alone.experiments[0].apr_draws, one.experiments[0].apr_draws)
    other_seed = measure_experiments(spec, CsvText("a.csv", text), uncertainty=Uncertainty(seed=6))
    assert not np.array_equal(other_seed.experiments[0].apr_draws, one.experiments[0].apr_draws)


def test_probability_best_counts_the_draws() -> None:
    draws = {"a": np.array([3.0, 1.0, 2.0, 5.0]), "b": np.array([1.0, 2.0, 2.0, 4.0])}
    assert probability_best(draws) == {"a": 0.625, "b": 0.375}  # the tie in draw 3 is split


def test_cli_intervals_draws_and_compare_p_best(tmp_path: Path) -> None:
    spec = str(SPECS / "pih.yaml")
    runs = tmp_path / "runs.csv"
    assert (
        run_cli(
            "simulate", "pih", "--replicates", "10", "-o", str(tmp_path / "sim"), "--no-plots", "-q"
        ).returncode
        == 0
    )
    runs.write_text((tmp_path / "sim" / "runs.csv").read_text())
    results, draws = tmp_path / "results.csv", tmp_path / "draws.csv"
    done = run_cli(
        "evaluate",
        spec,
        "--data",
        str(runs),
        "-f",
        "csv",
        "-o",
        str(results),
        "--save-draws",
        str(draws),
        "--ci-level",
        "0.9",
        "--draws",
        "500",
        "-q",
    )
    assert done.returncode == 0, done.stderr
    table = list(csv.DictReader(io.StringIO(results.read_text())))
    samples = list(csv.DictReader(io.StringIO(draws.read_text())))
    assert len(samples) == 500 and set(samples[0]) == {"draw"} | {r["experiment"] for r in table}
    for row in table:
        column = np.array([float(s[row["experiment"]]) for s in samples])
        low, high = np.quantile(column, [(1 - 0.9) / 2, (1 + 0.9) / 2])
        assert float(row["apr_low"]) == low and float(row["apr_high"]) == high
    document = json.loads(
        run_cli("evaluate", spec, "--data", str(runs), "-f", "json", "--draws", "500").stdout
    )
    assert all(len(e["apr_ci"]) == 2 and e["ci_level"] == 0.95 for e in document["results"])
    compared = json.loads(
        run_cli(
            "compare", str(results), "--by", "task_plan", "--draws-file", str(draws), "-f", "json"
        ).stdout
    )
    assert sum(compared["probability_best"].values()) == pytest.approx(1.0)
    assert sum(compared["row_probability_best"].values()) == pytest.approx(1.0)
    plans = {r["task_plan"] for r in table}
    best_of = {
        p: np.max(
            [[float(s[r["experiment"]]) for s in samples] for r in table if r["task_plan"] == p],
            axis=0,
        )
        for p in plans
    }
    expected = probability_best(best_of)
    assert compared["probability_best"] == pytest.approx(expected, abs=1e-12)
    assert "of the draws" in compared["winner"] and "95 % level" in compared["winner"]
    assert compared["group_value"] == "best"
    # --group-value mean: a plan's value in a draw is its experiments' mean, counted here
    # by hand, draw by draw, with ties split.
    by_mean = json.loads(
        run_cli(
            "compare",
            str(results),
            "--by",
            "task_plan",
            "--draws-file",
            str(draws),
            "-f",
            "json",
            "--group-value",
            "mean",
        ).stdout
    )
    means = {
        p: [
            sum(float(s[r["experiment"]]) for r in table if r["task_plan"] == p)
            / sum(1 for r in table if r["task_plan"] == p)
            for s in samples
        ]
        for p in plans
    }
    wins = dict.fromkeys(plans, 0.0)
    for k in range(len(samples)):
        top = max(means[p][k] for p in plans)
        leaders = [p for p in plans if means[p][k] == top]
        for p in leaders:
            wins[p] += 1 / len(leaders) / len(samples)
    assert by_mean["probability_best"] == pytest.approx(wins, abs=1e-12)
    assert by_mean["group_value"] == "mean" and "has the best mean apr" in by_mean["winner"]
    alone = run_cli("compare", str(results), "--by", "task_plan", "--group-value", "mean")
    assert alone.returncode == 2 and "--group-value is for the draws" in alone.stderr
    for args, message in (
        (["--ci-level", "0.9"], "(--ci-level also sets the intervals of --input-draws)"),
        (["--data", str(runs), "--draws", "10"], "--draws must be at least 100"),
        (["--data", str(runs), "--ci-level", "1"], "--ci-level must lie in (0, 1)"),
        (["--data", str(runs), "--ci-level", "95"], "(a percentage? 95 % is 0.95)"),
    ):
        refused = run_cli("evaluate", spec, *args)
        assert refused.returncode == 2 and message in refused.stderr


def test_constant_samples_are_never_called_consistent(tmp_path: Path) -> None:
    from collabassess.analysis.ttest import CONSTANT_DIFFERENT, CONSTANT_EQUAL, SAME, two_sample

    equal = two_sample(np.full(4, 2.0), np.full(5, 2.0))
    assert equal.verdict == CONSTANT_EQUAL and np.isnan(equal.p) and equal.verdict != SAME
    assert two_sample(np.full(4, 2.0), np.full(5, 3.0)).verdict == CONSTANT_DIFFERENT
    path = tmp_path / "t.csv"
    path.write_text("group,time\n" + "".join(f"{g},{v}\n" for g in "ab" for v in (1.5,) * 4))
    shown = run_cli(
        "ttest",
        str(path),
        "--response",
        "time",
        "--group",
        "group",
        "--a",
        "a",
        "--b",
        "b",
        "-f",
        "json",
    )
    document = json.loads(shown.stdout)
    assert document["verdict"].startswith("undefined: both samples are constant")
    assert document["p"] is None and document["significant"] is False


#: One lane with three checks, for episode data drawn at random.
_CHECKS_SPEC = {
    "version": 1,
    "task": {"name": "three-checks"},
    "agents": {"R": {"type": "robot", "manipulators": ["arm"]}},
    "actions": {
        "S": {"kind": "setup", "time": 0.5},
        "T": {"kind": "troubleshooting", "time": 5.0},
        "A1": {"time": 1.0},
        "D1": {"time": 0.8, "success": 0.9, "detection": True},
        "A2": {"time": 2.0},
        "D2": {"time": 0.6, "success": 0.95, "detection": True},
        "D3": {"time": 0.7, "success": 0.9, "detection": True},
        "A3": {"time": 1.5},
    },
    "task_plans": {"P": {"agent": "R", "sequence": ["A1", "D1", "A2", "D2", "D3", "A3"]}},
}
_LANE = ("A1", "D1", "A2", "D2", "D3", "A3")
_CHECK_POSITIONS = (1, 3, 4)


@functools.cache
def _checks_spec() -> Spec:
    from collabassess.api import from_dict

    return from_dict(_CHECKS_SPEC)


def _episode_rows(episodes: list[tuple[int | None, list[float]]]) -> str:
    """The long CSV of episodes given as (index of the check that failed or None, times)."""
    from collabassess.simulate.episodes import EpisodeRow

    rows = [EpisodeRow("e", 1, "S", 0.5, 1)]
    for replicate, (failed, times) in enumerate(episodes, start=1):
        stop = _CHECK_POSITIONS[failed] if failed is not None else len(_LANE) - 1
        for position, action in enumerate(_LANE[: stop + 1]):
            ok = failed is None or position != stop
            rows.append(EpisodeRow("e", replicate, action, times[position], int(ok)))
        if failed is not None:
            rows += [EpisodeRow("e", replicate, "T", times[-2], 1)]
            rows += [EpisodeRow("e", replicate, "S", times[-1], 1)]
    return rows_to_csv(rows)


_TIMES = st.one_of(st.sampled_from([0.5, 1.0, 2.0]), st.floats(0.05, 10.0))
_EPISODE = st.tuples(
    st.one_of(st.none(), st.integers(0, len(_CHECK_POSITIONS) - 1)),
    st.lists(_TIMES, min_size=len(_LANE) + 2, max_size=len(_LANE) + 2),
)


@settings(max_examples=80, deadline=None)
@given(
    episodes=st.lists(_EPISODE, min_size=1, max_size=12),
    level=st.sampled_from([0.5, 0.9, 0.95, 0.99]),
    seed=st.integers(0, 2**16),
)
def test_every_estimate_lies_inside_its_own_interval(
    episodes: list[tuple[int | None, list[float]]], level: float, seed: int
) -> None:
    study = measure_experiments(
        _checks_spec(),
        CsvText("runs.csv", _episode_rows(episodes)),
        uncertainty=Uncertainty(level, 200, seed),
    )
    (e,) = study.experiments
    assert e.apr_ci is not None and e.apr_ci[0] <= e.apr <= e.apr_ci[1], (e.apr, e.apr_ci)


#: The grid of the coverage study: episodes per experiment and every check's success rate.
COVERAGE_EPISODES = (5, 10, 20, 50)
COVERAGE_SUCCESS = (0.8, 0.9, 0.95, 1.0)
COVERAGE_LEVELS = (0.9, 0.95)


def _coverage_spec(success: float) -> Spec:
    """The three-check plan with every check at ``success`` and times of cv 0.1."""
    from collabassess.api import from_dict

    data = json.loads(json.dumps(_CHECKS_SPEC))
    for action in data["actions"].values():
        action["time_sd"] = 0.1 * action["time"]
        if action.get("detection"):
            action["success"] = success
    return from_dict(data)


def coverage_cell(episodes: int, success: float, experiments: int, seed: int) -> list[float]:
    """The share of intervals at each of COVERAGE_LEVELS that hold the true APR.

    ``experiments`` experiments of ``episodes`` episodes are simulated from the
    three-check plan (every check at ``success``, times gamma distributed with
    cv 0.1 around their means); the truth is the chain's APR of that information.
    """
    from collabassess.engine.uncertainty import percentile_interval
    from collabassess.simulate.episodes import simulate_episodes

    spec = _coverage_spec(success)
    truth = float(evaluate_spec(spec, ["P"]).plans[0].apr[0])
    rng = np.random.default_rng([seed, episodes, round(1000 * success)])
    rows = []
    for k in range(experiments):
        rows += simulate_episodes(spec, "P", {}, episodes, rng, experiment=f"e{k}")
    study = measure_experiments(
        spec, CsvText("sim.csv", rows_to_csv(rows)), uncertainty=Uncertainty(0.95, 1000, seed)
    )
    shares = []
    for level in COVERAGE_LEVELS:
        intervals = [percentile_interval(e.apr_draws, level) for e in study.experiments]
        shares.append(float(np.mean([low <= truth <= high for low, high in intervals])))
    return shares


def _documented_coverage() -> dict[tuple[int, float], list[float]]:
    """The coverage table of docs/cross-analysis.md: (episodes, success) -> [90 %, 95 %]."""
    text = (Path(__file__).resolve().parents[1] / "docs" / "cross-analysis.md").read_text()
    table = {}
    for line in text.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 4 and cells[0].isdigit():
            table[(int(cells[0]), float(cells[1]))] = [float(cells[2]), float(cells[3])]
    return table


@pytest.mark.slow
def test_coverage_of_the_nominal_levels_is_as_documented() -> None:
    # 200 experiments per cell from a fixed seed: the docs' table is reproduced exactly, and
    # where the docs say the interval reaches its level (10 or more episodes, checks failing
    # often enough to be seen) it does so within 3 standard errors.
    documented = _documented_coverage()
    assert set(documented) == {(n, p) for n in COVERAGE_EPISODES for p in COVERAGE_SUCCESS}
    for (episodes, success), shares in documented.items():
        measured = coverage_cell(episodes, success, 200, 2026)
        assert measured == pytest.approx(shares, abs=1e-9), (episodes, success, measured)
        if episodes >= 10 and success <= 0.9:
            for level, share in zip(COVERAGE_LEVELS, measured, strict=True):
                assert share >= level - 3 * math.sqrt(level * (1 - level) / 200), (
                    episodes,
                    success,
                    level,
                    share,
                )
