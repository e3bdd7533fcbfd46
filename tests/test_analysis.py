"""t-tests, factorial ANOVA, comparisons and what-if against published values and oracles."""

from __future__ import annotations

import dataclasses
import itertools
import json
import math
import warnings
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats

from collabassess.analysis.anova import all_terms, factorial_anova, round_half_up
from collabassess.analysis.compare import compare_groups
from collabassess.analysis.ttest import (
    CONSTANT_DIFFERENT,
    CONSTANT_EQUAL,
    PAIRS_EQUAL,
    PAIRS_SHIFTED,
    SAME,
    from_stats,
    paired,
    two_sample,
)
from collabassess.analysis.whatif import whatif
from collabassess.exception import AnalysisError
from collabassess.markov.chain import apr_closed_form
from collabassess.results import WhatIf
from tests.conftest import SPECS, run_cli

# --- t-tests ---------------------------------------------------------------------------


def test_table_4_4_sp3_differs() -> None:
    result = from_stats(8.211, 0.241, 50, 6.791, 0.202, 50)
    assert result.p < 1e-5 and result.verdict == "differs"


def test_table_4_4_sp4_one_sided_reproduces_published_p() -> None:
    # The thesis reports p = 0.411407; from the rounded statistics only a one-sided
    # test comes close (two-sided gives about 0.83).
    result = from_stats(1.801, 0.065, 50, 1.798, 0.074, 50, alternative="greater")
    assert result.p == pytest.approx(0.415, abs=0.002)
    assert from_stats(1.801, 0.065, 50, 1.798, 0.074, 50).p == pytest.approx(0.83, abs=0.01)
    assert "one population" in result.verdict


def test_student_and_welch_against_hand_formulas() -> None:
    rng = np.random.default_rng(1)
    a, b = rng.normal(5, 1, 12), rng.normal(5.8, 2, 9)
    student = two_sample(a, b)
    sp = math.sqrt(((11) * a.var(ddof=1) + 8 * b.var(ddof=1)) / 19)
    se = sp * math.sqrt(1 / 12 + 1 / 9)
    t = (a.mean() - b.mean()) / se
    assert student.t == pytest.approx(t) and student.df == 19
    assert student.p == pytest.approx(2 * stats.t.sf(abs(t), 19))
    half = stats.t.ppf(0.975, 19) * se
    assert student.ci == pytest.approx((a.mean() - b.mean() - half, a.mean() - b.mean() + half))
    assert student.cohen_d == pytest.approx((a.mean() - b.mean()) / sp)
    welch = two_sample(a, b, welch=True)
    va, vb = a.var(ddof=1) / 12, b.var(ddof=1) / 9
    df = (va + vb) ** 2 / (va**2 / 11 + vb**2 / 8)
    assert welch.df == pytest.approx(df)
    assert welch.p == pytest.approx(stats.ttest_ind(a, b, equal_var=False).pvalue)


def test_paired_against_hand_formula() -> None:
    rng = np.random.default_rng(2)
    a = rng.normal(300, 100, 20)
    b = a * 0.3 + rng.normal(0, 20, 20)
    result = paired(a, b, alpha=0.01)
    d = a - b
    t = d.mean() / (d.std(ddof=1) / math.sqrt(20))
    assert result.t == pytest.approx(t) and result.df == 19
    half = stats.t.ppf(0.995, 19) * d.std(ddof=1) / math.sqrt(20)
    assert result.ci == pytest.approx((d.mean() - half, d.mean() + half))


@pytest.mark.parametrize("alternative", ["two-sided", "less", "greater"])
def test_paired_alternatives_effect_size_and_intervals(alternative: str) -> None:
    """Against scipy's ttest_rel; d_z = mean(d) / sd(d); one-sided bounds by hand."""
    a = np.array([12.0, 15.0, 11.0, 19.0, 14.0, 16.0])
    b = np.array([10.0, 14.0, 12.0, 15.0, 11.0, 13.0])
    d = a - b  # 2, 1, -1, 4, 3, 3: mean 2, sd sqrt(3.2)
    result = paired(a, b, alternative=alternative, alpha=0.1)
    reference = stats.ttest_rel(a, b, alternative=alternative)
    assert result.t == pytest.approx(reference.statistic, rel=1e-12)
    assert result.p == pytest.approx(reference.pvalue, rel=1e-12)
    assert result.df == 5
    assert result.cohen_d == pytest.approx(2 / math.sqrt(3.2), rel=1e-12)
    se = math.sqrt(3.2 / 6)
    assert d.mean() == 2 and d.std(ddof=1) == pytest.approx(math.sqrt(3.2))
    if alternative == "two-sided":
        half = stats.t.ppf(0.95, 5) * se
        assert result.ci == pytest.approx((2 - half, 2 + half), rel=1e-12)
    elif alternative == "less":
        assert result.ci[0] == -math.inf
        assert result.ci[1] == pytest.approx(2 + stats.t.ppf(0.9, 5) * se, rel=1e-12)
    else:
        assert result.ci[1] == math.inf
        assert result.ci[0] == pytest.approx(2 - stats.t.ppf(0.9, 5) * se, rel=1e-12)
    assert result.significant is bool(reference.pvalue <= 0.1)


@pytest.mark.parametrize("alternative", ["less", "greater"])
def test_two_sample_one_sided_against_scipy(alternative: str) -> None:
    a = np.array([5.1, 4.9, 5.6, 5.8, 6.0, 5.4])
    b = np.array([4.2, 4.8, 5.0, 4.4, 4.9])
    for welch in (False, True):
        result = two_sample(a, b, welch=welch, alternative=alternative)
        reference = stats.ttest_ind(a, b, equal_var=not welch, alternative=alternative)
        assert result.p == pytest.approx(reference.pvalue, rel=1e-12)
        diff = a.mean() - b.mean()
        se = diff / reference.statistic
        crit = stats.t.ppf(0.95, result.df) * se
        expected = (-math.inf, diff + crit) if alternative == "less" else (diff - crit, math.inf)
        assert result.ci == pytest.approx(expected, rel=1e-12)
        assert result.significant is bool(reference.pvalue <= 0.05)
    # a is clearly larger: "greater" is significant, "less" is not.
    assert two_sample(a, b, alternative=alternative).significant is (alternative == "greater")


def _by_hand(
    test: str, a: list[float], b: list[float], alternative: str, alpha: float
) -> dict[str, object]:
    """Every field of a t-test result from the textbook formulas (scipy only for t's cdf)."""
    x, y = np.array(a, float), np.array(b, float)
    na, nb = len(x), len(y)
    sa, sb = x.std(ddof=1), y.std(ddof=1)
    pooled_sd = math.sqrt(((na - 1) * sa**2 + (nb - 1) * sb**2) / (na + nb - 2))
    diff = x.mean() - y.mean()
    if test == "paired":
        d = x - y
        se, df, effect = d.std(ddof=1) / math.sqrt(na), na - 1.0, diff / d.std(ddof=1)
    elif test == "welch":
        va, vb = sa**2 / na, sb**2 / nb
        se = math.sqrt(va + vb)
        df = (va + vb) ** 2 / (va**2 / (na - 1) + vb**2 / (nb - 1))
        effect = diff / pooled_sd
    else:
        se, df, effect = pooled_sd * math.sqrt(1 / na + 1 / nb), na + nb - 2.0, diff / pooled_sd
    t = diff / se
    p = {
        "two-sided": 2 * stats.t.sf(abs(t), df),
        "less": stats.t.cdf(t, df),
        "greater": stats.t.sf(t, df),
    }[alternative]
    if alternative == "two-sided":
        half = stats.t.ppf(1 - alpha / 2, df) * se
        ci = (diff - half, diff + half)
    elif alternative == "less":
        ci = (-math.inf, diff + stats.t.ppf(1 - alpha, df) * se)
    else:
        ci = (diff - stats.t.ppf(1 - alpha, df) * se, math.inf)
    return {
        "test": test,
        "alternative": alternative,
        "alpha": alpha,
        "n_a": na,
        "n_b": nb,
        "mean_a": x.mean(),
        "mean_b": y.mean(),
        "sd_a": sa,
        "sd_b": sb,
        "t": t,
        "df": df,
        "p": p,
        "ci": ci,
        "cohen_d": effect,
        "verdict": "differs" if p <= alpha else SAME,
        "significant": bool(p <= alpha),
        "label_a": "first",
        "label_b": "second",
    }


