"""Arrow's kernels through ``pyarrow._compute`` and through the public ``pyarrow.compute``.

The CSV writer calls the compute registry directly (importing
``pyarrow.compute`` costs 0.12 s of wrappers); should a pyarrow release move
that extension, the public module is used instead.  Both must give the same
text, and that text must stay Python's ``repr``.
"""

from __future__ import annotations

import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.test_sweep import finite, special


@settings(max_examples=100, deadline=None)
@given(
    st.lists(
        st.one_of(finite, special, st.just(float("nan")), st.just(float("-inf"))),
        min_size=1,
        max_size=30,
    )
)
def test_the_public_compute_module_gives_the_same_text(values: list[float]) -> None:
    pytest.importorskip("pyarrow")
    import pyarrow.compute  # noqa: F401  (loaded first, as it would be from wherever it moved)

    from collabassess.report.tabular import _arrow_floats, _python_floats

    array = np.array(values, dtype=float)
    direct = _arrow_floats(array).to_pylist()
    with pytest.MonkeyPatch.context() as patch:
        patch.setitem(sys.modules, "pyarrow._compute", None)  # import now raises ImportError
        public = _arrow_floats(array).to_pylist()
    assert public == direct
    assert [v if v is not None else "" for v in direct] == _python_floats(array)


def test_without_the_extension_the_public_module_is_what_runs() -> None:
    pytest.importorskip("pyarrow")
    import pyarrow.compute

    from collabassess.report.tabular import _compute

    calls: list[str] = []
    real = pyarrow.compute.call_function

    def counted(name: str, *rest: object) -> object:
        calls.append(name)
        return real(name, *rest)

    with pytest.MonkeyPatch.context() as patch:
        patch.setitem(sys.modules, "pyarrow._compute", None)
        patch.setattr(pyarrow.compute, "call_function", counted)
        joined = _compute("binary_join_element_wise", *_three_columns())
    assert calls == ["binary_join_element_wise"] and joined.to_pylist() == ["1.0", "x.0"]


def _three_columns() -> tuple[object, object, object]:
    import pyarrow as pa

    return pa.array(["1", "x"]), pa.array([".0", ".0"]), pa.array(["", ""])
