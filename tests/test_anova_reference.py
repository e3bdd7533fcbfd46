"""ANOVA and Tukey against published outputs, on data typed in from the published tables.

Sources (the data in tests/fixtures/anova/, the expected numbers as printed there):
- battery.csv: Montgomery, Design and Analysis of Experiments, 8th ed., Example 5.1
  (battery life, material 1/2/3 x temperature 15/70/125 F, 4 replicates), its ANOVA
  table and the Tukey comparison of the materials at 70 F with the full model's MS_E.
- warpbreaks.csv, toothgrowth.csv, plantgrowth.csv: R's datasets; the numbers are R's
  printed ``summary(aov(...))`` and ``TukeyHSD(...)`` (warpbreaks: the example on R's
  ``TukeyHSD`` help page, ``aov(breaks ~ wool + tension)``).
- npk.csv: R's MASS ``npk`` and the ``aov(yield ~ block + N*P*K)`` table of its help page.
- kidney.csv: the kidney data of statsmodels' own ANOVA tests, whose R values (``lm``,
  ``anova`` and ``car::Anova`` on log(Days + 1), the first three rows dropped) they record.
"""

from __future__ import annotations

import csv
import dataclasses
import itertools
import math
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from collabassess.analysis.design import code_design
from collabassess.analysis.from_csv import anova_table
from collabassess.analysis.linear_anova import least_squares_anova
from collabassess.exception import AnalysisError
from collabassess.report.analysis import anova_text
from collabassess.results import AnovaResult
from tests.conftest import run_cli

FIXTURES = Path(__file__).parent / "fixtures" / "anova"


def _one(result: AnovaResult | dict[str, AnovaResult]) -> AnovaResult:
    assert isinstance(result, AnovaResult)
    return result


def _terms(result: AnovaResult) -> dict[str, object]:
    return {t.term: t for t in result.terms}


def _pairs(result: AnovaResult, factor: str, **within: str) -> dict[tuple[str, str], dict]:
    return {(p.a, p.b): p for p in result.posthoc if p.factor == factor and p.within == within}


def _battery_anova(**options: Any) -> Any:
    """Montgomery's Example 5.1: life by material and temperature, with ``options``."""
    return anova_table(FIXTURES / "battery.csv", "life", ["material", "temperature"], **options)


def _battery(tmp_path: Path, material: str = "{}", temperature: str = "{}") -> Path:
    """Example 5.1's data, the levels spelled as asked (M{} for words, say)."""
    rows = list(csv.reader((FIXTURES / "battery.csv").open()))
    path = tmp_path / "battery.csv"
    path.write_text(
        "\n".join(
            [",".join(rows[0])]
            + [f"{material.format(m)},{temperature.format(t)},{y}" for m, t, y in rows[1:]]
        )
        + "\n"
    )
    return path


# --- Montgomery Example 5.1, numeric levels ------------------------------------------


def test_montgomery_5_1_with_numeric_levels_reads_both_factors_as_categorical() -> None:
    result = _one(_battery_anova(posthoc="tukey"))
    terms = _terms(result)
    printed = {  # df, SS, MS, F0 and P as Table 5.5 prints them
        "material": (2, 10683.72, 5341.86, 7.91, 0.0020),
        "temperature": (2, 39118.72, 19559.36, 28.97, None),
        "material:temperature": (4, 9613.78, 2403.44, 3.56, 0.0186),
    }
    for term, (df, ss, ms, f, p) in printed.items():
        row = terms[term]
        assert (row.df, round(row.sum_sq, 2), round(row.mean_sq, 2), round(row.F, 2)) == (
            df, ss, ms, f,
        )  # fmt: skip
        assert p is None or round(row.p, 4) == p
    assert terms["temperature"].p < 0.0001
    assert result.error.df == 27 and round(result.error.sum_sq, 2) == 18230.75
    assert round(result.error.mean_sq, 2) == 675.21 and result.centre_points == 0
    assert round(result.total.sum_sq, 2) == 77646.97 and result.curvature is None
    assert result.coding["temperature"].kind == "categorical"
    assert result.coding["temperature"].levels == ["15", "70", "125"]
    assert result.coding["material"].levels == ["1", "2", "3"]
    assert any("temperature categorical, 3 levels" in n for n in result.notes)
    assert not any("centre point" in n for n in result.notes)
    # F critical per df pair, as the F table prints them: F(0.05; 2, 27) = 3.35, (4, 27) = 2.73
    assert [round(t.f_critical, 2) for t in result.terms] == [3.35, 3.35, 2.73]
    text = anova_text(result)
    assert "F(0.05; 2, 27) = 3.3541; F(0.05; 4, 27) = 2.7278" in text
    assert "F(0.05; 1, 27)" not in text