@pytest.mark.parametrize("test", ["student", "welch", "paired"])
@pytest.mark.parametrize("alternative", ["two-sided", "less", "greater"])
@pytest.mark.parametrize(
    ("a", "b"),
    [
        ([1.0, 2.0, 4.0], [2.0, 7.0, 9.5]),
        ([3.0, 5.0], [0.5, 1.0]),
        ([10, 12, 9, 14], [8, 9, 9, 11]),
    ],
)
def test_every_field_of_a_t_test_by_hand(
    test: str, alternative: str, a: list[float], b: list[float]
) -> None:
    """Smallest samples (n = 2) included; every field, labels and verdict too."""
    labels = {"label_a": "first", "label_b": "second"}
    if test == "paired":
        result = paired(np.array(a), np.array(b), alternative=alternative, alpha=0.1, **labels)
    else:
        result = two_sample(
            np.array(a),
            np.array(b),
            welch=test == "welch",
            alternative=alternative,
            alpha=0.1,
            **labels,
        )
    got = dataclasses.asdict(result)
    expected = _by_hand(test, a, b, alternative, 0.1)
    assert set(got) == set(expected)
    for key, value in expected.items():
        if isinstance(value, float) or key == "ci":
            assert got[key] == pytest.approx(value, rel=1e-10), key
        else:
            assert got[key] == value, key
    assert result.significant is expected["significant"]


def test_t_tests_refuse_samples_they_cannot_test() -> None:
    with pytest.raises(AnalysisError, match="at least 2 values, got 1 \\(a\\) and 2 \\(b\\)"):
        two_sample(np.array([1.0]), np.array([1.0, 2.0]))
    with pytest.raises(AnalysisError, match="got 2 \\(a\\) and 1 \\(b\\)"):
        two_sample(np.array([1.0, 2.0]), np.array([1.0]))
    with pytest.raises(AnalysisError, match="needs n >= 2, got n = 1 and 5"):
        from_stats(1.0, 0.5, 1, 2.0, 0.5, 5)
    with pytest.raises(AnalysisError, match="needs n >= 2, got n = 5 and 1"):
        from_stats(1.0, 0.5, 5, 2.0, 0.5, 1)
    for sd_a, sd_b in ((-0.1, 0.5), (0.5, -0.1)):
        with pytest.raises(AnalysisError, match="standard deviations must be >= 0"):
            from_stats(1.0, sd_a, 5, 2.0, sd_b, 5)
    with pytest.raises(AnalysisError, match="at least 2 matched pairs, got 1"):
        paired(np.array([1.0]), np.array([2.0]))
    with pytest.raises(AnalysisError, match="at least 2 matched pairs, got 3"):
        paired(np.array([1.0, 2.0, 3.0]), np.array([2.0, 3.0]))
    for alpha in (0.0, 1.0):
        with pytest.raises(AnalysisError, match=r"alpha=.* must lie in \(0, 1\)"):
            paired(np.array([1.0, 2.0]), np.array([2.0, 3.0]), alpha=alpha)
        with pytest.raises(AnalysisError, match=r"alpha=.* must lie in \(0, 1\)"):
            from_stats(1.0, 0.5, 5, 2.0, 0.5, 5, alpha=alpha)


def test_defaults_are_a_two_sided_student_test_at_5_percent() -> None:
    a, b = np.array([1.0, 2.0, 4.0]), np.array([2.0, 7.0, 9.5])
    for result in (two_sample(a, b), paired(a, b), from_stats(1, 2, 3, 4, 5, 6)):
        assert (result.alternative, result.alpha) == ("two-sided", 0.05)
        assert (result.label_a, result.label_b) == ("a", "b")
    assert two_sample(a, b).test == "student" and from_stats(1, 2, 3, 4, 5, 6).test == "student"


@pytest.mark.parametrize(
    ("a", "b", "verdict", "significant"),
    [
        ([2.0, 2.0, 2.0], [2.0, 2.0], CONSTANT_EQUAL, False),
        ([2.0, 2.0, 2.0], [3.0, 3.0], CONSTANT_DIFFERENT, True),
    ],
)
def test_constant_samples_have_no_t(
    a: list[float], b: list[float], verdict: str, significant: bool
) -> None:
    for welch in (False, True):
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # no numpy or scipy warning reaches the caller
            result = two_sample(np.array(a), np.array(b), welch=welch)
        assert math.isnan(result.t) and math.isnan(result.p)
        assert (result.verdict, result.significant) == (verdict, significant)
        assert math.isnan(result.df) if welch else result.df == 3
        assert result.ci == (a[0] - b[0], a[0] - b[0])


@pytest.mark.parametrize(
    ("b", "verdict", "significant", "shift"),
    [([1.0, 2.0, 4.0], PAIRS_EQUAL, False, 0.0), ([0.5, 1.5, 3.5], PAIRS_SHIFTED, True, 0.5)],
)
def test_constant_differences_have_no_t(
    b: list[float], verdict: str, significant: bool, shift: float
) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # scipy warns on no variation: it is not asked
        result = paired(np.array([1.0, 2.0, 4.0]), np.array(b))
    assert math.isnan(result.t) and math.isnan(result.p) and math.isnan(result.cohen_d)
    assert (result.verdict, result.significant) == (verdict, significant)
    assert result.ci == (shift, shift) and result.df == 2


def test_ttest_cli_formats_and_paired_errors(tmp_path: Path) -> None:
    csv = tmp_path / "study.csv"
    lines = ["participant,method,time"]
    for i in range(6):
        lines += [f"p{i},pendant,{300 + 10 * i}", f"p{i},vive,{80 + 3 * i}"]
    csv.write_text("\n".join(lines) + "\n")
    out = run_cli(
        "ttest",
        str(csv),
        "--response",
        "time",
        "--group",
        "method",
        "--a",
        "pendant",
        "--b",
        "vive",
        "--paired-by",
        "participant",
        "-f",
        "json",
    )
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    assert {
        "test",
        "alternative",
        "t",
        "df",
        "p",
        "mean_a",
        "mean_b",
        "ci",
        "cohen_d",
        "alpha",
        "verdict",
    } <= set(doc)
    assert doc["test"] == "paired" and doc["df"] == 5
    # Differences d_i = 220 + 7 i: mean 237.5, sd 7 sqrt(3.5); all fields by hand.
    d = np.array([220.0 + 7 * i for i in range(6)])
    se = d.std(ddof=1) / math.sqrt(6)
    half = stats.t.ppf(0.975, 5) * se
    assert doc["mean_a"] == 325.0 and doc["mean_b"] == 87.5
    assert doc["t"] == pytest.approx(237.5 / se, rel=1e-12)
    assert doc["p"] == pytest.approx(2 * stats.t.sf(237.5 / se, 5), rel=1e-9)
    assert doc["ci"] == pytest.approx([237.5 - half, 237.5 + half], rel=1e-12)
    assert doc["cohen_d"] == pytest.approx(237.5 / d.std(ddof=1), rel=1e-12)
    assert (doc["alternative"], doc["alpha"], doc["verdict"]) == ("two-sided", 0.05, "differs")
    text = run_cli(
        "ttest",
        str(csv),
        "--response",
        "time",
        "--group",
        "method",
        "--a",
        "pendant",
        "--b",
        "vive",
    )
    assert text.returncode == 0 and "verdict: differs" in text.stdout
    csv.write_text("\n".join([*lines, "p9,pendant,310"]) + "\n")
    bad = run_cli(
        "ttest",
        str(csv),
        "--response",
        "time",
        "--group",
        "method",
        "--a",
        "pendant",
        "--b",
        "vive",
        "--paired-by",
        "participant",
    )
    assert bad.returncode == 2 and "only in 'pendant': p9" in bad.stderr
    stats_out = run_cli("ttest", "--stats", "8.211,0.241,50", "--stats", "6.791,0.202,50")
    assert stats_out.returncode == 0 and "differs" in stats_out.stdout
    assert run_cli("ttest", "--stats", "1,2").returncode == 2


# --- ANOVA -----------------------------------------------------------------------------

RD_T1_APR = [0.0314, 0.0413, 0.0313, 0.0423, 0.0287, 0.0389, 0.0315, 0.0422]
LEVELS_2_3 = np.array(list(itertools.product([True, False], repeat=3)))


def test_table_4_5_t1_is_reproduced_from_rounded_aprs() -> None:
    y = np.array([round_half_up(v, 3) for v in RD_T1_APR])
    result = factorial_anova(y, LEVELS_2_3, ["SA", "SB", "SC"], response="apr")
    f0 = {t.term: t.F for t in result.terms}
    assert f0 == pytest.approx(
        {"SA": 9, "SB": 49, "SC": 1681, "SA:SB": 25, "SA:SC": 1, "SB:SC": 1}, rel=1e-9
    )
    ss = {t.term: t.sum_sq for t in result.terms}
    assert ss["SA"] == pytest.approx(1.125e-6) and ss["SC"] == pytest.approx(2.10125e-4)
    assert result.error.sum_sq == pytest.approx(1.25e-7)
    assert result.pooled == ["SA:SB:SC"] and result.error.df == 1
    assert result.f_critical == pytest.approx(161.4, abs=0.05)
    assert [t.significant for t in result.terms] == [False, False, True, False, False, False]


