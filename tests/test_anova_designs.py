"""ANOVA beyond the tidy 2^k: published textbook examples, statsmodels as the second oracle.

Sources (values printed there, to the digits printed):
- M5.1: Montgomery, Design and Analysis of Experiments, 8th ed., Example 5.1 (battery
  life, material x temperature, 3 x 3 with 4 replicates): tests/test_anova_reference.py.
- M6.2: ibid., Example 6.2 (filtration rate, unreplicated 2^4), its effect estimates.
- M6.CP: ibid., section 6.8, the 2^2 design with five centre points (process yield,
  time 30/40 min, temperature 150/160 degrees).
- M7.1: ibid., Example 7.1 (the 2^2 chemical process in three blocks of one replicate).
- M7.2: ibid., Example 7.2 (M6.2 in two blocks, ABCD confounded, block 1 lowered by 20).
- M8.1: ibid., Example 8.1 (the half fraction of M6.2 with I = ABCD).
"""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import numpy as np
import pytest

from tests.conftest import run_cli

FILTRATION = {
    "(1)": 45, "a": 71, "b": 48, "ab": 65, "c": 68, "ac": 60, "bc": 80, "abc": 65,
    "d": 43, "ad": 100, "bd": 45, "abd": 104, "cd": 75, "acd": 86, "bcd": 70, "abcd": 96,
}  # fmt: skip
BATTERY = {
    ("1", "15"): [130, 155, 74, 180], ("1", "70"): [34, 40, 80, 75],
    ("1", "125"): [20, 70, 82, 58], ("2", "15"): [150, 188, 159, 126],
    ("2", "70"): [136, 122, 106, 115], ("2", "125"): [25, 70, 58, 45],
    ("3", "15"): [138, 110, 168, 160], ("3", "70"): [174, 120, 150, 139],
    ("3", "125"): [96, 104, 82, 60],
}  # fmt: skip


def _write(path: Path, header: str, rows: list[tuple[object, ...]]) -> Path:
    path.write_text(header + "\n" + "".join(",".join(map(str, r)) + "\n" for r in rows))
    return path


def _anova(*args: str) -> dict:
    result = run_cli("anova", *args, "-f", "json")
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout)


def _terms(document: dict) -> dict[str, dict]:
    return {t["term"]: t for t in document["terms"]}


def _filtration_rows(run_names: list[str], shift=lambda signs: 0) -> list[tuple[object, ...]]:
    rows = []
    for name in run_names:
        signs = {f: (1 if f.lower() in name else -1) for f in "ABCD"}
        rows.append((*signs.values(), FILTRATION[name] + shift(signs)))
    return rows


def test_centre_points_in_natural_units_match_montgomery_6_8(tmp_path: Path) -> None:
    rows = [(30, 150, 39.3), (40, 150, 40.9), (30, 160, 40.0), (40, 160, 41.5)]
    rows += [(35, 155, v) for v in (40.3, 40.5, 40.7, 40.2, 40.6)]
    path = _write(tmp_path / "yield.csv", "time,temp,yield", rows)
    document = _anova(str(path), "--factors", "time,temp", "--response", "yield")
    terms = _terms(document)
    assert [round(terms[t]["sum_sq"], 4) for t in ("time", "temp", "time:temp")] == [
        2.4025, 0.4225, 0.0025,
    ]  # fmt: skip
    assert round(document["curvature"]["sum_sq"], 4) == 0.0027
    assert document["error"]["df"] == 4 and round(document["error"]["sum_sq"], 4) == 0.1720
    assert document["pure_error"]["df"] == 4 and document["centre_points"] == 5
    assert document["coding"]["time"] == {
        "levels": ["30", "40"], "read_as": "numbers", "kind": "two-level", "low": "30",
        "high": "40", "midpoint": 35.0, "half_range": 5.0,
    }  # fmt: skip
    # Natural-unit coefficients give the coded model's predictions at every factorial run.
    coded, natural = document["coefficients"], document["natural_coefficients"]
    for time, temp, _ in rows[:4]:
        x1, x2 = (time - 35) / 5, (temp - 155) / 5
        by_coded = coded["Intercept"] + coded["time"] * x1 + coded["temp"] * x2
        by_coded += coded["time:temp"] * x1 * x2
        by_natural = natural["Intercept"] + natural["time"] * time + natural["temp"] * temp
        by_natural += natural["time:temp"] * time * temp
        assert by_natural == pytest.approx(by_coded, abs=1e-9)