def test_montgomery_5_1_tukey_at_70_degrees_uses_the_full_models_error() -> None:
    """Montgomery compares the materials at 70 F: T = q(0.05; 3, 27) sqrt(MS_E / 4) with the
    full model's MS_E = 675.21 (he reads q = 3.50 from a table, T = 45.47); the means are
    57.25, 119.75, 145.75, so 3 vs 1 (88.50) and 2 vs 1 (62.50) differ, 3 vs 2 (26.00) not."""
    from scipy.stats import studentized_range

    result = _one(_battery_anova(posthoc="tukey"))
    at_70 = _pairs(result, "material", temperature="70")
    pairs = [("1", "2"), ("1", "3"), ("2", "3")]
    assert [round(at_70[k].mean_difference, 2) for k in pairs] == [62.50, 88.50, 26.00]
    assert [at_70[k].differs for k in pairs] == [True, True, False]
    half_width = at_70[("1", "2")].ci[1] - at_70[("1", "2")].mean_difference
    q = float(studentized_range.ppf(0.95, 3, 27))
    assert half_width == pytest.approx(q * math.sqrt(675.2130 / 4), rel=1e-5)
    assert abs(half_width - 45.47) < 0.1  # the printed T, from a q read off a table
    assert at_70[("1", "2")].se == pytest.approx(math.sqrt(675.2130 * (1 / 4 + 1 / 4)), 1e-5)
    assert {p.df_error for p in result.posthoc} == {27}


def test_montgomery_5_1_tukey_matches_statsmodels_on_the_models_error() -> None:
    """The oracle: statsmodels' Tukey-Kramer with the pooled variance and df given."""
    from statsmodels.sandbox.stats.multicomp import tukeyhsd

    result = _one(_battery_anova(posthoc="tukey"))
    ms_error = result.error.mean_sq
    for factor in ("material", "temperature"):
        means = list(result.level_means[factor].values())
        # df split over the groups so that statsmodels' df_total is the model's 27.
        oracle = tukeyhsd(means, np.full(3, 12), ms_error, df=np.full(3, 9.0), alpha=0.05)
        ours = list(_pairs(result, factor).values())
        assert [p.mean_difference for p in ours] == pytest.approx(oracle[2], abs=1e-12)
        assert [v for p in ours for v in p.ci] == pytest.approx(
            oracle[4].ravel().tolist(), abs=1e-9
        )
        assert [p.p_adjusted for p in ours] == pytest.approx(oracle[8], abs=1e-4)


@pytest.mark.parametrize(("material", "temperature"), [("M{}", "{}"), ("{}", "T{}")])
def test_words_beside_equally_spaced_numbers_change_nothing(
    tmp_path: Path, material: str, temperature: str
) -> None:
    """The issue's case: a word-valued factor next to 15/70/125 made 70 a 'centre point'."""
    path = _battery(tmp_path, material, temperature)
    result = _one(anova_table(path, "life", ["material", "temperature"], posthoc="tukey"))
    assert round(_terms(result)["material:temperature"].sum_sq, 2) == 9613.78
    assert round(_terms(result)["material:temperature"].p, 3) == 0.019
    assert result.centre_points == 0 and result.curvature is None and result.lack_of_fit is None
    levels = result.coding["temperature"].levels
    assert levels == [temperature.format(t) for t in ("15", "70", "125")]
    assert len(_pairs(result, "temperature")) == 3 and len(_pairs(result, "material")) == 3