def test_montgomery_2x2_replicated_example() -> None:
    # Montgomery, Design and Analysis of Experiments, 2^2 chemical process example:
    # reactant concentration A, catalyst B, three replicates.
    cells = {
        (False, False): [28, 25, 27],
        (True, False): [36, 32, 32],
        (False, True): [18, 19, 23],
        (True, True): [31, 30, 29],
    }
    y, levels = [], []
    for (a, b), values in cells.items():
        y += values
        levels += [(a, b)] * 3
    result = factorial_anova(np.array(y, float), np.array(levels), ["A", "B"])
    terms = {t.term: t for t in result.terms}
    assert terms["A"].effect == pytest.approx(8.333, abs=1e-3)
    assert terms["B"].effect == pytest.approx(-5.0)
    assert terms["A:B"].effect == pytest.approx(1.667, abs=1e-3)
    assert terms["A"].sum_sq == pytest.approx(208.333, abs=1e-3)
    assert terms["B"].sum_sq == pytest.approx(75.0)
    assert terms["A:B"].sum_sq == pytest.approx(8.333, abs=1e-3)
    assert result.error.sum_sq == pytest.approx(31.333, abs=1e-3)
    assert result.total.sum_sq == pytest.approx(323.0)
    assert pytest.approx(53.19, abs=0.01) == terms["A"].F
    assert pytest.approx(19.15, abs=0.01) == terms["B"].F
    assert pytest.approx(2.13, abs=0.01) == terms["A:B"].F


def test_montgomery_2x2_means_shares_and_changes_by_hand() -> None:
    """mean_on / mean_off are the averages at the + and - signs of the contrast;
    percent_contribution is SS_term / SS_total (323), percent_change is against off."""
    y = np.array([28, 25, 27, 36, 32, 32, 18, 19, 23, 31, 30, 29], float)
    levels = np.array(
        [(a, b) for a, b in itertools.product((False, True), repeat=2) for _ in range(3)]
    )[[0, 1, 2, 6, 7, 8, 3, 4, 5, 9, 10, 11]]
    terms = {t.term: t for t in factorial_anova(y, levels, ["A", "B"]).terms}
    expected = {  # term: (mean at +, mean at -, SS)
        "A": (Fraction(190, 6), Fraction(140, 6), Fraction(625, 3)),
        "B": (Fraction(150, 6), Fraction(180, 6), Fraction(75)),
        "A:B": (Fraction(170, 6), Fraction(160, 6), Fraction(25, 3)),
    }
    for name, (on, off, ss) in expected.items():
        term = terms[name]
        assert term.mean_on == pytest.approx(float(on), rel=1e-14)
        assert term.mean_off == pytest.approx(float(off), rel=1e-14)
        assert term.effect == pytest.approx(float(on - off), rel=1e-13)
        assert term.percent_contribution == pytest.approx(float(100 * ss / 323), rel=1e-13)
        assert term.percent_change == pytest.approx(float(100 * (on - off) / off), rel=1e-13)
        f0 = float(ss / (Fraction(94, 3) / 8))  # MS_E = 31.333 / 8
        assert pytest.approx(f0, rel=1e-12) == term.F
        assert term.p == pytest.approx(stats.f.sf(f0, 1, 8), rel=1e-10)
        assert term.significant is (term.p <= 0.05)
    assert [terms[n].significant for n in ("A", "B", "A:B")] == [True, True, False]


def test_against_statsmodels_ols() -> None:
    import pandas as pd
    import statsmodels.formula.api as smf
    from statsmodels.stats.anova import anova_lm

    rng = np.random.default_rng(3)
    levels = np.repeat(LEVELS_2_3, 3, axis=0)
    y = (
        10
        + 2 * levels[:, 0]
        - levels[:, 1]
        + 0.5 * levels[:, 0] * levels[:, 2]
        + rng.normal(0, 0.5, len(levels))
    )
    ours = factorial_anova(y, levels, ["A", "B", "C"])
    frame = pd.DataFrame(
        {
            "y": y,
            "XA": levels[:, 0].astype(int),
            "XB": levels[:, 1].astype(int),
            "XC": levels[:, 2].astype(int),
        }
    )
    fit = smf.ols("y ~ C(XA, Sum) * C(XB, Sum) * C(XC, Sum)", data=frame).fit()
    table = anova_lm(fit, typ=2)
    names = {"A": "C(XA, Sum)", "B": "C(XB, Sum)", "C": "C(XC, Sum)"}
    for term in ours.terms:
        key = ":".join(names[f] for f in term.term.split(":"))
        assert term.sum_sq == pytest.approx(table.loc[key, "sum_sq"], rel=1e-9)
        assert pytest.approx(table.loc[key, "F"], rel=1e-9) == term.F
        assert term.p == pytest.approx(table.loc[key, "PR(>F)"], rel=1e-7)
    assert ours.error.sum_sq == pytest.approx(table.loc["Residual", "sum_sq"], rel=1e-9)
    # A reduced model pools the left-out terms into the residual, as statsmodels does.
    pooled = factorial_anova(y, levels, ["A", "B", "C"], terms=[("A",), ("B",), ("A", "C")])
    fit2 = smf.ols(
        "y ~ C(XA, Sum) + C(XB, Sum) + C(XC, Sum) + C(XA, Sum):C(XC, Sum)", data=frame
    ).fit()
    assert pooled.error.df == 24 - 1 - 3
    # Orthogonal design: pooling C into the error adds exactly its sum of squares.
    assert pooled.error.sum_sq == pytest.approx(
        fit2.ssr + anova_lm(fit2, typ=2).loc["C(XC, Sum)", "sum_sq"], rel=1e-9
    )


def test_lenth_pse_by_hand() -> None:
    y = np.array([round_half_up(v, 3) for v in RD_T1_APR])
    result = factorial_anova(y, LEVELS_2_3, ["SA", "SB", "SC"])
    effects = []
    x = np.where(LEVELS_2_3, 1.0, -1.0)
    for order in (1, 2, 3):
        for combo in itertools.combinations(range(3), order):
            effects.append(abs((y * np.prod(x[:, combo], axis=1)).sum()) / 4)
    s0 = 1.5 * np.median(effects)
    pse = 1.5 * np.median([e for e in effects if e < 2.5 * s0])
    assert result.lenth.pse == pytest.approx(pse)
    assert result.lenth.margin_of_error == pytest.approx(stats.t.ppf(0.975, 7 / 3) * pse)


def test_refusals_and_zero_error() -> None:
    with pytest.raises(AnalysisError, match="unbalanced"):
        factorial_anova(
            np.arange(5.0), np.array([[1, 1], [1, 0], [0, 1], [0, 0], [0, 0]], bool), ["A", "B"]
        )
    with pytest.raises(AnalysisError, match="incomplete"):
        factorial_anova(np.arange(3.0), np.array([[1, 1], [1, 0], [0, 1]], bool), ["A", "B"])
    with pytest.raises(AnalysisError, match="only one level"):
        factorial_anova(np.arange(2.0), np.array([[1], [1]], bool), ["A"])
    additive = np.array([1.0 + 2 * a + 3 * b for a, b in itertools.product([1, 0], repeat=2)])
    result = factorial_anova(
        additive, np.array(list(itertools.product([True, False], repeat=2))), ["A", "B"]
    )
    assert all(t.F is None and t.p is None for t in result.terms)
    assert any("zero" in note for note in result.notes)


def test_anova_cli_by_group_formats_and_plots(tmp_path: Path) -> None:
    csv = tmp_path / "results.csv"
    rows = ["task,SA,SB,SC,apr"]
    t2 = [0.0305, 0.0364, 0.0302, 0.0377, 0.0287, 0.0294, 0.0250, 0.0339]
    for task, values in (("T1", RD_T1_APR), ("T2", t2)):
        for levels, v in zip(LEVELS_2_3, values, strict=True):
            rows.append(",".join([task, *("+" if x else "-" for x in levels), str(v)]))
    csv.write_text("\n".join(rows) + "\n")
    out = run_cli(
        "anova",
        str(csv),
        "--factors",
        "SA,SB,SC",
        "--by",
        "task",
        "--round",
        "3",
        "-f",
        "json",
        "--plot",
        str(tmp_path / "plots"),
    )
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    t1 = doc["groups"]["T1"]
    assert [round(t["F"]) for t in t1["terms"]] == [9, 49, 1681, 25, 1, 1]
    assert {"df", "sum_sq", "mean_sq"} == set(t1["error"]) and t1["f_critical"] > 161
    term = t1["terms"][0]
    assert {
        "term",
        "df",
        "sum_sq",
        "mean_sq",
        "F",
        "p",
        "effect",
        "percent_contribution",
        "mean_on",
        "mean_off",
        "percent_change",
        "significant",
    } <= set(term)
    # Every number of the JSON by hand from the rounded T1 APRs (--round 3).
    y = np.array([round_half_up(v, 3) for v in RD_T1_APR])
    x = np.where(np.array(LEVELS_2_3, bool), 1.0, -1.0)
    ss_total = float(((y - y.mean()) ** 2).sum())
    names = ["SA", "SB", "SC", "SA:SB", "SA:SC", "SB:SC"]
    columns = [[0], [1], [2], [0, 1], [0, 2], [1, 2]]
    for row, name, cols in zip(t1["terms"], names, columns, strict=True):
        sign = x[:, cols].prod(axis=1)
        on, off = y[sign > 0].mean(), y[sign < 0].mean()
        ss = float((y * sign).sum()) ** 2 / 8
        assert row["term"] == name
        assert row["mean_on"] == pytest.approx(on, rel=1e-12)
        assert row["mean_off"] == pytest.approx(off, rel=1e-12)
        assert row["effect"] == pytest.approx(on - off, rel=1e-9, abs=1e-15)
        assert row["sum_sq"] == pytest.approx(ss, rel=1e-9, abs=1e-18)
        assert row["percent_contribution"] == pytest.approx(100 * ss / ss_total, rel=1e-9)
        assert row["percent_change"] == pytest.approx(100 * (on - off) / off, rel=1e-9, abs=1e-12)
    assert sorted(p.name for p in (tmp_path / "plots").iterdir()) == sorted(
        f"{g}_{n}.png"
        for g in ("T1", "T2")
        for n in (
            "normal_effects",
            "half_normal",
            "pareto",
            "pareto_standardised",
            "main_effects",
            "interactions",
            "residuals",
        )
    )
    for fmt in ("text", "markdown"):
        shown = run_cli(
            "anova",
            str(csv),
            "--factors",
            "SA,SB,SC",
            "--where",
            "task=T1",
            "--terms",
            "SA,SB,SC",
            "-f",
            fmt,
        )
        assert shown.returncode == 0 and "SA:SB" in shown.stdout  # named as pooled
    bad = run_cli("anova", str(csv), "--factors", "SA,SX")
    assert bad.returncode == 2 and "'SX'" in bad.stderr and "Traceback" not in bad.stderr


