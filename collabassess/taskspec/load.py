"""From YAML text to a validated :class:`Spec`, with located diagnostics."""

from __future__ import annotations

import difflib
import re
import types
import typing
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ValidationError

from collabassess.diagnostics import Diagnostic, KeyPath
from collabassess.exception import SpecInvalid, SpecUnusable
from collabassess.taskspec.checks import spec_findings
from collabassess.taskspec.models import (
    EFFECT_KINDS,
    MAX_CV,
    MIN_CV,
    RANGE_SUFFIX,
    SpecModel,
    field_of_twin,
    ranged_fields,
)
from collabassess.taskspec.spec import Spec
from collabassess.taskspec.yamlsource import YamlDocument, parse_yaml_text, read_yaml_file

__all__ = ["Spec", "read_spec", "read_spec_text", "spec_from_data", "spec_from_document"]


_TYPE_WORDS = {
    "float_type": "a number",
    "int_type": "a whole number",
    "string_type": "a text",
    "bool_type": "true or false",
    "list_type": "a list",
    "dict_type": "a mapping",
    "model_type": "a mapping",
    "model_attributes_type": "a mapping",
    "int_from_float": "a whole number",
}


def _describe(value: Any) -> str:
    if isinstance(value, bool):
        return f"the boolean {value}"
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, list):
        return "a list"
    if value is None:
        return "nothing (null)"
    return f"{value!r}"


def _holds(node: Any, part: Any) -> bool:
    """``node[part]`` exists: a key of a mapping, or an index of a list."""
    if isinstance(node, dict):
        return part in node
    return isinstance(node, list) and isinstance(part, int) and 0 <= part < len(node)


def _path_in_data(loc: tuple[Any, ...], data: Any) -> KeyPath:
    """Map a pydantic error location onto keys that exist in the document.

    Pydantic inserts union tags (``change``) into locations; those are dropped.
    """
    path: list[str | int] = []
    node = data
    for depth, part in enumerate(loc):
        in_effect_list = len(path) >= 2 and path[-2] == "effects" and depth == len(path)
        if in_effect_list and part in EFFECT_KINDS and depth + 1 < len(loc):
            continue
        if _holds(node, part):
            path.append(part)
            node = node[part]
        elif isinstance(node, dict) and part == "with_" and "with" in node:
            path.append("with")
            node = node["with"]
        elif (
            isinstance(node, dict) and (field := field_of_twin(part)) is not None and field in node
        ):
            # A range given as ``time: {value, low, high}`` is validated as ``time_range``.
            path.append(field)
            node = node[field]
        elif not isinstance(node, (dict, list)) or part in EFFECT_KINDS:
            continue
        else:
            path.append(part)
            node = None
    return tuple(path)


def _model_at(loc: tuple[Any, ...], data: Any) -> type[BaseModel] | None:
    """The model class whose mapping holds the last key of ``loc``.

    A union tag that pydantic puts in the location (``change`` after
    ``effects, 1``) names the effect's model: it is skipped, and the mapping
    there picks the model.
    """
    current: Any = SpecModel
    node = data
    for depth, part in enumerate(loc[:-1]):
        if depth >= 2 and loc[depth - 2] == "effects" and part in EFFECT_KINDS:
            continue  # the tag of the effect at loc[depth - 1]
        if isinstance(node, dict):
            node = node.get(part)
        elif isinstance(node, list) and isinstance(part, int) and part < len(node):
            node = node[part]
        current = _step(current, part, node)
        if current is None:
            return None
    current = _unwrap(current, node)
    return current if isinstance(current, type) and issubclass(current, BaseModel) else None


def _unwrap(annotation: Any, node: Any) -> Any:
    origin = typing.get_origin(annotation)
    if origin is typing.Annotated:
        return _unwrap(typing.get_args(annotation)[0], node)
    if origin in (typing.Union, types.UnionType):
        options = [a for a in typing.get_args(annotation) if a is not type(None)]
        if isinstance(node, dict):
            for option in options:
                inner = _unwrap(option, node)
                if (
                    isinstance(inner, type)
                    and issubclass(inner, BaseModel)
                    and any(k in node for k in inner.model_fields if k in EFFECT_KINDS)
                ):
                    return inner
        return _unwrap(options[0], node) if options else None
    return annotation


