"""The what-if, ANOVA and experiment messages name library keywords; the CLI shows flags.

``whatif(success_new=..., max_delta=...)``, ``parse_terms`` and the
``measured-cv-zero`` finding of :func:`measure_experiments` speak to a
Python caller in its own keywords (and set ``parameter``); the command line
writes them as ``--success``, ``--max-delta``, ``--terms``, ``--cv`` and
``--semantics``.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.conftest import SPECS, run_cli
from tests.test_data_cv import SPEC as CV_SPEC
from tests.test_data_cv import SPREAD, _rows, _write

WHATIF = "whatif {specs}/pih.yaml -t RD-T1 --subplan SP1"
#: (id, command line, what stderr says, the keyword it must not show).
CASES = [
    ("success", f"{WHATIF} --success 1.5", "error: --success 1.5 must lie in [0, 1]\n",
     "success_new"),
    ("max-delta", f"{WHATIF} --success 1 --max-delta -1", "error: --max-delta -1.0 must be > 0 s\n",
     "max_delta"),
    ("terms", "anova {csv} --factors A,B --response y --terms A,X",
     "error: --terms A,X names 'X', which is not one of the factors A, B\n", "terms="),
]  # fmt: skip


def _csv(tmp_path: Path) -> Path:
    path = tmp_path / "runs.csv"
    path.write_text(
        "A,B,y\nlo,lo,1\nhi,lo,2\nlo,hi,3\nhi,hi,5\nlo,lo,2\nhi,lo,2\nlo,hi,4\nhi,hi,6\n"
    )
    return path


@pytest.mark.parametrize(
    ("line", "said", "keyword"), [c[1:] for c in CASES], ids=[c[0] for c in CASES]
)
def test_the_command_line_writes_the_keyword_as_its_flag(
    tmp_path: Path, line: str, said: str, keyword: str
) -> None:
    result = run_cli(*line.format(specs=SPECS, csv=_csv(tmp_path)).split())
    assert result.returncode == 2, result.stderr
    assert said in result.stderr and keyword not in result.stderr, result.stderr


def test_an_unreplicated_model_of_every_term_is_refused_by_keyword() -> None:
    import numpy as np

    from collabassess.analysis.anova import factorial_anova
    from collabassess.exception import AnalysisError

    levels = np.array([[0, 0], [1, 0], [0, 1], [1, 1]], dtype=bool)
    with pytest.raises(AnalysisError) as refused:
        factorial_anova(
            np.array([1.0, 2.0, 3.0, 5.0]), levels, ["A", "B"], terms=[("A",), ("B",), ("A", "B")]
        )
    assert refused.value.parameter == "terms"
    assert str(refused.value).endswith(
        "leave at least one term out of terms='...' (it is pooled as error)"
    )


def test_the_deterministic_column_hint_shows_the_flags(tmp_path: Path) -> None:
    data = _write(tmp_path / "r.csv", _rows(SPREAD | {"A4": 0.0}))
    result = run_cli("evaluate", str(CV_SPEC), "--data", str(data), "--semantics", "concurrent")
    assert result.returncode == 2, result.stderr
    assert (
        "hint: fix every cv with --cv ..., record the times at their real resolution, "
        "or evaluate with --semantics thesis\n"
    ) in result.stderr
    assert "semantics=" not in result.stderr and "cv=" not in result.stderr
