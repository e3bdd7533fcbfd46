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