def test_continuous_temperature_is_one_linear_column(tmp_path: Path) -> None:
    """--continuous temperature: SS from least squares with x = (t - 70) / 55, by hand."""
    result = _one(_battery_anova(continuous=["temperature"], ss_type=1))
    rows = list(csv.DictReader((FIXTURES / "battery.csv").open()))
    y = np.array([float(r["life"]) for r in rows])
    x = (np.array([float(r["temperature"]) for r in rows]) - 70) / 55
    m = np.array([[r["material"] == "1", r["material"] == "2"] for r in rows], float)
    m -= np.array([[r["material"] == "3"] * 2 for r in rows], float)
    one = np.ones((len(y), 1))
    rss = [
        float(np.linalg.lstsq(X, y, rcond=None)[1][0])
        for X in (one, np.hstack([one, m]), np.hstack([one, m, x[:, None]]))
    ]
    assert _terms(result)["temperature"].df == 1
    assert _terms(result)["temperature"].sum_sq == pytest.approx(rss[1] - rss[2], rel=1e-10)
    assert result.coding["temperature"].kind == "continuous"
    assert result.coding["temperature"].midpoint == 70.0
    assert result.coding["temperature"].half_range == 55.0
    assert result.lack_of_fit is not None and result.lack_of_fit.df == 3


def test_cells_carry_the_means_and_fitted_values() -> None:
    """Table 5.4's cell totals (539, 229, 230; 623, 479, 198; 576, 583, 342) over 4 runs."""
    result = _one(_battery_anova())
    totals = [539, 229, 230, 623, 479, 198, 576, 583, 342]
    assert [c.levels for c in result.cells[:3]] == [
        {"material": "1", "temperature": t} for t in ("15", "70", "125")
    ]
    assert [c.mean * c.n for c in result.cells] == pytest.approx(totals, abs=1e-9)
    assert [c.fitted for c in result.cells] == pytest.approx(
        [c.mean for c in result.cells], abs=1e-9
    )  # the full model fits each cell's mean


# --- R's examples ---------------------------------------------------------------------


def test_warpbreaks_tukey_uses_the_additive_models_error() -> None:
    """R: TukeyHSD(aov(breaks ~ wool + tension), "tension", ordered = TRUE):
    M-H 4.722222 [-4.6311985, 14.07564] 0.4474210; L-H 14.722222 [5.3688015, 24.07564]
    0.0011218; L-M 10.000000 [0.6465793, 19.35342] 0.0336262; Residuals 50 df, MS 134.96."""
    result = _one(
        anova_table(
            FIXTURES / "warpbreaks.csv",
            "breaks",
            ["wool", "tension"],
            terms="wool,tension",
            posthoc="tukey",
        )
    )
    assert result.error.df == 50 and round(result.error.mean_sq, 2) == 134.96
    tension = _pairs(result, "tension")
    assert list(tension) == [("L", "M"), ("L", "H"), ("M", "H")]  # the data's order
    printed = {
        ("M", "H"): (4.722222, -4.6311985, 14.07564, 0.4474210),
        ("L", "H"): (14.722222, 5.3688015, 24.07564, 0.0011218),
        ("L", "M"): (10.000000, 0.6465793, 19.35342, 0.0336262),
    }
    for (hi, lo), (diff, low, high, p) in printed.items():
        ours = tension[(hi, lo)] if (hi, lo) in tension else tension[(lo, hi)]
        sign = 1 if (hi, lo) not in tension else -1  # ours is mean(b) - mean(a)
        assert sign * ours.mean_difference == pytest.approx(diff, abs=5e-7)
        assert sorted(sign * v for v in ours.ci) == pytest.approx([low, high], abs=5e-6)
        assert ours.p_adjusted == pytest.approx(p, abs=5e-7)
    wool = _pairs(result, "wool")[("A", "B")]  # R: B-A -5.777778 [-12.12841, 0.5728505]
    assert wool.ci == pytest.approx([-12.12841, 0.5728505], abs=5e-6)