# --- compare and what-if ---------------------------------------------------------------


def test_compare_percent_difference_and_dominance(tmp_path: Path) -> None:
    rows = [{"configuration": c, "id": str(i)} for i, c in enumerate(["RD", "RD", "RS", "RS"])]
    result = compare_groups(
        rows, [0.04, 0.03, 0.03, 0.02], "configuration", "apr", reference="RS", cost_ratio=1.5
    )
    assert result.percent_difference["RD"] == pytest.approx(40.0)
    assert result.best_ratio["RD"] == pytest.approx(0.04 / 0.03)
    assert result.groups[0].best_row["id"] == "0"
    assert result.verdicts["RD"].startswith("not worth it")
    csv = tmp_path / "r.csv"
    csv.write_text("configuration,apr\nRD,0.04\nRD,0.03\nRS,0.03\nRS,0.02\n")
    doc = json.loads(
        run_cli(
            "compare", str(csv), "--by", "configuration", "--reference", "RS", "-f", "json"
        ).stdout
    )
    assert {"groups", "reference", "percent_difference", "best_ratio"} <= set(doc)
    assert set(doc["groups"][0]) == {"group", "n", "mean", "best", "best_row"}


def test_compare_against_a_reference_of_zero(tmp_path: Path) -> None:
    """A reference whose checks never pass (APR 0): the percent is undefined, the ratio infinite.

    It used to be NaN, and the verdict "not worth it: only nanx the reference's".
    """
    rows = [{"SA": "off"}, {"SA": "off"}, {"SA": "on"}]
    result = compare_groups(rows, [0.0, 0.0, 0.1149], "SA", "apr", cost_ratio=1.5)
    assert math.isnan(result.percent_difference["on"]) and result.percent_difference["off"] == 0
    assert result.best_ratio == {"off": 1.0, "on": math.inf}
    assert result.verdicts["on"].startswith("worth it: its best apr is infinitely many times")
    csv = tmp_path / "zero.csv"
    csv.write_text("SA,apr\noff,0\noff,0\non,0.1149\n")
    shown = run_cli("compare", str(csv), "--by", "SA", "--cost-ratio", "1.5")
    assert shown.returncode == 0 and "nan" not in shown.stdout
    on = next(line for line in shown.stdout.splitlines() if line.strip().startswith("on "))
    assert on.split()[3:] == ["-", "0.1149", "inf"]
    doc = json.loads(run_cli("compare", str(csv), "--by", "SA", "-f", "json").stdout)
    assert doc["percent_difference"]["on"] is None and doc["best_ratio"]["on"] is None


_AMOUNTS = st.floats(1e-9, 1e9)
_SIGNED = st.floats(-1e9, 1e9).filter(lambda x: x != 0)


@settings(max_examples=200, deadline=None)
@given(_AMOUNTS, _AMOUNTS, _SIGNED, _SIGNED)
def test_percent_change_and_improvement_read_the_same_either_way(
    a: float, b: float, value: float, reference: float
) -> None:
    """A ratio inverted by swapping the two, or by lower being better; a percent's sign is up."""
    from collabassess.analysis.compare import improvement, percent_change

    assert improvement(a, b) * improvement(b, a) == pytest.approx(1.0, rel=1e-12)
    assert improvement(a, b, higher_is_better=False) == improvement(b, a)
    change = percent_change(value, reference)
    assert np.sign(change) == np.sign(value - reference)
    assert change == pytest.approx(100 * (value - reference) / abs(reference), rel=1e-12)
    assert math.isnan(improvement(-a, b)) and math.isnan(improvement(a, -b))


def test_compare_negative_responses(tmp_path: Path) -> None:
    """NPVs of -150 (mean of a) and -300 (b): b is 100 % below a; no "times better" ratio."""
    rows = [{"g": "a"}, {"g": "a"}, {"g": "b"}]
    result = compare_groups(rows, [-100.0, -200.0, -300.0], "g", "npv")
    assert result.percent_difference == {"a": 0.0, "b": -100.0}
    assert all(math.isnan(v) for v in result.best_ratio.values())
    with pytest.raises(AnalysisError, match="negative for 'a' \\(-100\\) and 'b' \\(-300\\)"):
        compare_groups(rows, [-100.0, -200.0, -300.0], "g", "npv", cost_ratio=1.5)
    csv = tmp_path / "npv.csv"
    csv.write_text("g,npv\na,-100\na,-200\nb,-300\n")
    refused = run_cli("compare", str(csv), "--by", "g", "--response", "npv", "--cost-ratio", "1.5")
    assert refused.returncode == 2 and "--cost-ratio" in refused.stderr
    shown = run_cli("compare", str(csv), "--by", "g", "--response", "npv").stdout
    assert "-100.00" in shown and "-0.00" not in shown


def test_compare_takes_a_level_spelled_two_ways_as_one_group(tmp_path: Path) -> None:
    """``1`` and ``on`` are one level of SA (as evaluate writes each experiment's own spelling)."""
    csv = tmp_path / "mixed.csv"
    csv.write_text("experiment,SA,apr\nK1,off,0.0588\nK2,1,0.1149\nE5,on,0.1214\nE8,off,0.1321\n")
    doc = json.loads(
        run_cli("compare", str(csv), "--by", "SA", "--reference", "on", "-f", "json").stdout
    )
    assert [(g["group"], g["n"]) for g in doc["groups"]] == [("off", 2), ("1", 2)]
    assert doc["reference"] == "1" and doc["groups"][1]["best_row"]["SA"] == "on"  # as written
    assert doc["groups"][0]["mean"] == pytest.approx((0.0588 + 0.1321) / 2, rel=1e-15)
    assert doc["percent_difference"]["off"] == pytest.approx(
        100 * ((0.0588 + 0.1321) / 2 - (0.1149 + 0.1214) / 2) / ((0.1149 + 0.1214) / 2)
    )
    assert doc["notes"] == ["SA: 'off', '1', 'on' read as two levels, 'off' and '1'"]
    numeric = tmp_path / "numeric.csv"
    numeric.write_text("X,apr\n-1,0.1\n0,0.2\n1,0.3\n")
    refused = run_cli("compare", str(numeric), "--by", "X", "--reference", "off")
    assert refused.returncode == 2 and "'off' is not a value of 'X'" in refused.stderr
    draws = tmp_path / "draws.csv"
    draws.write_text("draw,K1,K2,E5,E8\n0,0.05,0.2,0.1,0.1\n1,0.05,0.1,0.1,0.3\n")
    with_draws = run_cli(
        "compare", str(csv), "--by", "SA", "--draws-file", str(draws), "-f", "json"
    )
    assert json.loads(with_draws.stdout)["probability_best"] == {"off": 0.5, "1": 0.5}


def test_whatif_breakeven_is_exact() -> None:
    tau = np.array([3.1, 10.25, 6.79, 1.8])
    r = np.array([0.995, 1.0, 0.9, 1.0])
    result = whatif(tau, r, 0.5, 5.0, 2, success_new=1.0)
    dt = result.breakeven_delta_t
    changed_tau, changed_r = tau.copy(), r.copy()
    changed_tau[2] += dt
    changed_r[2] = 1.0
    assert float(apr_closed_form(changed_tau, changed_r, 0.5, 5.0)) == pytest.approx(
        result.apr_base, rel=1e-12
    )
    assert result.curve[0]["apr"] > result.apr_base > result.curve[-1]["apr"]
    same = whatif(tau, r, 0.5, 5.0, 2)
    assert same.breakeven_delta_t == pytest.approx(0.0, abs=1e-9)
    worse = whatif(tau, r, 0.5, 5.0, 2, success_new=0.5)
    assert worse.breakeven_delta_t < 0