def test_blocks_match_montgomery_7_1(tmp_path: Path) -> None:
    cells = {(-1, -1): [28, 25, 27], (1, -1): [36, 32, 32], (-1, 1): [18, 19, 23],
             (1, 1): [31, 30, 29]}  # fmt: skip
    rows = [(a, b, block + 1, values[block]) for (a, b), values in cells.items()
            for block in range(3)]  # fmt: skip
    path = _write(tmp_path / "blocks.csv", "A,B,replicate,y", rows)
    document = _anova(str(path), "--factors", "A,B", "--response", "y", "--block", "replicate")
    terms = _terms(document)
    assert round(document["block"]["sum_sq"], 2) == 6.50 and document["block"]["df"] == 2
    assert [round(terms[t]["sum_sq"], 2) for t in ("A", "B", "A:B")] == [208.33, 75.00, 8.33]
    assert document["error"]["df"] == 6 and round(document["error"]["sum_sq"], 2) == 24.83


def test_an_interaction_confounded_with_blocks_matches_montgomery_7_2(tmp_path: Path) -> None:
    lowered = lambda s: -20 if np.prod(list(s.values())) > 0 else 0  # noqa: E731
    rows = [
        (*r[:4], 1 if np.prod(r[:4]) > 0 else 2, r[4])
        for r in _filtration_rows(list(FILTRATION), lowered)
    ]
    path = _write(tmp_path / "blocked.csv", "A,B,C,D,block,rate", rows)
    document = _anova(str(path), "--factors", "A,B,C,D", "--response", "rate", "--block", "block")
    assert document["confounded"] == ["A:B:C:D"]
    assert document["block"]["sum_sq"] == pytest.approx(1387.5625, abs=1e-9)
    effects = {t: e["effect"] for t, e in _terms(document).items()}
    for term, value in {
        "A": 21.625,
        "C": 9.875,
        "D": 14.625,
        "A:C": -18.125,
        "A:D": 16.625,
    }.items():
        assert effects[term] == pytest.approx(value, abs=1e-9)  # unchanged by the blocks


def test_a_regular_half_fraction_matches_montgomery_8_1(tmp_path: Path) -> None:
    half = ["(1)", "ad", "bd", "ab", "cd", "ac", "bc", "abcd"]
    path = _write(tmp_path / "half.csv", "A,B,C,D,rate", _filtration_rows(half))
    document = _anova(str(path), "--factors", "A,B,C,D", "--response", "rate")
    assert document["defining_relation"] == ["A:B:C:D"]
    assert ["A:B", "C:D"] in document["aliases"] and ["A", "B:C:D"] in document["aliases"]
    effects = {t: e["effect"] for t, e in _terms(document).items()}
    published = {"A": 19.0, "B": 1.5, "C": 14.0, "D": 16.5, "A:B": -1.0, "A:C": -18.5,
                 "A:D": 19.0}  # fmt: skip
    assert effects == pytest.approx(published, abs=1e-9)
    refused = run_cli("anova", str(path), "--factors", "A,B,C,D", "--response", "rate",
                      "--terms", "A,B,C:D,A:B")  # fmt: skip
    assert refused.returncode == 2 and "C:D and A:B are aliased" in refused.stderr
    assert "A:B = C:D" in refused.stderr


def test_lenth_on_montgomery_6_2(tmp_path: Path) -> None:
    path = _write(tmp_path / "full.csv", "A,B,C,D,rate", _filtration_rows(list(FILTRATION)))
    document = _anova(str(path), "--factors", "A,B,C,D", "--response", "rate")
    lenth = document["lenth"]
    # M6.2 worked with Lenth's method: PSE = 2.625, ME = 6.75, SME = 13.7 (t tables).
    assert lenth["pse"] == pytest.approx(2.625, abs=1e-12)
    assert round(lenth["margin_of_error"], 2) == 6.75  # t(0.975; 5) PSE
    assert abs(lenth["simultaneous_margin_of_error"] - 13.70) < 0.01  # t(gamma; 5) PSE
    assert lenth["effects"]["A"]["p"] < 0.01 < lenth["effects"]["B"]["p"]
    effects = {t: e["effect"] for t, e in _terms(document).items()}
    assert effects["A"] == 21.625 and effects["A:C"] == -18.125  # M6.2's table
    assert document["method"] == "contrasts"