def test_toothgrowth_supp_times_dose() -> None:
    """R: summary(aov(len ~ supp * factor(dose))): supp 205.4 F 15.572 p 0.000231, dose
    2426.4 F 92.000, supp:dose 108.3 F 4.107 p 0.021860, Residuals 54 712.1 (13.2);
    TukeyHSD dose: 1-0.5 9.130 [6.362488, 11.897512], 2-0.5 15.495 [12.727488, 18.262512],
    2-1 6.365 [3.597488, 9.132512] p 2.7e-06; supp VC-OJ -3.7 [-5.579828, -1.820172]."""
    result = _one(
        anova_table(FIXTURES / "toothgrowth.csv", "len", ["supp", "dose"], posthoc="tukey")
    )
    terms = _terms(result)
    # R prints 205.4 for 205.35 (its last digit rounds the binary value, just above).
    assert [terms[t].sum_sq for t in ("supp", "dose", "supp:dose")] == pytest.approx(
        [205.4, 2426.4, 108.3], abs=0.05 + 1e-9
    )
    assert [round(terms[t].F, 3) for t in ("supp", "dose", "supp:dose")] == [15.572, 92.0, 4.107]
    assert round(terms["supp"].p, 6) == 0.000231 and round(terms["supp:dose"].p, 6) == 0.021860
    assert result.error.df == 54 and round(result.error.sum_sq, 1) == 712.1
    assert result.coding["dose"].kind == "categorical"  # 1 is not the midpoint of 0.5, 2
    dose = _pairs(result, "dose")
    for pair, (diff, low, high) in {
        ("0.5", "1"): (9.130, 6.362488, 11.897512),
        ("0.5", "2"): (15.495, 12.727488, 18.262512),
        ("1", "2"): (6.365, 3.597488, 9.132512),
    }.items():
        assert dose[pair].mean_difference == pytest.approx(diff, abs=5e-4)
        assert dose[pair].ci == pytest.approx([low, high], abs=5e-7)
    assert f"{dose[('1', '2')].p_adjusted:.1e}" == "2.7e-06"
    assert _pairs(result, "supp")[("OJ", "VC")].ci == pytest.approx(
        [-5.579828, -1.820172], abs=5e-7
    )


def test_plantgrowth_one_way() -> None:
    """R: summary(aov(weight ~ group)): group 2 3.766 1.8832 F 4.846 p 0.0159, Residuals 27
    10.492 0.3886; TukeyHSD: trt1-ctrl -0.371 [-1.0622161, 0.3202161] 0.3908711,
    trt2-ctrl 0.494 [-0.1972161, 1.1852161] 0.1979960, trt2-trt1 0.865 [0.1737839,
    1.5562161] 0.0120064."""
    result = _one(anova_table(FIXTURES / "plantgrowth.csv", "weight", ["group"], posthoc="tukey"))
    (group,) = result.terms
    assert (group.df, round(group.sum_sq, 3), round(group.mean_sq, 4)) == (2, 3.766, 1.8832)
    assert (round(group.F, 3), round(group.p, 4)) == (4.846, 0.0159)
    assert result.error.df == 27 and round(result.error.mean_sq, 4) == 0.3886
    printed = {
        ("ctrl", "trt1"): (-0.371, -1.0622161, 0.3202161, 0.3908711),
        ("ctrl", "trt2"): (0.494, -0.1972161, 1.1852161, 0.1979960),
        ("trt1", "trt2"): (0.865, 0.1737839, 1.5562161, 0.0120064),
    }
    pairs = _pairs(result, "group")
    assert list(pairs) == list(printed)
    for pair, (diff, low, high, p) in printed.items():
        assert pairs[pair].mean_difference == pytest.approx(diff, abs=1e-12)
        assert pairs[pair].ci == pytest.approx([low, high], abs=5e-8)
        assert pairs[pair].p_adjusted == pytest.approx(p, abs=5e-8)