def _assert_sp2_made_certain(result: WhatIf, rel: float) -> None:
    """The example below: base 1/21, 1/9 at no extra time, break-even 12 s."""
    assert result.apr_base == pytest.approx(1 / 21, rel=rel)
    assert result.apr_new_at_zero == pytest.approx(1 / 9, rel=rel)
    assert result.breakeven_delta_t == pytest.approx(12.0, rel=rel)
    assert (result.subplan, result.tau, result.success_base, result.success_new) == (
        "SP2",
        2.0,
        0.5,
        1.0,
    )


def test_whatif_by_hand_with_exact_fractions() -> None:
    """tau = (1, 2, 1), r = (1/2, 1/2, 1), t0 = 1, tR = 3; SP2 made certain.

    Base: (1/4) / (1 + 1 + 1/4 + (3/4) 4) = 1/21.  With r2 = s:
    R = s/2, E0 = 6 - 3s/2, so dt*(s) = (21 s / 2 - E0) / (1/2) = 24 s - 12.
    """
    tau, r = np.array([1.0, 2.0, 1.0]), np.array([0.5, 0.5, 1.0])
    result = whatif(tau, r, 1.0, 3.0, 1, success_new=1.0)
    _assert_sp2_made_certain(result, rel=1e-14)
    # Curve: 0 .. max(2 dt*, tau_2) = 24 s; APR(dt) = (1/2) / (9/2 + dt/2).
    assert [p["delta_t"] for p in result.curve] == pytest.approx(np.linspace(0, 24, 101))
    for point in result.curve:
        assert point["apr"] == pytest.approx(0.5 / (4.5 + point["delta_t"] / 2), rel=1e-14)
    # Region: r from the lower of the two (1/2) up to 1, dt*(s) = 24 s - 12.
    assert [p["success"] for p in result.region] == pytest.approx(np.linspace(0.5, 1.0, 21))
    for point in result.region:
        assert point["breakeven_delta_t"] == pytest.approx(24 * point["success"] - 12, abs=1e-12)
    # Lowering r: the region starts at the new r.
    lower = whatif(tau, r, 1.0, 3.0, 1, success_new=0.25)
    assert lower.region[0]["success"] == 0.25 and lower.region[-1]["success"] == 1.0
    assert lower.breakeven_delta_t == pytest.approx(-6.0, rel=1e-14)
    # No new r: the base itself, break-even at 0; the default span is tau_j.
    same = whatif(tau, r, 1.0, 3.0, 1)
    assert same.success_new == 0.5 and same.breakeven_delta_t == pytest.approx(0, abs=1e-13)
    assert same.curve[-1]["delta_t"] == 2.0
    assert same.apr_base == pytest.approx(1 / 21, rel=1e-15)


@pytest.mark.parametrize(
    ("j", "success", "max_delta", "message", "parameter"),
    [
        (-1, None, None, "SP0 does not exist", None),
        (3, None, None, "SP4 does not exist", None),
        (1, 1.5, None, r"^success_new=1.5 must lie in \[0, 1\]$", "success_new"),
        (1, -0.1, None, r"^success_new=-0.1 must lie in \[0, 1\]$", "success_new"),
        (1, 1.0, 0.0, r"^max_delta=0.0 must be > 0 s$", "max_delta"),
        (1, 1.0, -1.0, r"^max_delta=-1.0 must be > 0 s$", "max_delta"),
    ],
)
def test_whatif_refuses_what_it_cannot_compute(
    j: int, success: float | None, max_delta: float | None, message: str, parameter: str | None
) -> None:
    tau, r = np.array([1.0, 2.0, 1.0]), np.array([0.5, 0.5, 1.0])
    with pytest.raises(AnalysisError, match=message) as refused:
        whatif(tau, r, 1.0, 3.0, j, success_new=success, max_delta=max_delta)
    assert refused.value.parameter == parameter


def test_whatif_accepts_the_ends_of_its_ranges() -> None:
    tau, r = np.array([1.0, 2.0, 1.0]), np.array([0.5, 0.5, 1.0])
    assert whatif(tau, r, 1.0, 3.0, 0, success_new=0.0).success_new == 0.0
    last = whatif(tau, r, 1.0, 3.0, 2, success_new=1.0)
    assert last.subplan == "SP3" and last.breakeven_delta_t == pytest.approx(0, abs=1e-13)


def test_whatif_cli(tmp_path: Path) -> None:
    from tests.conftest import SPECS

    out = run_cli(
        "whatif",
        str(SPECS / "pih.yaml"),
        "--task-plan",
        "RD-T1",
        "--subplan",
        "SP3",
        "--success",
        "1",
        "-f",
        "json",
        "--plot",
        str(tmp_path / "w.png"),
    )
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    assert {"apr_base", "breakeven_delta_t", "curve"} <= set(doc)
    assert doc["breakeven_delta_t"] > 0 and (tmp_path / "w.png").stat().st_size > 1000
    bad = run_cli("whatif", str(SPECS / "pih.yaml"), "--task-plan", "RD-T1", "--subplan", "SP9")
    assert bad.returncode == 2 and "SP1..SP4" in bad.stderr


def test_thesis_t2_f0_column_divides_by_the_t1_error() -> None:
    """Table 4.5's T2 F0 values are T2's published sums of squares over T1's error.

    From Table 4.2's T2 APRs rounded half-up to 3 decimals, SA, SB:SC and the pooled
    error reproduce exactly; the printed SB, SA:SB and SA:SC rows are permuted
    (5e-7 and 2e-6 appear under other labels) and SC is printed as 7.20e-5 (6.05e-5 here).
    """
    published_ss = {
        "SA": 4.05e-5,
        "SB": 2.00e-6,
        "SC": 7.20e-5,
        "SA:SB": 5.00e-7,
        "SB:SC": 1.80e-5,
        "SA:SC": 4.50e-6,
    }
    published_f0 = {"SA": 324, "SB": 16, "SC": 576, "SA:SB": 4, "SB:SC": 144, "SA:SC": 36}
    t1_error = 1.25e-7
    assert {k: v / t1_error for k, v in published_ss.items()} == pytest.approx(published_f0)
    t2 = [0.0305, 0.0364, 0.0302, 0.0377, 0.0287, 0.0294, 0.0250, 0.0339]
    y = np.array([round_half_up(v, 3) for v in t2])
    result = factorial_anova(y, LEVELS_2_3, ["SA", "SB", "SC"])
    ss = {t.term: t.sum_sq for t in result.terms}
    assert ss["SA"] == pytest.approx(4.05e-5) and ss["SB:SC"] == pytest.approx(1.8e-5)
    assert result.error.sum_sq == pytest.approx(4.5e-6)
    assert sorted([ss["SB"], ss["SA:SC"]]) == pytest.approx([5e-7, 2e-6])
    # Against T2's own error SA's F0 is 9, and no term reaches F(0.05; 1, 1) = 161.4.
    assert pytest.approx(9.0) == result.terms[0].F
    assert not any(t.significant for t in result.terms)


#: The what-if example above as a spec: SP1 = A (check, r 1/2), SP2 = B (check, r 1/2),
#: SP3 = E; setup 1 s, troubleshooting 3 s.
WHATIF_SPEC = """
version: 1
task: {name: whatif-by-hand, goal: Three sub-plans.}
agents:
  R1: {type: robot, manipulators: [arm], cost_per_second: 0.002, investment: 40000}
actions:
  S: {kind: setup, time: 1.0}
  T: {kind: troubleshooting, time: 3.0}
  A: {time: 1.0, success: 0.5, detection: true}
  B: {time: 2.0, success: 0.5, detection: true}
  E: {time: 1.0}
task_plans:
  P: {agent: R1, pattern: non-collaboration, sequence: [A, B, E]}
"""


def _whatif_concurrent(j: int, **kwargs: object):
    from collabassess.analysis.whatif_concurrent import whatif_concurrent
    from collabassess.engine.check import load_spec_text
    from collabassess.engine.concurrent import EvaluationOptions
    from collabassess.engine.select import select_variant

    chosen = select_variant(load_spec_text(WHATIF_SPEC, "whatif.yaml"), "P", None)
    return whatif_concurrent(chosen, j, options=EvaluationOptions(semantics="concurrent"), **kwargs)


