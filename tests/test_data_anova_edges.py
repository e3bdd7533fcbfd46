"""Edges of the data path's per-episode tally and of the contrast ANOVA, by hand."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pytest

from collabassess.analysis.anova import factorial_anova
from collabassess.data.experiments import Uncertainty, _Tally, measure_experiments
from collabassess.engine.check import load_spec
from collabassess.engine.concurrent import EvaluationOptions
from collabassess.exception import AnalysisError
from tests.conftest import SPECS

# --- the per-episode tally behind the bootstrap ------------------------------------


def test_the_tally_keeps_each_episode_apart() -> None:
    """Two episodes: C tried once in each (ok, failed), D only in the first."""
    tally = _Tally()
    tally.per_episode.append({})
    tally.count("C", 0.5, True)
    tally.count("D", 0.25, True)
    tally.count("C", 0.25, False)  # a second attempt in the same episode
    tally.per_episode.append({})
    tally.count("C", 0.75, False)
    episodes = tally.episode_tally()
    assert episodes.episodes == 2
    assert episodes.time_sums["C"].tolist() == [0.75, 0.75]
    assert episodes.attempts["C"].tolist() == [2, 1]
    assert episodes.successes["C"].tolist() == [1, 0]
    assert episodes.time_sums["D"].tolist() == [0.25, 0.0]
    assert episodes.attempts["D"].tolist() == [1, 0]
    assert episodes.successes["D"].tolist() == [1, 0]
    assert episodes.time_sums["C"].dtype == np.float64
    assert episodes.attempts["C"].dtype == np.int64 and episodes.successes["D"].dtype == np.int64
    assert (tally.sums, tally.attempts, tally.successes) == (
        {"C": 1.5, "D": 0.25},
        {"C": 3, "D": 1},
        {"C": 1, "D": 1},
    )


def _identical_episodes(path: Path, episodes: int) -> Path:
    """Figure 3.4's dual-arm plan, every episode the same and every check passing."""
    times = {"A1": 1.0, "A2": 2.0, "A3": 1.5, "A4": 3.0, "A5": 0.8}
    times |= {"A6": 1.1, "A7": 1.3, "A8": 0.7, "A9": 1.4, "A10": 0.9}
    rows = ["experiment,replicate,action,time,success,task_plan"]
    rows += ["e1,1,A0,1.0,1,R2"]
    for rep in range(1, episodes + 1):
        rows += [f"e1,{rep},{a},{t},1,R2" for a, t in times.items()]
    path.write_text("\n".join(rows) + "\n")
    return path


def test_bootstrap_draws_follow_the_chosen_semantics(tmp_path: Path) -> None:
    """Identical episodes: every resample of them is the same data, so every draw is the
    point APR of the semantics asked for (to rounding), and the two semantics' values
    lie 10 % or more apart here."""
    spec = load_spec(SPECS / "rrc-internal.yaml")
    path = _identical_episodes(tmp_path / "runs.csv", 50)
    chosen = Uncertainty(level=0.9, draws=200, seed=3)
    (thesis,) = measure_experiments(spec, path, uncertainty=chosen).experiments
    # Identical episodes measure every cv as 0 (refused): fix them at the spec's 1.
    options = EvaluationOptions(semantics="concurrent", cv=1.0)
    (concurrent,) = measure_experiments(spec, path, options=options, uncertainty=chosen).experiments
    assert thesis.apr > 1.1 * concurrent.apr  # E[max] > max E for the parallel arms
    for result in (thesis, concurrent):
        np.testing.assert_allclose(result.apr_draws, result.apr, rtol=1e-12)
        assert result.apr_ci is not None
        assert result.apr_ci[0] <= result.apr <= result.apr_ci[1], result.semantics


# --- contrast ANOVA edges ----------------------------------------------------------

LEVELS_2X2 = np.array(list(itertools.product([False, True], repeat=2)) * 2)


def test_the_all_on_cell_missing_is_an_incomplete_design() -> None:
    levels = np.array([c for c in LEVELS_2X2.tolist() if c != [True, True]])
    with pytest.raises(AnalysisError, match="no run has A=on, B=on"):
        factorial_anova(np.arange(len(levels), dtype=float), levels, ["A", "B"])