def test_npk_blocks_confound_npk_and_lenth_stays_out() -> None:
    """R (MASS npk help page): block 5 343.3 68.66 F 4.447 p 0.01594; N 189.3 12.259
    0.00437; P 8.4 0.544 0.47490; K 95.2 6.166 0.02880; N:P 21.3 1.378 0.26317; N:K 33.1
    2.146 0.16865; P:K 0.5 0.031 0.86275; Residuals 12 185.3 15.44; N:P:K not estimable."""
    result = _one(anova_table(FIXTURES / "npk.csv", "yield", ["N", "P", "K"], block="block"))
    assert result.confounded == ["N:P:K"]
    assert result.block is not None and result.block.df == 5
    assert (round(result.block.sum_sq, 1), round(result.block.F, 3)) == (343.3, 4.447)
    assert round(result.block.p, 5) == 0.01594
    printed = {
        "N": (189.3, 12.259, 0.00437), "P": (8.4, 0.544, 0.47490), "K": (95.2, 6.166, 0.02880),
        "N:P": (21.3, 1.378, 0.26317), "N:K": (33.1, 2.146, 0.16865),
        "P:K": (0.5, 0.031, 0.86275),
    }  # fmt: skip
    for term, row in _terms(result).items():
        assert (round(row.sum_sq, 1), round(row.F, 3), round(row.p, 5)) == printed[term]
    assert result.error.df == 12 and round(result.error.mean_sq, 2) == 15.44
    assert round(result.error.sum_sq, 1) == 185.3
    # One verdict per term: the design has error df, so F decides and Lenth is not shown.
    assert result.lenth is None and "Lenth" not in anova_text(result)


def _kidney(tmp_path: Path, drop: int) -> Path:
    rows = list(csv.DictReader((FIXTURES / "kidney.csv").open()))[drop:]
    path = tmp_path / "kidney.csv"
    lines = ["log_days,duration,weight"]
    lines += [f"{math.log(float(r['days']) + 1)!r},{r['duration']},{r['weight']}" for r in rows]
    path.write_text("\n".join(lines) + "\n")
    return path


def test_kidney_sums_of_squares_of_each_type(tmp_path: Path) -> None:
    """R as statsmodels' tests record it.  Balanced, anova(lm): Duration 2.339693, Weight
    16.97129, interaction 0.6356584, Residuals 28.9892 on 54.  First three rows dropped,
    car::Anova type 2: 3.067066, 13.27205, 0.1905093, residual 27.60181 on 51; type 3:
    2.904723, 13.45718, 0.1905093."""
    factors = ["duration", "weight"]
    balanced = _one(anova_table(_kidney(tmp_path, 0), "log_days", factors, ss_type=1))
    assert [t.sum_sq for t in balanced.terms] == pytest.approx(
        [2.339693, 16.97129, 0.6356584], abs=5e-6
    )
    assert balanced.error.sum_sq == pytest.approx(28.9892, abs=5e-5)
    path = _kidney(tmp_path, 3)
    expected = {2: [3.067066, 13.27205, 0.1905093], 3: [2.904723, 13.45718, 0.1905093]}
    for ss_type, values in expected.items():
        result = _one(anova_table(path, "log_days", factors, ss_type=ss_type))
        assert [t.sum_sq for t in result.terms] == pytest.approx(values, abs=5e-6)
        assert dataclasses.asdict(result.error) == pytest.approx(
            {"df": 51, "sum_sq": 27.60181, "mean_sq": 27.60181 / 51}, abs=5e-6
        )
    # Type 1 in the order of --factors: duration first is its unadjusted SS (3.990);
    # weight first leaves duration adjusted for weight, which is type 2's 3.067066.
    first = _one(anova_table(path, "log_days", factors, ss_type=1))
    assert [t.term for t in first.terms] == ["duration", "weight", "duration:weight"]
    assert round(first.terms[0].sum_sq, 3) == 3.990
    second = _one(anova_table(path, "log_days", factors[::-1], ss_type=1))
    assert [t.term for t in second.terms] == ["weight", "duration", "weight:duration"]
    assert second.terms[1].sum_sq == pytest.approx(3.067066, abs=5e-6)


# --- sequential sums of squares, every order --------------------------------------------


def _hand_columns(values: dict[str, list[str]], name: str) -> np.ndarray:
    """A factor's columns built by hand: -1/+1 for two levels, sum-to-zero dummies else."""
    levels = sorted(set(values[name]))
    if len(levels) == 2:
        return np.array([[1.0 if v == levels[1] else -1.0] for v in values[name]])
    last = levels[-1]
    return np.array(
        [[(v == level) - (v == last) for level in levels[:-1]] for v in values[name]], float
    )