def test_whatif_concurrent_by_hand_on_one_lane() -> None:
    """One lane: the concurrent chain has the thesis numbers, dt*(s) = 24 s - 12."""
    result = _whatif_concurrent(1, success_new=1.0)
    _assert_sp2_made_certain(result, rel=1e-9)
    assert result.curve[-1]["delta_t"] == pytest.approx(24.0, rel=1e-9)
    for point in result.curve:
        assert point["apr"] == pytest.approx(0.5 / (4.5 + point["delta_t"] / 2), rel=1e-12)
    assert [p["success"] for p in result.region] == pytest.approx(np.linspace(0.5, 1, 21))
    for point in result.region:
        assert point["breakeven_delta_t"] == pytest.approx(24 * point["success"] - 12, abs=1e-9)


def test_whatif_concurrent_when_the_new_strategy_must_save_time() -> None:
    """r = 0.45: dt* = 24 (0.45) - 12 = -1.2 s, found on [-2 s, 0]; the span is tau_2."""
    result = _whatif_concurrent(1, success_new=0.45)
    assert result.breakeven_delta_t == pytest.approx(-1.2, rel=1e-9)
    assert result.curve[-1]["delta_t"] == 2.0 and len(result.curve) == 101
    assert result.region[0]["success"] == 0.45
    # r = 0.25 would need dt* = -6 s, more than the 2 s the action takes: nan.
    assert math.isnan(_whatif_concurrent(1, success_new=0.25).breakeven_delta_t)
    # No change at all: break-even at 0.
    same = _whatif_concurrent(0)
    assert same.success_new == 0.5 and same.breakeven_delta_t == 0.0
    assert same.apr_base == pytest.approx(1 / 21, rel=1e-12)


@pytest.mark.parametrize(
    ("j", "kwargs", "message"),
    [
        (-1, {}, "SP0 does not exist; the plan has SP1..SP3"),
        (3, {}, "SP4 does not exist; the plan has SP1..SP3"),
        (1, {"success_new": 1.5}, "success_new=1.5 must lie in \\[0, 1\\]"),
        (1, {"success_new": -0.5}, "must lie in"),
        (1, {"success_new": 1.0, "max_delta": 0.0}, "max_delta=0.0 must be > 0 s"),
        (2, {"success_new": 0.9}, "SP3 ends without a detection action"),
    ],
)
def test_whatif_concurrent_refusals(j: int, kwargs: dict[str, float], message: str) -> None:
    with pytest.raises(AnalysisError, match=message):
        _whatif_concurrent(j, **kwargs)


def test_whatif_concurrent_accepts_r_of_zero_and_an_explicit_span() -> None:
    result = _whatif_concurrent(0, success_new=0.0, max_delta=3.0)
    assert result.success_new == 0.0 and result.curve[-1]["delta_t"] == 3.0
    assert all(p["apr"] == 0.0 for p in result.curve)  # nothing ever gets past SP1
    last = _whatif_concurrent(2)
    assert last.subplan == "SP3" and last.breakeven_delta_t == 0.0


def test_whatif_concurrent_respects_the_other_checks_of_the_sub_plan() -> None:
    """Figure 3.4: SP1 closes with A5 (r 0.95) and holds the absorbed A3 (r 0.97).

    Only A5 can change, so SP1 can reach at most r = 0.97; the region stops there.
    """
    from collabassess.api import whatif_for_spec
    from collabassess.engine.check import load_spec
    from collabassess.engine.concurrent import EvaluationOptions
    from tests.conftest import SPECS

    spec = load_spec(SPECS / "rrc-internal.yaml")
    options = EvaluationOptions(semantics="concurrent")
    with pytest.raises(
        AnalysisError,
        match=r"SP1 cannot reach r = 0\.99: its other detection actions already give 0\.97",
    ):
        whatif_for_spec(spec, "R2", 0, success=0.99, options=options)
    reachable = whatif_for_spec(spec, "R2", 0, success=0.96, options=options)
    assert reachable.success_base == pytest.approx(0.97 * 0.95, rel=1e-12)
    assert reachable.apr_new_at_zero > reachable.apr_base
    assert reachable.breakeven_delta_t > 0
    ceiling = [p["success"] for p in reachable.region]
    assert ceiling[0] == pytest.approx(0.97 * 0.95) and max(ceiling) <= 0.97 + 1e-12
    # The grid of 21 points up to the ceiling, and the target r = 0.96 itself.
    assert len(ceiling) == 2 + int((0.97 - 0.9215) / ((1 - 0.9215) / 20))
    assert 0.96 in ceiling and ceiling == sorted(ceiling)
    at_target = next(p for p in reachable.region if p["success"] == 0.96)
    assert at_target["breakeven_delta_t"] == reachable.breakeven_delta_t
    at_ceiling = whatif_for_spec(spec, "R2", 0, success=0.97, options=options)
    assert at_ceiling.apr_new_at_zero > reachable.apr_new_at_zero


def _montgomery_2x2() -> tuple[np.ndarray, np.ndarray]:
    cells = {(0, 0): [28, 25, 27], (1, 0): [36, 32, 32], (0, 1): [18, 19, 23], (1, 1): [31, 30, 29]}
    y = [v for values in cells.values() for v in values]
    levels = [cell for cell, values in cells.items() for _ in values]
    return np.array(y, float), np.array(levels, bool)


def test_every_table_field_of_a_replicated_2x2_by_hand() -> None:
    y, levels = _montgomery_2x2()
    result = factorial_anova(y, levels, ["A", "B"], response="yield", alpha=0.05)
    assert (result.response, result.factors, result.replicates, result.runs) == (
        "yield",
        ["A", "B"],
        3,
        12,
    )
    assert [t.term for t in result.terms] == ["A", "B", "A:B"]
    assert [t.df for t in result.terms] == [1, 1, 1]
    assert [t.mean_sq for t in result.terms] == [t.sum_sq for t in result.terms]
    assert result.error.df == 8
    assert result.error.sum_sq == pytest.approx(94 / 3, rel=1e-12)
    assert result.error.mean_sq == pytest.approx(94 / 24, rel=1e-12)
    assert result.total.df == 11 and result.total.sum_sq == pytest.approx(323.0, rel=1e-14)
    assert result.f_critical == pytest.approx(stats.f.ppf(0.95, 1, 8), rel=1e-12)
    assert (result.pooled, result.error_source, result.lenth, result.notes) == (
        [],
        "residual",
        None,
        [],
    )
    assert (result.alpha, result.rounded_to, result.method) == (0.05, None, "contrasts")
    # Full model: fitted values are the cell means.
    means = {(0, 0): 80 / 3, (1, 0): 100 / 3, (0, 1): 20.0, (1, 1): 30.0}
    expected_fit = [means[(int(a), int(b))] for a, b in levels]
    assert result.fitted == pytest.approx(expected_fit, rel=1e-13)
    assert result.residuals == pytest.approx(y - np.array(expected_fit), abs=1e-12)
    assert result.two_way_means == {
        "A:B": {
            "low,low": pytest.approx(80 / 3),
            "low,high": pytest.approx(20.0),
            "high,low": pytest.approx(100 / 3),
            "high,high": pytest.approx(30.0),
        }
    }


def test_pooling_a_term_moves_it_into_the_error() -> None:
    """Model A + B: SS_E = 94/3 + 25/3 on 9 df; fitted values from the additive model."""
    y, levels = _montgomery_2x2()
    result = factorial_anova(y, levels, ["A", "B"], terms=[("A",), ("B",)])
    assert result.pooled == ["A:B"]
    assert result.error_source == "residual + pooled terms"
    assert result.error.df == 9 and result.error.sum_sq == pytest.approx(119 / 3)
    assert result.notes == ["replicated design: residual error plus the pooled A:B"]
    assert result.f_critical == pytest.approx(stats.f.ppf(0.95, 1, 9), rel=1e-12)
    terms = {t.term: t for t in result.terms}
    assert pytest.approx((625 / 3) / (119 / 27), rel=1e-12) == terms["A"].F
    x_a, x_b = np.where(levels[:, 0], 1, -1), np.where(levels[:, 1], 1, -1)
    additive = y.mean() + 25 / 6 * x_a - 2.5 * x_b
    assert result.fitted == pytest.approx(additive, rel=1e-13)


def test_unreplicated_design_pools_its_highest_interaction() -> None:
    levels = np.array(list(itertools.product([False, True], repeat=3)))
    y = np.array([10.0, 14.0, 11.0, 19.0, 12.0, 13.0, 17.0, 24.0])
    result = factorial_anova(y, levels, ["A", "B", "C"])
    assert result.replicates == 1 and result.pooled == ["A:B:C"]
    assert result.error_source == "pooled interactions"
    assert result.error.df == 1
    assert result.notes[0].startswith("unreplicated design: the error term is the pooled A:B:C")
    assert result.lenth is not None and set(result.lenth.effects) == {
        "A",
        "B",
        "C",
        "A:B",
        "A:C",
        "B:C",
        "A:B:C",
    }
    x = np.where(levels, 1.0, -1.0)
    abc = float((y * x.prod(axis=1)).sum())
    assert result.error.sum_sq == pytest.approx(abc**2 / 8, rel=1e-12)
    with pytest.raises(AnalysisError, match="no degrees of freedom left for error"):
        factorial_anova(y, levels, ["A", "B", "C"], terms=all_terms(["A", "B", "C"]))