def _step(current: Any, part: Any, node: Any) -> Any:
    current = _unwrap(current, node)
    if isinstance(current, type) and issubclass(current, BaseModel):
        field = current.model_fields.get(part) or current.model_fields.get(f"{part}_")
        return _unwrap(field.annotation, node) if field else None
    origin = typing.get_origin(current)
    if origin is dict:
        return _unwrap(typing.get_args(current)[1], node)
    if origin is list:
        return _unwrap(typing.get_args(current)[0], node)
    return None if part in EFFECT_KINDS else current


def _field_names(model: type[BaseModel]) -> list[str]:
    """The keys a spec may give in ``model``'s mapping (a range's twin is not one)."""
    hidden = {field + RANGE_SUFFIX for field in ranged_fields(model)}
    return [f.alias or name for name, f in model.model_fields.items() if name not in hidden]


#: A number written with a decimal comma (3,2): YAML reads it as text.
_DECIMAL_COMMA = re.compile(r"[-+]?\d+,\d+")
#: A number written as a percentage (0.4%): YAML reads it as text.
_PERCENT = re.compile(r"([-+]?\d+(?:\.\d*)?|[-+]?\.\d+)\s*%")


def _type_hint(kind: str, given: Any) -> str:
    expected = _TYPE_WORDS[kind]
    if kind == "bool_type":
        return "write true or false (YAML 1.2: yes/no/on/off are text)"
    if isinstance(given, str) and expected in {"a number", "a whole number"}:
        try:
            float(given)
        except ValueError:
            if expected == "a number" and _DECIMAL_COMMA.fullmatch(given.strip()):
                whole, digits = given.strip().split(",")
                return f"write the number with a decimal point: {whole}.{digits}" + _or_thousands(
                    whole, digits
                )
            percent = _PERCENT.fullmatch(given.strip())
            if expected == "a number" and percent:
                fraction = float(percent.group(1)) / 100
                return (
                    f"write the fraction, without %: {given.strip()} is {fraction:g} "
                    "(rates, interest and success are fractions here)"
                )
            return f"write {expected}, e.g. 2.5" if expected == "a number" else f"write {expected}"
        return "write the number without quotes"
    return f"write {expected}"


def _convert(error: Any, doc: YamlDocument) -> Diagnostic:
    """One pydantic error as a located finding in the spec's own words."""
    loc = tuple(error["loc"])
    kind = error["type"]
    path = _path_in_data(loc, doc.data)
    if kind in _TYPE_WORDS:
        return _wrong_type(error, doc, loc, path)
    if kind in _BOUND_KINDS:
        return _out_of_range(error, doc, loc, path)
    return _CONVERTERS.get(kind, _invalid)(error, doc, loc, path)


#: A converter: (pydantic error, document, error location, key path in the data) -> finding.
_Converter = typing.Callable[[Any, YamlDocument, tuple[Any, ...], KeyPath], Diagnostic]
_BOUND_KINDS = frozenset({"greater_than_equal", "greater_than", "less_than_equal", "less_than"})


def _unknown_key(error: Any, doc: YamlDocument, loc: tuple[Any, ...], path: KeyPath) -> Diagnostic:
    model = _model_at(loc, doc.data)
    allowed = _field_names(model) if model else []
    key = str(loc[-1])
    close = difflib.get_close_matches(key, allowed, n=1)
    hint = (f"did you mean {close[0]!r}? " if close else "") + (
        f"allowed keys: {', '.join(allowed)}" if allowed else "remove it"
    )
    if (comma := _decimal_comma(doc, path)) is not None:
        hint = comma
    elif any(c.isspace() for c in key.strip()):
        # No key has a space: this is most likely the rest of a text cut at a comma
        # inside {...} (YAML ends a flow mapping's value there).
        hint = f"put the text before it in quotes if it contains a comma ({hint})"
    return doc.diagnostic(path, "unknown-key", f"unknown key {key!r}", hint)