def test_unbalanced_sums_of_squares_match_statsmodels_for_each_type(tmp_path: Path) -> None:
    import pandas as pd
    import statsmodels.formula.api as smf
    from statsmodels.stats.anova import anova_lm

    rows = [(m, t, v) for (m, t), values in BATTERY.items() for v in values]
    del rows[0], rows[5], rows[17]  # three runs lost: cells of 3 and 4 runs
    path = _write(tmp_path / "unbalanced.csv", "material,temperature,life", rows)
    frame = pd.DataFrame(rows, columns=["m", "t", "life"])
    fit = smf.ols("life ~ C(m, Sum) * C(t, Sum)", data=frame).fit()
    for ss_type in (1, 2, 3):
        document = _anova(str(path), "--factors", "material,temperature", "--response",
                          "life", "--ss-type", str(ss_type))  # fmt: skip
        oracle = anova_lm(fit, typ=ss_type)
        ours = [t["sum_sq"] for t in document["terms"]]
        expected = [oracle.loc[name, "sum_sq"] for name in
                    ("C(m, Sum)", "C(t, Sum)", "C(m, Sum):C(t, Sum)")]  # fmt: skip
        assert ours == pytest.approx(expected, rel=1e-12)
        assert document["ss_type"] == ss_type and f"type {ss_type}" in document["method"]
    assert document["error"]["df"] == 24


def test_contrasts_and_least_squares_agree_where_both_apply() -> None:
    from collabassess.analysis.anova import factorial_anova
    from collabassess.analysis.design import code_design
    from collabassess.analysis.linear_anova import least_squares_anova

    rng = np.random.default_rng(1)
    levels = np.array(list(itertools.product([0, 1], repeat=3)) * 3, dtype=bool)
    y = rng.normal(10, 2, len(levels))
    columns = {f: [str(int(v)) for v in levels[:, j]] for j, f in enumerate("ABC")}
    by_contrasts = factorial_anova(y, levels, list("ABC"))
    by_least_squares = least_squares_anova(y, code_design(columns, list("ABC")))
    for a, b in zip(by_contrasts.terms, by_least_squares.terms, strict=True):
        assert a.term == b.term
        for key in ("sum_sq", "F", "p", "effect", "mean_on", "mean_off"):
            assert getattr(a, key) == pytest.approx(getattr(b, key), abs=1e-9)
    assert by_contrasts.error.sum_sq == pytest.approx(by_least_squares.error.sum_sq, 1e-9)


def test_subsamples_are_averaged_per_unit(tmp_path: Path) -> None:
    rows = []
    for unit, ((m, t), values) in enumerate((k, v) for k, vs in BATTERY.items() for v in [vs]):
        for replicate, value in enumerate(values):
            for offset in (-1.5, 1.5):  # two measurements of each battery
                rows.append((f"u{unit}-{replicate}", m, t, value + offset))
    path = _write(tmp_path / "sub.csv", "unit,material,temperature,life", rows)
    document = _anova(str(path), "--factors", "material,temperature", "--response", "life",
                      "--average-by", "unit")  # fmt: skip
    assert round(_terms(document)["material"]["sum_sq"], 2) == 10683.72
    assert document["error"]["df"] == 27 and document["averaged_by"] == "unit"
    assert any("averaged over the 72 rows of 36 units" in n for n in document["notes"])
    rows[1] = (rows[1][0], "2", *rows[1][2:])  # one measurement says another material
    _write(path, "unit,material,temperature,life", rows)
    refused = run_cli("anova", str(path), "--factors", "material,temperature", "--response",
                      "life", "--average-by", "unit")  # fmt: skip
    assert refused.returncode == 2
    assert "sub.csv:3" in refused.stderr and "unit 'u0-0' has several values" in refused.stderr