def _hand_sequence(y: np.ndarray, values: dict[str, list[str]], order: list[str]) -> list[float]:
    """Type 1 SS from nested lstsq fits: mains in ``order``, then the interactions."""
    blocks = {(f,): _hand_columns(values, f) for f in order}
    for size in (2, 3):
        for term in itertools.combinations(order, size):
            product = blocks[(term[0],)]
            for f in term[1:]:
                other = blocks[(f,)]
                product = np.einsum("ni,nj->nij", product, other).reshape(len(y), -1)
            blocks[term] = product
    X = np.ones((len(y), 1))
    rss = float(((y - y.mean()) ** 2).sum())
    out = []
    for columns in blocks.values():
        X = np.hstack([X, columns])
        fitted = X @ np.linalg.lstsq(X, y, rcond=None)[0]
        now = float(((y - fitted) ** 2).sum())
        out.append(rss - now)
        rss = now
    return out


@pytest.mark.parametrize("order", list(itertools.permutations(["A", "B", "C"])))
def test_type_1_follows_the_order_given_in_every_order(order: tuple[str, ...]) -> None:
    """A two-level A and C, a three-level B, unbalanced (cells of 1-3 runs)."""
    rng = np.random.default_rng(20)
    cells = list(itertools.product(["lo", "hi"], ["b1", "b2", "b3"], ["-", "+"]))
    runs = [cell for i, cell in enumerate(cells) for _ in range(1 + (i * 7) % 3)]
    values = {f: [run[j] for run in runs] for j, f in enumerate("ABC")}
    y = rng.normal(10, 1, len(runs)) + np.array([r[1] == "b2" for r in runs]) * 2.0
    design = code_design(values, list(order))
    result = least_squares_anova(y, design, ss_type=1)
    expected = _hand_sequence(y, values, list(order))
    assert [t.term.split(":")[0] for t in result.terms[:3]] == list(order)
    assert [t.sum_sq for t in result.terms] == pytest.approx(expected, rel=1e-9, abs=1e-9)
    assert sum(t.sum_sq for t in result.terms) + result.error.sum_sq == pytest.approx(
        result.total.sum_sq, rel=1e-12
    )


# --- reading the factors ----------------------------------------------------------------


@pytest.mark.parametrize(("low", "high"), [("-", "+"), ("low", "high")])
def test_a_symbolic_centre_point_written_0_is_a_centre_point(
    tmp_path: Path, low: str, high: str
) -> None:
    """The 2^2 with five centre points of Montgomery section 6.8, written in symbols."""
    rows = [(low, low, 39.3), (high, low, 40.9), (low, high, 40.0), (high, high, 41.5)]
    rows += [("0", "0", v) for v in (40.3, 40.5, 40.7, 40.2, 40.6)]
    path = tmp_path / "symbolic.csv"
    path.write_text("A,B,y\n" + "".join(f"{a},{b},{y}\n" for a, b, y in rows))
    result = _one(anova_table(path, "y", ["A", "B"]))
    assert result.centre_points == 5 and result.curvature is not None
    assert round(result.curvature.sum_sq, 4) == 0.0027
    assert [round(t.sum_sq, 4) for t in result.terms] == [2.4025, 0.4225, 0.0025]
    given = _one(anova_table(path, "y", ["A", "B"], levels=[f"A={low}:{high}"]))
    assert given.centre_points == 5


def test_factor_kinds_can_be_asked_for_and_are_checked() -> None:
    tooth = FIXTURES / "toothgrowth.csv"
    result = _one(
        anova_table(tooth, "len", ["supp", "dose"], categorical=["supp"], posthoc="tukey")
    )
    assert result.coding["supp"].kind == "categorical"
    assert _terms(result)["supp"].effect is None and "supp" in result.level_means
    assert round(_terms(result)["supp"].sum_sq, 2) == 205.35
    with pytest.raises(AnalysisError, match="not numbers"):
        anova_table(tooth, "len", ["supp", "dose"], continuous=["supp", "dose"])
    with pytest.raises(AnalysisError, match="both as categorical='dose' and as continuous='dose'"):
        anova_table(tooth, "len", ["supp", "dose"], categorical=["dose"], continuous=["dose"])
    with pytest.raises(
        AnalysisError, match="categorical='x' names a column that is not one of factors='supp,dose'"
    ):
        anova_table(tooth, "len", ["supp", "dose"], categorical=["x"])