def _node_at(data: Any, path: KeyPath) -> Any:
    """The value at ``path`` in the document's data; None where a step does not exist."""
    node = data
    for part in path:
        if not _holds(node, part):
            return None
        node = node[part]
    return node


def _decimal_comma(doc: YamlDocument, path: KeyPath) -> str | None:
    """The hint for ``time: 3,2`` inside ``{...}``: YAML reads a number 3 and a key 2.

    A key of digits with no value, right after a key whose value is a whole
    number, is most likely the decimals of a number written with a decimal comma.
    """
    mapping = _node_at(doc.data, path[:-1])
    if not isinstance(mapping, dict) or not path or path[-1] not in mapping:
        return None
    keys = list(mapping)
    at = keys.index(path[-1])
    before = mapping[keys[at - 1]] if at > 0 else None
    digits = doc.key_text(path) or str(path[-1])  # as written: 3,05 is not 3,5
    whole = isinstance(before, int) and not isinstance(before, bool)
    if mapping[path[-1]] is not None or not whole or not digits.isdigit():
        return None
    written = f"`{keys[at - 1]}: {before},{digits}`"
    return (
        f"a decimal comma? Inside {{...}} YAML reads {written} as {before} and a key "
        f"{digits}: write the number with a point ({before}.{digits})"
        + _or_thousands(f"{before}", digits)
    )


def _or_thousands(whole: str, digits: str) -> str:
    """Three digits after the comma may be a thousands separator: name both readings."""
    return (
        f", or without the comma if it separates thousands ({whole}{digits})"
        if len(digits) == 3
        else ""
    )


def _hidden_range_key(
    error: Any, doc: YamlDocument, loc: tuple[Any, ...], path: KeyPath
) -> Diagnostic:
    key, field = error["ctx"]["key"], error["ctx"]["field"]
    # Located from the key itself: a union's tag (change) ends the error's own location.
    return doc.diagnostic(
        _path_in_data((*loc, key), doc.data),
        "unknown-key",
        f"unknown key {key!r}",
        f"give the range as the value of {field!r} in place of a plain number: "
        f"{field}: {{value: V, low: L, high: H}} with L <= V <= H",
    )


def _missing_key(error: Any, doc: YamlDocument, loc: tuple[Any, ...], path: KeyPath) -> Diagnostic:
    key = str(loc[-1]).rstrip("_")
    return doc.diagnostic(
        path[:-1] if path and path[-1] == loc[-1] else path,
        "missing-key",
        f"the required key {key!r} is missing",
        f"add  {key}: ...",
    )


def _not_finite(error: Any, doc: YamlDocument, loc: tuple[Any, ...], path: KeyPath) -> Diagnostic:
    return doc.diagnostic(
        path,
        "not-finite",
        f"expected a finite number, got {error.get('input')!r}",
        "NaN and infinity are not allowed",
        at_value=True,
    )


def _wrong_type(error: Any, doc: YamlDocument, loc: tuple[Any, ...], path: KeyPath) -> Diagnostic:
    kind, given = error["type"], error.get("input")
    return doc.diagnostic(
        path,
        "wrong-type",
        f"expected {_TYPE_WORDS[kind]}, got {_describe(given)}",
        _type_hint(kind, given),
        at_value=True,
    )


def _out_of_range(error: Any, doc: YamlDocument, loc: tuple[Any, ...], path: KeyPath) -> Diagnostic:
    hint = "times and costs are >= 0, success rates lie in [0, 1]"
    if path and path[-1] == "cv":
        hint = (
            f"a coefficient of variation lies in [{MIN_CV:g}, {MAX_CV:g}] (1: exponential "
            "times, 0.3: fairly regular)"
        )
    elif len(path) >= 2 and path[-2] == "time" and path[-1] in ("value", "low", "high"):
        hint = "a ranged time is > 0 (an instantaneous action takes a plain  time: 0)"
    return doc.diagnostic(
        path,
        "out-of-range",
        f"{error.get('input')!r} is out of range: {error['msg']}",
        hint,
        at_value=True,
    )


