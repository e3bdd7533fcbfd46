"""``parse_terms`` names its argument for an unknown factor and for no term (CLI: ``--terms``)."""

from __future__ import annotations

import pytest

from collabassess.analysis.anova import parse_terms
from collabassess.exception import AnalysisError


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (" , ", "^terms=' , ' names no term$"),
        ("", "^terms='' names no term$"),
        ("A,Z", "^terms='A,Z' names 'Z', which is not one of the factors A, B$"),
    ],
)
def test_an_unknown_factor_or_no_term_names_the_keyword(text: str, message: str) -> None:
    with pytest.raises(AnalysisError, match=message) as refused:
        parse_terms(text, ["A", "B"])
    assert refused.value.parameter == "terms"


def test_a_factor_repeated_in_a_term_names_the_keyword() -> None:
    said = r"^terms='A,B:B' repeats a factor in the term 'B:B'; "
    with pytest.raises(AnalysisError, match=said) as refused:
        parse_terms("A,B:B", ["A", "B"])
    assert refused.value.parameter == "terms"
