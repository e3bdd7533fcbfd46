from __future__ import annotations

import pytest

from collabassess.exception import SpecUnusable
from collabassess.taskspec.yamlsource import parse_yaml_text


def test_core_schema_scalars() -> None:
    doc = parse_yaml_text("a: 1e-3\nb: 2\nc: true\nd: yes\ne: ~\nf: '1.5'\ng: 0x10\nh: -.inf\n")
    assert doc.data == {
        "a": 0.001,
        "b": 2,
        "c": True,
        "d": "yes",
        "e": None,
        "f": "1.5",
        "g": 16,
        "h": float("-inf"),
    }
    assert isinstance(doc.data["a"], float)


def test_positions_of_keys_and_items() -> None:
    doc = parse_yaml_text("top:\n  list:\n    - x\n    - {k: 3}\n")
    assert doc.key_positions[("top", "list")] == (2, 3)
    assert doc.value_positions[("top", "list", 1)] == (4, 7)
    assert doc.key_positions[("top", "list", 1, "k")] == (4, 8)
    assert doc.position(("top", "list", 1, "missing")) == (4, 7)


def test_duplicate_key_names_both_lines() -> None:
    with pytest.raises(SpecUnusable) as info:
        parse_yaml_text("a: 1\nb: 2\na: 3\n")
    diagnostic = info.value.diagnostics[0]
    assert (diagnostic.code, diagnostic.line) == ("duplicate-key", 3)
    assert "line 1" in diagnostic.message


def test_aliases_within_limits_expand() -> None:
    doc = parse_yaml_text("a: &x [1, 2]\nb: *x\n")
    assert doc.data == {"a": [1, 2], "b": [1, 2]}


@pytest.mark.parametrize(
    "text", ["a: !!python/name:os.system x", "a: !!binary aGVsbG8=", "a: !!int abc"]
)
def test_tags_outside_core_schema_are_refused(text: str) -> None:
    with pytest.raises(SpecUnusable) as info:
        parse_yaml_text(text)
    assert info.value.diagnostics[0].code == "yaml-tag"


def test_explicit_core_tags_are_allowed() -> None:
    assert parse_yaml_text("a: !!float 2\nb: !!str 3\n").data == {"a": 2.0, "b": "3"}


# The fast path (libyaml composes, positions on demand) must agree with the
# position-tracking builder, which is the oracle: same data, same types, same
# positions, and every text it does not take falls back to the builder.
from pathlib import Path  # noqa: E402

from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from collabassess.taskspec import yamlsource  # noqa: E402

_SPECS = sorted((Path(__file__).resolve().parents[1] / "specs").glob("*.yaml"))


def _typed(value: object) -> object:
    """The value with every scalar's type beside it (True == 1 would hide a mistake)."""
    if isinstance(value, dict):
        return {k: _typed(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_typed(v) for v in value]
    return (type(value).__name__, repr(value))


def _assert_agrees(text: str) -> None:
    fast = parse_yaml_text(text)
    located = yamlsource._located_document(text, "<string>")
    assert _typed(fast.data) == _typed(located.data)
    assert fast.value_positions == located.value_positions
    assert fast.key_positions == located.key_positions


@pytest.mark.parametrize("path", _SPECS, ids=lambda p: p.name)
def test_fast_path_reads_bundled_specs_as_the_builder_does(path: Path) -> None:
    text = path.read_text()
    assert yamlsource._fast_data(text) is not None  # taken, not fallen back from
    _assert_agrees(text)


_SCALARS = st.one_of(
    st.sampled_from(["yes", "no", "~", "null", "1e-3", "0x1F", "0o17", ".inf", "-.nan", "0.5"]),
    st.integers(-(10**400), 10**400).map(str),
    st.floats(allow_nan=False).map(repr),
    st.text("ab:#' \"-", max_size=6),
    st.booleans(),
    st.none(),
)
_TREES = st.recursive(
    _SCALARS,
    lambda inner: (
        st.lists(inner, max_size=4)
        | st.dictionaries(st.text("abk_", max_size=3), inner, max_size=4)
    ),
    max_leaves=20,
)


@settings(max_examples=60, deadline=None)
@given(_TREES, st.booleans())
def test_fast_path_agrees_with_the_builder(tree: object, flow: bool) -> None:
    import yaml

    _assert_agrees(yaml.safe_dump({"root": tree}, default_flow_style=flow))


@pytest.mark.parametrize(
    "text",
    [
        "a: &x [1]\nb: *x\n",  # an alias
        "a: !!str 3\n",  # an explicit tag
        "a: 1\na: 2\n",  # a duplicate key
        "? [1]\n: 2\n",  # a key that is not a scalar
        "a: 1\n---\nb: 2\n",  # two documents
        "",  # empty
        "a: [1\n",  # a syntax error
        "a: " + "[" * 70 + "]" * 70 + "\n",  # deeper than MAX_DEPTH
    ],
)
def test_fast_path_leaves_every_unusual_text_to_the_builder(text: str) -> None:
    with pytest.raises(yamlsource._NotPlain):
        yamlsource._fast_data(text)