def _bad_value(error: Any, doc: YamlDocument, loc: tuple[Any, ...], path: KeyPath) -> Diagnostic:
    return doc.diagnostic(
        path,
        "bad-value",
        f"{error.get('input')!r} is not allowed: {error['msg']}",
        "pick one of the listed values",
        at_value=True,
    )


def _value_error(error: Any, doc: YamlDocument, loc: tuple[Any, ...], path: KeyPath) -> Diagnostic:
    message = error["msg"].removeprefix("Value error, ")
    in_range = "low <= value <= high" in message
    return doc.diagnostic(
        path,
        "bad-range" if in_range else "out-of-range",
        message,
        "e.g. success: {value: 0.95, low: 0.93, high: 0.97}"
        if in_range
        else "times are in seconds",
        at_value=True,
    )


def _effect_kind(error: Any, doc: YamlDocument, loc: tuple[Any, ...], path: KeyPath) -> Diagnostic:
    return doc.diagnostic(
        path, "effect-kind", error["msg"], "e.g. {change: Ins, success: 0.98}", at_value=True
    )


def _too_short(error: Any, doc: YamlDocument, loc: tuple[Any, ...], path: KeyPath) -> Diagnostic:
    return doc.diagnostic(
        path,
        "empty",
        f"this must not be empty: {error['msg']}",
        "add at least one entry",
        at_value=True,
    )


def _invalid(error: Any, doc: YamlDocument, loc: tuple[Any, ...], path: KeyPath) -> Diagnostic:
    return doc.diagnostic(
        path,
        "invalid",
        f"{error['msg']} (got {_describe(error.get('input'))})",
        "see `collabassess schema` for the format",
        at_value=True,
    )


#: The converter of each pydantic error type (types not named here: :func:`_invalid`).
_CONVERTERS: dict[str, _Converter] = {
    "extra_forbidden": _unknown_key,
    "hidden_range_key": _hidden_range_key,
    "missing": _missing_key,
    "finite_number": _not_finite,
    "literal_error": _bad_value,
    "value_error": _value_error,
    "effect_kind": _effect_kind,
    "too_short": _too_short,
}


def spec_from_document(doc: YamlDocument) -> Spec:
    """Validate a parsed document against the v1 models.

    Raises
    ------
    SpecUnusable
        The document is not a mapping.
    SpecInvalid
        Schema findings (unknown keys, wrong types, ranges), each located.
    """
    if not isinstance(doc.data, dict):
        raise SpecUnusable(
            [
                doc.diagnostic(
                    (),
                    "not-a-mapping",
                    f"a spec must be a mapping, got {_describe(doc.data)}"
                    if not isinstance(doc.data, (list, str))
                    else f"a spec must be a mapping of keys, not "
                    f"{'a list' if isinstance(doc.data, list) else 'text'}",
                    "start with  version: 1",
                )
            ]
        )
    try:
        model = SpecModel.model_validate(doc.data)
    except ValidationError as exc:
        diagnostics = [_convert(e, doc) for e in exc.errors()]
        diagnostics.sort(key=lambda d: (d.line, d.column))
        raise SpecInvalid(diagnostics) from None
    return Spec(model, doc)


def _checked(spec: Spec) -> Spec:
    findings = spec_findings(spec)
    if findings:
        raise SpecInvalid(findings)
    return spec


def read_spec(path: str | Path, display_name: str | None = None) -> Spec:
    """Read a spec file: YAML, the schema, and the checks that need no plan structure.

    References, kinds and ids are checked here; the plans' structure (cycles,
    detection actions, sub-plans) is checked by ``collabassess.engine.check``.

    Raises
    ------
    SpecUnusable, SpecInvalid
        With located diagnostics.
    """
    return _checked(spec_from_document(read_yaml_file(path, display_name)))


def read_spec_text(text: str, file: str = "<string>") -> Spec:
    """Like :func:`read_spec` for YAML text."""
    return _checked(spec_from_document(parse_yaml_text(text, file)))


def spec_from_data(data: dict[str, Any], name: str = "<python>") -> Spec:
    """Like :func:`read_spec` for plain Python data with the YAML's structure."""
    return _checked(spec_from_document(YamlDocument(file=name, data=dict(data))))