def test_the_command_line_reads_categorical_and_continuous() -> None:
    done = run_cli(
        "anova", str(FIXTURES / "battery.csv"), "--factors", "material,temperature",
        "--response", "life", "--continuous", "temperature", "--categorical", "material",
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert "temperature continuous, one linear column over 15..125 (3 levels)" in done.stdout
    assert "material categorical, 3 levels (1, 2, 3)" in done.stdout


def test_the_library_facade_takes_the_factor_kinds() -> None:
    from collabassess import stats

    rows = list(csv.DictReader((FIXTURES / "battery.csv").open()))
    data = {k: [r[k] for r in rows] for k in ("material", "temperature", "life")}
    data["life"] = [float(v) for v in data["life"]]
    table = stats.anova(data, ["material", "temperature"], "life")
    assert round(_terms(table)["material:temperature"].sum_sq, 2) == 9613.78
    linear = stats.anova(data, ["material", "temperature"], "life", continuous=["temperature"])
    assert _terms(linear)["temperature"].df == 1


# --- Dunnett against a control, on the model's error ------------------------------------


def test_dunnett_one_way_matches_scipy() -> None:
    """A one-way layout: the model's error is the pooled one scipy.stats.dunnett uses."""
    from scipy.stats import dunnett

    result = _one(anova_table(FIXTURES / "plantgrowth.csv", "weight", ["group"], posthoc="dunnett"))
    rows = list(csv.DictReader((FIXTURES / "plantgrowth.csv").open()))
    samples = {
        g: [float(r["weight"]) for r in rows if r["group"] == g] for g in ("ctrl", "trt1", "trt2")
    }
    oracle = dunnett(samples["trt1"], samples["trt2"], control=samples["ctrl"],
                     random_state=np.random.default_rng(5))  # fmt: skip
    interval = oracle.confidence_interval(0.95)
    ours = _pairs(result, "group")
    assert list(ours) == [("ctrl", "trt1"), ("ctrl", "trt2")]
    for i, pair in enumerate(ours):
        assert ours[pair].test == "dunnett"
        assert ours[pair].p_adjusted == pytest.approx(oracle.pvalue[i], abs=2e-3)
        assert ours[pair].ci == pytest.approx([interval.low[i], interval.high[i]], abs=2e-3)


def test_dunnett_in_a_factorial_uses_the_models_error_and_the_control_asked() -> None:
    """Equal groups: Dunnett's c depends on the df and rho = 1/2 only, so scipy's c on a
    one-way layout with the same df (3 groups of 10: 27 df) is the oracle for the 3 x 3
    factorial's (error on 27 df)."""
    from scipy.stats import dunnett

    result = _one(
        anova_table(
            FIXTURES / "battery.csv",
            "life",
            ["material", "temperature"],
            posthoc="dunnett",
            controls=["temperature=70"],
        )
    )
    temperature = _pairs(result, "temperature")
    assert list(temperature) == [("70", "15"), ("70", "125")]
    assert temperature[("70", "15")].mean_difference == pytest.approx(144.833333 - 107.583333)
    row = temperature[("70", "125")]
    se = math.sqrt(result.error.mean_sq * (1 / 12 + 1 / 12))
    rng = np.random.default_rng(8)
    groups = [rng.normal(0, 1, 10) for _ in range(3)]
    oracle = dunnett(*groups[1:], control=groups[0], random_state=rng)
    low = oracle.confidence_interval(0.95).low[0]
    pooled_se = math.sqrt(np.mean([np.var(g, ddof=1) for g in groups]) * (2 / 10))
    c_oracle = (np.mean(groups[1]) - np.mean(groups[0]) - low) / pooled_se
    assert (row.ci[1] - row.mean_difference) / se == pytest.approx(c_oracle, abs=3e-3)
    with pytest.raises(AnalysisError, match="temperature's levels are 15, 70, 125"):
        anova_table(FIXTURES / "battery.csv", "life", ["material", "temperature"],
                    posthoc="dunnett", controls=["temperature=80"])  # fmt: skip


@given(
    st.lists(st.integers(0, 10**6), min_size=2, max_size=8, unique=True), st.text("ab", max_size=2)
)
def test_natural_order_sorts_numbers_inside_text_by_value(numbers: list[int], prefix: str) -> None:
    from collabassess.analysis.design import natural_order

    levels = [f"{prefix}{n}" for n in numbers]
    assert natural_order(levels) == tuple(f"{prefix}{n}" for n in sorted(numbers))


def test_a_level_written_nan_is_a_level_and_a_missing_response_is_refused(tmp_path: Path) -> None:
    """Found by the CSV fuzzer: the formula library dropped a run whose level read "nan"."""
    path = tmp_path / "levels.csv"
    runs = [("off", 1.0), ("on", 2.0), ("nan", 3.5), ("off", 1.2), ("on", 2.4), ("nan", 3.1)]
    path.write_text("g,y\n" + "".join(f"{g},{y}\n" for g, y in runs))
    result = _one(anova_table(path, "y", ["g"], posthoc="tukey"))
    assert result.terms[0].df == 2 and result.error.df == 3 and len(result.cells) == 3
    assert result.coding["g"].levels == ["off", "on", "nan"]
    design = code_design({"g": ["a", "b", "a", "b", "c", "c"]}, ["g"])
    with pytest.raises(AnalysisError, match="run 2: the response is nan"):
        from collabassess.analysis.linear_anova import analyse_design

        analyse_design(np.array([1.0, 2.0, math.nan, 2.0, 3.0, 3.0]), design)


def test_the_error_row_is_split_only_where_there_is_lack_of_fit() -> None:
    """A full model's error is all pure error: no second row repeating it; a linear one splits."""
    full = _one(_battery_anova())
    assert full.pure_error is not None and full.pure_error.df == full.error.df == 27
    assert full.lack_of_fit is None  # what JSON gives: pure_error with lack_of_fit null
    lines = anova_text(full).splitlines()
    assert any(line.split()[:2] == ["Error", "27"] for line in lines)
    assert not any("Pure error" in line or "Lack of fit" in line for line in lines)
    linear = _one(
        anova_table(
            FIXTURES / "battery.csv",
            "life",
            ["material", "temperature"],
            continuous=["temperature"],
        )
    )
    assert linear.lack_of_fit is not None and linear.pure_error is not None
    text = anova_text(linear)
    assert re.search(r"^ +Lack of fit +3 ", text, re.M), text
    assert re.search(r"^ +Pure error +27 ", text, re.M), text


def test_curvature_of_an_unbalanced_factorial_part_is_the_adjusted_sum_of_squares(
    tmp_path: Path,
) -> None:
    """Montgomery's 2^2 with five centre points and its (+, -) cell run twice.

    The curvature SS is the least-squares one of a centre-point column (as
    statsmodels' ``anova_lm`` gives it, types 1 and 3 alike here); the pure
    quadratic formula of a balanced design weighs the cells by their run
    counts and is another number.
    """
    import pandas as pd
    import statsmodels.api as sm
    import statsmodels.formula.api as smf

    rows = [(-1, -1, 39.3), (1, -1, 40.9), (1, -1, 41.3), (-1, 1, 40.0), (1, 1, 41.5)]
    rows += [(0, 0, v) for v in (40.3, 40.5, 40.7, 40.2, 40.6)]
    path = tmp_path / "unbalanced.csv"
    path.write_text("A,B,y\n" + "".join(f"{a},{b},{y}\n" for a, b, y in rows))
    frame = pd.DataFrame(rows, columns=["A", "B", "y"]).assign(c=lambda d: (d.A == 0) * 1.0)
    fit = smf.ols("y ~ A * B + c", frame).fit()
    for ss_type in (1, 3):
        result = _one(anova_table(path, "y", ["A", "B"], ss_type=ss_type))
        assert result.curvature is not None
        oracle = sm.stats.anova_lm(fit, typ=ss_type).loc["c", "sum_sq"]
        assert result.curvature.sum_sq == pytest.approx(oracle, rel=1e-10)
    factorial = frame[frame.c == 0].y
    centre = frame[frame.c == 1].y
    n_f, n_c = len(factorial), len(centre)
    formula = n_f * n_c * (factorial.mean() - centre.mean()) ** 2 / (n_f + n_c)
    assert abs(result.curvature.sum_sq - formula) > 1e-3 * formula
