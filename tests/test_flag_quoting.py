"""A value the library quotes comes back quoted as a shell needs it, so the hint pastes back."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.conftest import run_cli
from tests.test_library_messages import _factorial_csv


@pytest.mark.parametrize(
    ("terms", "said"),
    [
        (" , ", "error: --terms ' , ' names no term\n"),
        ("A,B:B", "error: --terms A,B:B repeats a factor in the term 'B:B'; "),
        ("A*A", "error: --terms 'A*A' repeats a factor in the term 'A*A'; "),
    ],
)
def test_the_terms_flag_is_shown_as_it_would_be_typed(
    tmp_path: Path, terms: str, said: str
) -> None:
    csv = _factorial_csv(tmp_path)
    result = run_cli("anova", str(csv), "--factors", "A,B", "--response", "y", "--terms", terms)
    assert result.returncode == 2, result.stderr
    assert said in result.stderr, result.stderr
    assert "terms=" not in result.stderr and "Traceback" not in result.stderr


def test_a_backslash_comes_back_as_typed(tmp_path: Path) -> None:
    """The library's message holds the value's repr; the hint holds the value itself."""
    csv = _factorial_csv(tmp_path)
    where = "C:\\runs\tnow"  # a backslash and a tab
    result = run_cli("anova", str(csv), "--factors", "A,B", "--response", "y", "--where", where)
    assert result.returncode == 2, result.stderr
    assert "cannot read --where 'C:\\runs\tnow'\n" in result.stderr, result.stderr


@pytest.mark.parametrize("command", ["ttest", "anova", "compare"])
def test_a_where_that_keeps_no_row_is_blamed_on_itself(command: str) -> None:
    """Not "no row has supp = 'OJ'" further on: the filter left nothing, and says what is there."""
    csv = "tests/fixtures/anova/toothgrowth.csv"
    args = {
        "ttest": ["--response", "len", "--group", "supp", "--a", "OJ", "--b", "VC"],
        "anova": ["--factors", "supp,dose", "--response", "len"],
        "compare": ["--response", "len", "--by", "supp"],
    }[command]
    result = run_cli(command, csv, *args, "--where", "dose=7")
    assert result.returncode == 2, result.stderr
    assert "error[where-keeps-nothing]: --where dose=7 keeps no row: 'dose' has 0.5, 1, 2" in (
        result.stderr
    )
    assert "Traceback" not in result.stderr