def test_levels_words_and_refusals_name_the_row(tmp_path: Path) -> None:
    rows = [("4", "low", 1.0), ("6", "low", 2.0), ("4", "high", 3.5), ("6", "high", 4.0)] * 2
    path = _write(tmp_path / "words.csv", "current,resistance,y", rows)
    document = _anova(str(path), "--factors", "current,resistance", "--response", "y")
    assert document["coding"]["resistance"]["low"] == "low"
    assert _terms(document)["resistance"]["effect"] == pytest.approx(2.25)
    flipped = _anova(str(path), "--factors", "current,resistance", "--response", "y",
                     "--levels", "resistance=high:low")  # fmt: skip
    assert _terms(flipped)["resistance"]["effect"] == pytest.approx(-2.25)
    rows[5] = ("4.5", "low", 1.0)
    _write(path, "current,resistance,y", rows)
    refused = run_cli("anova", str(path), "--factors", "current,resistance", "--response", "y",
                      "--levels", "current=4:6")  # fmt: skip
    assert refused.returncode == 2 and "words.csv:7" in refused.stderr
    assert "'4.5' is neither level of current (4, 6) or the midpoint 5" in refused.stderr
    rows[5] = ("4", "C:\\z", 1.0)  # a backslash is shown once, as typed
    _write(path, "current,resistance,y", rows)
    refused = run_cli("anova", str(path), "--factors", "current,resistance", "--response", "y",
                      "--levels", "resistance=low:high")  # fmt: skip
    assert "words.csv:7" in refused.stderr, refused.stderr
    assert "'C:\\z' is neither level of resistance (low, high)" in refused.stderr


def test_a_coded_zero_is_a_third_level_unless_the_whole_run_is_a_centre_point(
    tmp_path: Path,
) -> None:
    rows = [(a, b, float(i)) for i, (a, b) in enumerate(itertools.product([-1, 0, 1], [-1, 1]))]
    rows += [(a, b, y + 0.5) for a, b, y in rows]
    path = _write(tmp_path / "three.csv", "A,B,y", rows)
    document = _anova(str(path), "--factors", "A,B", "--response", "y")
    assert _terms(document)["A"]["df"] == 2 and document["centre_points"] == 0
    assert any("A is a three-level factor" in n for n in document["notes"])
    missing = [r for r in rows if not (r[0] == 0 and r[1] == 1)]
    _write(path, "A,B,y", missing)
    refused = run_cli("anova", str(path), "--factors", "A,B", "--response", "y")
    assert refused.returncode == 2 and "no run has A=0, B=1 (0 runs in that cell)" in refused.stderr


def test_an_incomplete_two_level_design_is_fitted_and_says_which_cell_is_missing(
    tmp_path: Path,
) -> None:
    rows = [r for r in _filtration_rows(list(FILTRATION)) if r[:4] != (1, 1, 1, 1)]
    path = _write(tmp_path / "missing.csv", "A,B,C,D,rate", rows)
    document = _anova(str(path), "--factors", "A,B,C,D", "--response", "rate")
    note = next(n for n in document["notes"] if n.startswith("incomplete design"))
    assert "0 runs at A=1, B=1, C=1, D=1" in note and "least squares" in note
    assert document["error"]["df"] >= 1


def test_plots_of_each_kind_of_design(tmp_path: Path) -> None:
    rows = [(30, 150, 39.3), (40, 150, 40.9), (30, 160, 40.0), (40, 160, 41.5)]
    rows += [(35, 155, v) for v in (40.3, 40.5, 40.7, 40.2, 40.6)]
    path = _write(tmp_path / "yield.csv", "time,temp,yield", rows)
    folder = tmp_path / "plots"
    done = run_cli("anova", str(path), "--factors", "time,temp", "--response", "yield",
                   "--plot", str(folder), "-q")  # fmt: skip
    assert done.returncode == 0, done.stderr
    expected = {"normal_effects", "half_normal", "pareto", "pareto_standardised",
                "main_effects", "interactions", "residuals"}  # fmt: skip
    assert {p.stem for p in folder.iterdir()} == expected
    assert all(p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for p in folder.iterdir())
    battery = [(m, t, v) for (m, t), values in BATTERY.items() for v in values]
    path = _write(tmp_path / "battery.csv", "material,temperature,life", battery)
    three = tmp_path / "three"
    done = run_cli("anova", str(path), "--factors", "material,temperature", "--response",
                   "life", "--plot", str(three), "-q")  # fmt: skip
    assert done.returncode == 0 and {p.stem for p in three.iterdir()} == {"residuals"}


