"""Arrow's kernels through ``pyarrow._compute`` and through the public ``pyarrow.compute``.

The CSV writer calls the compute registry directly (importing
``pyarrow.compute`` costs 0.12 s of wrappers); should a pyarrow release move
that extension, the public module is used instead.  Both must give Python's
``repr``, byte for byte.
"""

from __future__ import annotations

import sys

import pytest

from tests.test_sweep import test_arrow_float_text_is_byte_for_byte_python_repr as repr_property


def test_the_public_compute_module_gives_the_same_text() -> None:
    pytest.importorskip("pyarrow")
    import pyarrow.compute  # noqa: F401  (loaded first, as it would be from wherever it moved)

    with pytest.MonkeyPatch.context() as patch:
        patch.setitem(sys.modules, "pyarrow._compute", None)  # importing it now raises
        repr_property()  # the whole hypothesis property of the direct path, on the fallback


def test_without_the_extension_the_public_module_is_what_runs() -> None:
    pytest.importorskip("pyarrow")
    import pyarrow as pa
    import pyarrow.compute

    from collabassess.report.tabular import _compute

    calls: list[str] = []
    real = pyarrow.compute.call_function

    def counted(name: str, *rest: object) -> object:
        calls.append(name)
        return real(name, *rest)

    columns = pa.array(["1", "x"]), pa.array([".0", ".0"]), pa.array(["", ""])
    with pytest.MonkeyPatch.context() as patch:
        patch.setitem(sys.modules, "pyarrow._compute", None)
        patch.setattr(pyarrow.compute, "call_function", counted)
        joined = _compute("binary_join_element_wise", *columns)
    assert calls == ["binary_join_element_wise"] and joined.to_pylist() == ["1.0", "x.0"]