def test_near_zero_error_counts_as_zero_relative_to_the_total() -> None:
    """Replicates 1e-4 apart around effects of 1000: SS_E / SS_total ~ 1e-14 <= 1e-12."""
    base = np.where(LEVELS_2X2[:, 0], 2000.0, 1000.0)
    y = base + np.array([0, 0, 0, 0, 1e-4, -1e-4, 1e-4, -1e-4])
    result = factorial_anova(y, LEVELS_2X2, ["A", "B"])
    assert 0 < result.error.sum_sq < 1e-12 * result.total.sum_sq
    assert any("error sum of squares is zero" in note for note in result.notes)
    assert all(t.F is None and t.p is None for t in result.terms)


def test_constant_response_and_zero_means() -> None:
    """y = 5 everywhere: no variation, shares 0; y = 0 where A is off: no % change."""
    flat = factorial_anova(np.full(8, 5.0), LEVELS_2X2, ["A", "B"])
    assert flat.total.sum_sq == 0.0
    assert [t.percent_contribution for t in flat.terms] == [0.0, 0.0, 0.0]
    assert [t.percent_change for t in flat.terms] == [0.0, 0.0, 0.0]
    zero_off = factorial_anova(np.where(LEVELS_2X2[:, 0], 4.0, 0.0), LEVELS_2X2, ["A", "B"])
    a = zero_off.terms[0]
    assert (a.mean_on, a.mean_off, a.percent_change) == (4.0, 0.0, None)
    assert a.percent_contribution == pytest.approx(100.0)
    one_off = factorial_anova(np.where(LEVELS_2X2[:, 0], 3.0, 1.0), LEVELS_2X2, ["A", "B"])
    assert one_off.terms[0].percent_change == pytest.approx(200.0)


def test_a_p_value_equal_to_alpha_is_significant_in_the_table() -> None:
    y = np.array([28, 25, 36, 32, 18, 19, 31, 30], float)
    levels = np.array([(0, 0), (0, 0), (1, 0), (1, 0), (0, 1), (0, 1), (1, 1), (1, 1)], bool)
    first = factorial_anova(y, levels, ["A", "B"])
    p_b = first.terms[1].p
    again = factorial_anova(y, levels, ["A", "B"], alpha=p_b)
    assert again.terms[1].significant is True
    assert (
        factorial_anova(y, levels, ["A", "B"], alpha=p_b * (1 - 1e-9)).terms[1].significant is False
    )


def test_the_rounding_said_is_carried() -> None:
    y = np.array([28, 25, 36, 32, 18, 19, 31, 30], float)
    levels = np.array([(0, 0), (0, 0), (1, 0), (1, 0), (0, 1), (0, 1), (1, 1), (1, 1)], bool)
    assert factorial_anova(y, levels, ["A", "B"], rounded_to=3).rounded_to == 3
    # Within-cell squares: 4.5 + 8 + 0.5 + 0.5 = 13.5 on 4 df.
    assert math.isclose(factorial_anova(y, levels, ["A", "B"]).error.mean_sq, 13.5 / 4)


def test_one_run_per_level_of_one_factor_is_refused_not_printed_empty(tmp_path: Path) -> None:
    """2 runs of a 2^1 design: the one effect is all the variation (1 df), so no term is
    left to test and no error to test it with; Lenth's method needs several effects."""
    from collabassess.exception import AnalysisError
    from tests.conftest import run_cli

    y, levels = np.array([0.0666, 0.0622]), np.array([[False], [True]])
    with pytest.raises(AnalysisError, match="leaves nothing to test"):
        factorial_anova(y, levels, ["JIG"])
    table = factorial_anova(
        np.array([1.0, 2.0, 1.5, 2.5]), np.array([[0], [1], [0], [1]], bool), ["JIG"]
    )
    assert [t.term for t in table.terms] == ["JIG"] and table.error.df == 2  # replicated: tested
    csv = tmp_path / "results.csv"
    csv.write_text("experiment,JIG,apr\nE1,off,0.0666\nE2,on,0.0622\n")
    done = run_cli("anova", str(csv), "--factors", "JIG", "--response", "apr")
    assert done.returncode == 2 and "replicate the runs (two or more per level)" in done.stderr