def test_zero_error_leaves_f_and_p_undefined() -> None:
    levels = np.array(list(itertools.product([False, True], repeat=2)) * 2)
    y = np.where(levels[:, 0], 5.0, 1.0)  # replicates agree exactly, B does nothing
    result = factorial_anova(y, levels, ["A", "B"])
    assert result.error.sum_sq == 0.0
    (note,) = [n for n in result.notes if "error sum of squares is zero" in n]
    assert "the replicates of every run agree exactly" in note  # not "the pooled terms"
    assert "Lenth" not in note and result.lenth is None and result.pooled == []
    for term in result.terms:
        assert (term.F, term.p, term.significant) == (None, None, None)
    assert {t.term: t.effect for t in result.terms} == {"A": 4.0, "B": 0.0, "A:B": 0.0}
    assert result.terms[0].percent_contribution == 100.0


@pytest.mark.parametrize(
    ("levels", "y", "message"),
    [
        ([[True, False], [True, True]], [1.0, 2.0], "factor 'A' takes only one level"),
        ([[True, False], [False, False], [True, True]], [1.0, 2.0, 3.0], "no run has A=off, B=on"),
        (
            [[True, False], [False, False], [True, True], [False, True], [True, True]],
            [1.0, 2.0, 3.0, 4.0, 5.0],
            "cells have between 1 and 2 runs",
        ),
        ([[True], [False]], [1.0, 2.0], "levels must have shape \\(2, 2\\), got \\(2, 1\\)"),
    ],
)
def test_designs_the_contrast_method_refuses(
    levels: list[list[bool]], y: list[float], message: str
) -> None:
    with pytest.raises(AnalysisError, match=message):
        factorial_anova(np.array(y), np.array(levels), ["A", "B"])


def test_anova_argument_checks() -> None:
    y, levels = _montgomery_2x2()
    with pytest.raises(AnalysisError, match="name at least one factor"):
        factorial_anova(y, levels[:, :0], [])
    for alpha in (0.0, 1.0):
        with pytest.raises(AnalysisError, match=r"alpha=.* must lie in \(0, 1\)"):
            factorial_anova(y, levels, ["A", "B"], alpha=alpha)


def test_terms_text_and_rounding() -> None:
    from collabassess.analysis.anova import parse_terms

    factors = ["SA", "SB", "SC"]
    assert parse_terms("SB:SA, SC*SA,SA:SB, ,SC", factors) == [("SA", "SB"), ("SA", "SC"), ("SC",)]
    with pytest.raises(
        AnalysisError,
        match=r"^terms='SA,SD' names 'SD', which is not one of the factors SA, SB, SC$",
    ) as refused:
        parse_terms("SA,SD", factors)
    assert refused.value.parameter == "terms"
    with pytest.raises(AnalysisError, match="repeats a factor"):
        parse_terms("SA:SA", factors)
    with pytest.raises(AnalysisError, match="names no term"):
        parse_terms(" , ", factors)
    assert all_terms(["A", "B", "C"]) == [
        ("A",),
        ("B",),
        ("C",),
        ("A", "B"),
        ("A", "C"),
        ("B", "C"),
        ("A", "B", "C"),
    ]
    assert round_half_up(0.0315, 3) == 0.032 and round_half_up(2.5, 0) == 3.0
    assert round_half_up(-0.0315, 3) == -0.032 and round_half_up(0.0314999, 3) == 0.031


#: Two arms then a joint action: one cycle is max(A, B) + K.  The spec says cv 0.5;
#: the options say 1 (exponential), where E[max(A, B)] = 1 + 2 - 1/(1 + 1/2) = 7/3.
FORK_SPEC = """
version: 1
task: {name: fork, goal: Two arms then a joint action.}
defaults: {cv: 0.5}
agents:
  R2: {type: robot, manipulators: [left, right], cost_per_second: 0.004, investment: 90000}
actions:
  S: {kind: setup, time: 1.0}
  T: {kind: troubleshooting, time: 1.0}
  A: {time: 1.0}
  B: {time: 2.0}
  K: {time: 1.0}
task_plans:
  R2: {agent: R2, pattern: rrc-internal, lanes: {left: [A, K], right: [B, K]}}
"""


def test_whatif_concurrent_uses_the_options_of_the_call() -> None:
    """cv = 1 from the options (not the spec's 0.5): APR = 1 / (7/3 + 1) = 0.3."""
    from collabassess.analysis.whatif_concurrent import whatif_concurrent
    from collabassess.engine.check import load_spec_text
    from collabassess.engine.concurrent import EvaluationOptions
    from collabassess.engine.select import select_variant
    from collabassess.exception import ChainError

    chosen = select_variant(load_spec_text(FORK_SPEC, "fork.yaml"), "R2", None)
    exponential = EvaluationOptions(semantics="concurrent", cv=1.0)
    result = whatif_concurrent(chosen, 0, options=exponential)
    assert result.apr_base == pytest.approx(0.3, rel=1e-12)
    assert result.breakeven_delta_t == 0.0
    # Without options the spec's cv 0.5 (Erlang 4) applies: E[max] is smaller, APR larger.
    default = whatif_concurrent(chosen, 0)
    assert 1 / 3 > default.apr_base > 0.3
    # A state limit below the product chain's size does not refuse: the plan is solved by
    # parts, and its fork of two parallel chains needs no product chain at all.
    by_parts = EvaluationOptions(semantics="concurrent", max_states=3, method="exact")
    small = whatif_concurrent(chosen, 0, options=by_parts)
    assert small.apr_base == pytest.approx(default.apr_base, rel=1e-10)
    with pytest.raises(ChainError, match="states"):
        EvaluationOptions(semantics="concurrent", max_states=2)


def test_whatif_concurrent_on_a_sub_plan_that_never_succeeds() -> None:
    """SP1 = A with r = 0: A is the only check, so any r can be reached by changing it;
    a check with r = 0 beside the target makes every other r unreachable."""
    from collabassess.api import whatif_for_spec
    from collabassess.engine.check import load_spec_text
    from collabassess.engine.concurrent import EvaluationOptions

    options = EvaluationOptions(semantics="concurrent")
    spec = load_spec_text(
        WHATIF_SPEC.replace(
            "success: 0.5, detection: true}\n  B", "success: 0.0, detection: true}\n  B", 1
        ),
        "zero.yaml",
    )
    result = whatif_for_spec(spec, "P", 0, success=0.5, options=options)
    assert result.success_base == 0.0 and result.apr_base == 0.0
    assert result.apr_new_at_zero == pytest.approx(1 / 21, rel=1e-12)
    assert math.isinf(result.breakeven_delta_t)  # any extra time beats an APR of 0
    assert result.curve[-1]["delta_t"] == 1.0  # no finite break-even: the span is tau_1
    rrc = load_spec_text(
        (SPECS / "rrc-internal.yaml").read_text().replace("success: 0.97", "success: 0.0"),
        "rrc.yaml",
    )
    with pytest.raises(
        AnalysisError,
        match=r"SP1 cannot reach r = 0\.5: its other detection actions already give 0",
    ):
        whatif_for_spec(rrc, "R2", 0, success=0.5, options=options)


def test_a_p_value_equal_to_alpha_is_significant() -> None:
    """p <= alpha rejects: run once, then again at alpha = that p."""
    a, b = np.array([1.0, 2.2, 2.9, 4.1]), np.array([2.0, 3.1, 3.5, 5.5])
    for test in (
        lambda alpha: two_sample(a, b, alpha=alpha),
        lambda alpha: two_sample(a, b, welch=True, alpha=alpha),
        lambda alpha: paired(a, b, alpha=alpha),
    ):
        p = test(0.05).p
        at = test(p)
        assert at.significant is True and at.verdict == "differs"
        above = test(p * (1 - 1e-9))
        assert above.significant is False and above.verdict == SAME


def test_paired_differences_smaller_than_one() -> None:
    a, b = np.array([1.0, 1.2, 1.5]), np.array([1.1, 1.0, 1.6])
    d = a - b
    result = paired(a, b)
    assert result.t == pytest.approx(d.mean() / (d.std(ddof=1) / math.sqrt(3)), rel=1e-12)
    assert result.cohen_d == pytest.approx(d.mean() / d.std(ddof=1), rel=1e-12)
    assert result.p == pytest.approx(stats.ttest_rel(a, b).pvalue, rel=1e-12)


def test_an_undefined_statistic_is_refused() -> None:
    with pytest.raises(AnalysisError, match=r"the test statistic is undefined|must be finite"):
        from_stats(float("nan"), 1.0, 5, 0.0, 1.0, 5)


def test_an_incomplete_design_names_its_missing_cell() -> None:
    """Three factors: the missing run is A on, B off, C off (cell 4 of 0..7)."""
    cells = [c for c in itertools.product([False, True], repeat=3) if c != (True, False, False)]
    levels = np.array(cells * 2)
    with pytest.raises(AnalysisError, match="no run has A=on, B=off, C=off"):
        factorial_anova(np.arange(len(levels), dtype=float), levels, ["A", "B", "C"])