def test_a_study_group_of_unequal_replicates_gets_the_least_squares_anova() -> None:
    """report --data analyses a group as the anova command does: least squares (type 3,
    held to statsmodels) when replicates differ, contrasts when the 2^2 is balanced; and
    a note where an effect and the raw means on vs off point opposite ways."""
    import pandas as pd
    import statsmodels.formula.api as smf
    from statsmodels.stats.anova import anova_lm

    from collabassess.analysis.anova import factorial_anova
    from collabassess.analysis.study import _group_anova

    # A lowers the APR at either level of B, but is on mostly where B is off (high APR).
    cells = {(False, False): [0.121], (True, False): [0.112, 0.108, 0.111, 0.109],
             (False, True): [0.061, 0.058, 0.062, 0.059], (True, True): [0.050]}  # fmt: skip
    levels = np.array([k for k, v in cells.items() for _ in v], dtype=bool)
    y = np.array([x for v in cells.values() for x in v])
    result = _group_anova(y, levels, ["A", "B"], 0.05)
    assert result.method.startswith("least squares")
    frame = pd.DataFrame({"A": levels[:, 0], "B": levels[:, 1], "apr": y})
    oracle = anova_lm(smf.ols("apr ~ C(A, Sum) * C(B, Sum)", data=frame).fit(), typ=3)
    expected = [oracle.loc[n, "F"] for n in ("C(A, Sum)", "C(B, Sum)", "C(A, Sum):C(B, Sum)")]
    assert [t.F for t in result.terms] == pytest.approx(expected, rel=1e-10)
    a = result.terms[0]
    assert a.effect is not None and a.mean_on is not None and a.mean_off is not None
    assert a.effect * (a.mean_on - a.mean_off) < 0  # the design makes them disagree
    assert any(n.startswith("A: the effect") and "differ in sign" in n for n in result.notes)
    assert not any(n.startswith("factors read as") for n in result.notes)
    balanced = np.array([k for k in cells for _ in range(2)], dtype=bool)
    yb = np.arange(8, dtype=float) / 10 + 0.05
    by_contrasts = factorial_anova(yb, balanced, ["A", "B"], response="apr")
    assert _group_anova(yb, balanced, ["A", "B"], 0.05) == by_contrasts


def test_one_level_spelled_several_ways_is_one_level(tmp_path: Path) -> None:
    """on / On / 1 are one level, as the experiment CSV reads them: not a third level."""
    y = [1.0, 2.0, 3.5, 4.0, 1.2, 2.1, 3.2, 4.4]
    plain = [("off", "off"), ("on", "off"), ("off", "on"), ("on", "on")] * 2
    mixed = [("off", "0"), ("On", "off"), ("0", "on"), ("1", "yes")] * 2
    tables = []
    for name, levels in (("plain", plain), ("mixed", mixed)):
        rows = [(a, b, v) for (a, b), v in zip(levels, y, strict=True)]
        path = _write(tmp_path / f"{name}.csv", "A,B,y", rows)
        tables.append(_anova(str(path), "--factors", "A,B", "--response", "y"))
    plain_terms, mixed_terms = (_terms(t) for t in tables)
    assert [t["df"] for t in mixed_terms.values()] == [1, 1, 1]
    for term in ("A", "B", "A:B"):
        assert mixed_terms[term]["F"] == pytest.approx(plain_terms[term]["F"], rel=1e-12)
        assert mixed_terms[term]["effect"] == pytest.approx(plain_terms[term]["effect"], rel=1e-12)
    assert "A: 'off', 'On', '0', '1' read as two levels, 'off' and 'On'" in tables[1]["notes"]