def test_whatif_when_the_base_never_yields() -> None:
    """r = (0, 1/2, 1): the base APR is 0, so any r_1 > 0 pays off at any extra time
    (dt* = inf, the curve spans tau_1); changing SP2 cannot help (nan)."""
    tau, r = np.array([1.0, 2.0, 1.0]), np.array([0.0, 0.5, 1.0])
    first = whatif(tau, r, 1.0, 3.0, 0, success_new=1.0)
    assert first.apr_base == 0.0 and math.isinf(first.breakeven_delta_t)
    assert first.curve[-1]["delta_t"] == 1.0
    assert first.apr_new_at_zero == pytest.approx(0.5 / (1 + 2 + 1 / 2 + 1 / 2 * 4), rel=1e-15)
    second = whatif(tau, r, 1.0, 3.0, 1, success_new=1.0)
    assert math.isnan(second.breakeven_delta_t) and second.curve[-1]["delta_t"] == 2.0
    assert math.isnan(second.region[0]["breakeven_delta_t"])


def test_whatif_span_is_twice_the_break_even_when_that_is_longer() -> None:
    """SP1 with r_1 = 0.58: dt* = 10 (0.58) - 5 = 0.8 s, so the curve spans 1.6 s > tau_1."""
    tau, r = np.array([1.0, 2.0, 1.0]), np.array([0.5, 0.5, 1.0])
    result = whatif(tau, r, 1.0, 3.0, 0, success_new=0.58)
    assert result.breakeven_delta_t == pytest.approx(0.8, rel=1e-12)
    assert result.curve[-1]["delta_t"] == pytest.approx(1.6, rel=1e-12)
    concurrent = _whatif_concurrent(0, success_new=0.58)
    assert concurrent.breakeven_delta_t == pytest.approx(0.8, rel=1e-9)
    assert concurrent.curve[-1]["delta_t"] == pytest.approx(1.6, rel=1e-9)
    assert (concurrent.task_plan, concurrent.variant) == ("P", {})


def test_whatif_reads_integer_information_as_floats() -> None:
    exact = whatif(np.array([1.0, 2.0, 1.0]), np.array([1.0, 1.0, 1.0]), 1.0, 3.0, 1, 0.5)
    ints = whatif([1, 2, 1], [1, 1, 1], 1, 3, 1, 0.5)
    assert ints.breakeven_delta_t == exact.breakeven_delta_t
    assert ints.curve == exact.curve and ints.success_new == 0.5


def test_lenth_every_field_by_hand() -> None:
    """|e| = 1, 2, 4, 11.25: s0 = 1.5 * 3 = 4.5 and 11.25 = 2.5 s0 exactly is trimmed
    (|e| < 2.5 s0), so PSE = 1.5 * median(1, 2, 4) = 3 (with it, 4.5); d = 4/3."""
    from collabassess.analysis.anova import lenth_summary

    effects = {"A": 1.0, "B": -2.0, "C": 4.0, "A:B": -11.25}
    summary = lenth_summary(effects, 0.05)
    assert summary.pse == 3.0 and summary.df == pytest.approx(4 / 3)
    assert summary.margin_of_error == pytest.approx(stats.t.ppf(0.975, 4 / 3) * 3, rel=1e-12)
    gamma = (1 + 0.95**0.25) / 2
    assert summary.simultaneous_margin_of_error == pytest.approx(
        stats.t.ppf(gamma, 4 / 3) * 3, rel=1e-12
    )
    for name, value in effects.items():
        entry = summary.effects[name]
        assert entry.effect == value
        assert entry.t == pytest.approx(abs(value) / 3, rel=1e-15)
        assert entry.p == pytest.approx(2 * stats.t.sf(abs(value) / 3, 4 / 3), rel=1e-12)
    # Effects below 1 keep their t (PSE 0.03): the scale does not matter.
    small = lenth_summary({k: v / 100 for k, v in effects.items()}, 0.05)
    assert small.pse == pytest.approx(0.03, rel=1e-15)
    assert small.effects["C"].t == pytest.approx(4 / 3, rel=1e-12)


def test_lenth_without_effects_or_without_spread() -> None:
    from collabassess.analysis.anova import lenth_summary

    none = lenth_summary({}, 0.05)
    assert (none.pse, none.df, none.effects) == (0.0, 0.0, {})
    assert math.isnan(none.margin_of_error) and math.isnan(none.simultaneous_margin_of_error)
    flat = lenth_summary({"A": 0.0, "B": 0.0, "C": 0.0}, 0.05)
    assert flat.pse == 0.0 and flat.margin_of_error == 0.0
    assert all(e.t is None and e.p is None for e in flat.effects.values())


def test_ttest_group_12_is_12_alone_where_rows_of_both_12_and_hash_12_exist(tmp_path: Path) -> None:
    """``--a 12`` used to take the rows of ``12`` and of ``#12`` as one sample (t = 0, p = 1)."""
    csv = tmp_path / "groups.csv"
    csv.write_text("g,y\n12,1\n12,2\n#12,5\n#12,6\nb,3\nb,4\n")
    for label, sample in (("12", [1.0, 2.0]), ("#12", [5.0, 6.0])):
        doc = json.loads(
            run_cli(
                "ttest",
                str(csv),
                "--response",
                "y",
                "--group",
                "g",
                "--a",
                label,
                "--b",
                "b",
                "-f",
                "json",
            ).stdout
        )
        oracle = stats.ttest_ind(sample, [3.0, 4.0], equal_var=True)
        assert doc["n_a"] == 2 and doc["t"] == pytest.approx(oracle.statistic, rel=1e-12)
        assert doc["p"] == pytest.approx(oracle.pvalue, rel=1e-10)
    only_hash = tmp_path / "hash.csv"
    only_hash.write_text("g,y\n#12,5\n#12,6\nb,3\nb,4\n")
    doc = json.loads(
        run_cli(
            "ttest",
            str(only_hash),
            "--response",
            "y",
            "--group",
            "g",
            "--a",
            "12",
            "--b",
            "b",
            "-f",
            "json",
        ).stdout
    )
    assert doc["n_a"] == 2 and doc["mean_a"] == 5.5  # 12 for #12, as the shell needs


def test_zero_error_of_an_unreplicated_design_is_the_pooled_terms_fitting() -> None:
    """y = 1, 5, 1, 5: the pooled A:B is exactly 0, so the error is; Lenth judges A and B."""
    levels = np.array([[False, False], [True, False], [False, True], [True, True]])
    result = factorial_anova(np.array([1.0, 5.0, 1.0, 5.0]), levels, ["A", "B"])
    (note,) = [n for n in result.notes if "error sum of squares is zero" in n]
    assert "(the pooled terms fit exactly); judge the effects by size or Lenth's margin" in note
    assert result.lenth is not None and set(result.lenth.effects) == {"A", "B", "A:B"}


def test_lenth_needs_three_effects(tmp_path: Path) -> None:
    """Lenth's reference t has m/3 df: 2 effects (df 0.67) are not judged, 3 are."""
    from collabassess.analysis.anova import lenth_if_enough, lenth_summary

    notes: list[str] = []
    assert lenth_if_enough({"A": 1.0, "B": 2.0}, 0.05, notes) is None
    assert notes == [
        "2 effect(s) are too few for Lenth's method (it needs 3: its reference t has m/3 "
        "degrees of freedom), so the effects are not judged: add runs"
    ]
    three = {"A": 1.0, "B": 2.0, "C": 4.0}
    assert lenth_if_enough(three, 0.05, []) == lenth_summary(three, 0.05)
    csv = tmp_path / "incomplete.csv"
    csv.write_text("SA,SB,y\noff,off,1.0\non,on,2.5\noff,on,1.7\n")
    refused = run_cli("anova", str(csv), "--factors", "SA,SB", "--response", "y")
    assert refused.returncode == 2
    assert "can estimate SA,SB only with no run left over to judge them by (3 runs for 3" in (
        refused.stderr
    )
    doc = json.loads(
        run_cli(
            "anova",
            str(csv),
            "--factors",
            "SA,SB",
            "--response",
            "y",
            "--terms",
            "SA,SB",
            "-f",
            "json",
        ).stdout
    )
    assert doc["lenth"] is None
    assert any("2 effect(s) are too few for Lenth's method" in n for n in doc["notes"])


def test_ttest_of_a_group_with_one_row_is_refused_at_that_row(tmp_path: Path) -> None:
    csv = tmp_path / "one.csv"
    csv.write_text("g,y\nb,3\na,1\nb,4\n")
    done = run_cli("ttest", str(csv), "--response", "y", "--group", "g", "--a", "a", "--b", "b")
    assert done.returncode == 2
    assert f"{csv}:3:1: g: error[single-value]: g = 'a' has one row" in done.stderr
    assert "hint: give 'a' at least two rows (run it again)" in done.stderr
