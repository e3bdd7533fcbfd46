"""Safe, strict YAML loading that remembers where every key and item stands.

The document is built from libyaml's event stream rather than PyYAML's
recursive composer, so that nesting depth, alias expansion and document size
are bounded *before* anything large is built, and so that each value keeps the
line and column it came from.  Only the YAML 1.2 core schema is resolved
(``1e-3`` is a float, ``yes`` is a string); any explicit tag outside it, such
as ``!!python/object``, is refused.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import yaml

from collabassess.diagnostics import Diagnostic, KeyPath
from collabassess.exception import SpecUnusable

__all__ = [
    "MAX_DEPTH",
    "MAX_EXPANDED_NODES",
    "MAX_FILE_BYTES",
    "YamlDocument",
    "decode_source",
    "parse_yaml_text",
    "read_yaml_file",
]

MAX_FILE_BYTES = 16 * 1024 * 1024
MAX_DEPTH = 64
MAX_EXPANDED_NODES = 2_000_000

_CORE_TAGS = {
    "tag:yaml.org,2002:str": "str",
    "tag:yaml.org,2002:int": "int",
    "tag:yaml.org,2002:float": "float",
    "tag:yaml.org,2002:bool": "bool",
    "tag:yaml.org,2002:null": "null",
    "tag:yaml.org,2002:map": "map",
    "tag:yaml.org,2002:seq": "seq",
}
_NULL = {"", "~", "null", "Null", "NULL"}
_TRUE = {"true", "True", "TRUE"}
_FALSE = {"false", "False", "FALSE"}
_INT = re.compile(r"[-+]?[0-9]+\Z")
_HEX = re.compile(r"0x[0-9a-fA-F]+\Z")
_OCT = re.compile(r"0o[0-7]+\Z")
_FLOAT = re.compile(r"[-+]?(\.[0-9]+|[0-9]+(\.[0-9]*)?)([eE][-+]?[0-9]+)?\Z")
_INF = re.compile(r"[-+]?\.(inf|Inf|INF)\Z")
_NAN = re.compile(r"\.(nan|NaN|NAN)\Z")
#: The characters a number (int, hex, octal, float, inf, nan) can begin with.
_NUMBER_START = frozenset("0123456789+-.")

try:
    _Parser: Any = yaml.CSafeLoader
except AttributeError:  # pragma: no cover - libyaml missing
    _Parser = yaml.SafeLoader


#: A plain key up to the ``:``, ``,`` or ``}`` that ends it.
_PLAIN_KEY = re.compile(r"[^:,}\s]+")


class YamlDocument:
    """A loaded document and the 1-based (line, column) of every value and key.

    A document read by the fast path (libyaml composes the nodes, see
    :func:`parse_yaml_text`) holds no positions until one is asked for: they
    matter only to locate a finding, so the text is then read once more by the
    position-tracking builder, which yields the same data.
    """

    __slots__ = ("_key_positions", "_text", "_value_positions", "data", "file")

    def __init__(
        self,
        file: str,
        data: Any,
        value_positions: dict[KeyPath, tuple[int, int]] | None = None,
        key_positions: dict[KeyPath, tuple[int, int]] | None = None,
        *,
        text: str | None = None,
    ) -> None:
        self.file = file
        self.data = data
        self._value_positions = value_positions
        self._key_positions = key_positions
        self._text = text

    def _locate(self) -> None:
        if self._value_positions is not None and self._key_positions is not None:
            return
        builder = _DocumentBuilder()
        if self._text is not None:
            builder.build(self._text)  # the fast path read it: this cannot fail
        self._value_positions, self._key_positions = builder.value_positions, builder.key_positions

    @property
    def value_positions(self) -> dict[KeyPath, tuple[int, int]]:
        """Where each value stands, by its key path."""
        self._locate()
        assert self._value_positions is not None  # for mypy: _locate sets it
        return self._value_positions

    @property
    def key_positions(self) -> dict[KeyPath, tuple[int, int]]:
        """Where each mapping key stands, by its key path."""
        self._locate()
        assert self._key_positions is not None  # for mypy: _locate sets it
        return self._key_positions

    def position(self, path: KeyPath) -> tuple[int, int]:
        """Where ``path`` stands; the nearest located ancestor if it has none."""
        probe = tuple(path)
        while probe:
            if probe in self.key_positions:
                return self.key_positions[probe]
            if probe in self.value_positions:
                return self.value_positions[probe]
            probe = probe[:-1]
        return self.value_positions.get((), (1, 1))

    def key_text(self, path: KeyPath) -> str | None:
        """A plain mapping key as the text writes it (``05``, where the data holds 5).

        None when the key has no position or the text is not kept.
        """
        where = self.key_positions.get(tuple(path))
        if where is None or self._text is None:
            return None
        lines = self._text.splitlines()
        line, column = where
        if line > len(lines):
            return None
        match = _PLAIN_KEY.match(lines[line - 1], column - 1)
        return match.group(0) if match else None

    def value_position(self, path: KeyPath) -> tuple[int, int]:
        """Where the value at ``path`` stands; the nearest located ancestor if it has none."""
        probe = tuple(path)
        while probe:
            if probe in self.value_positions:
                return self.value_positions[probe]
            probe = probe[:-1]
        return self.value_positions.get((), (1, 1))

    def diagnostic(
        self,
        path: KeyPath,
        code: str,
        message: str,
        hint: str = "",
        *,
        at_value: bool = False,
        **kwargs: Any,
    ) -> Diagnostic:
        """A finding at ``path`` (at its key, or its value with ``at_value``)."""
        line, column = self.value_position(path) if at_value else self.position(path)
        return Diagnostic(self.file, line, column, tuple(path), code, message, hint, **kwargs)


class _Unusable(Exception):
    def __init__(self, line: int, column: int, code: str, message: str, hint: str = ""):
        self.line, self.column, self.code, self.message, self.hint = (
            line,
            column,
            code,
            message,
            hint,
        )


def _mark(event: Any) -> tuple[int, int]:
    mark = event.start_mark
    return (mark.line + 1, mark.column + 1) if mark is not None else (1, 1)


#: The most characters of an integer read as an int: any shorter fits a float.
_LONGEST_INT = 308


def _resolve_plain(text: str) -> Any:
    if text in _NULL:
        return None
    if text in _TRUE:
        return True
    if text in _FALSE:
        return False
    if text[0] not in _NUMBER_START:  # most names: none of the patterns below can match
        return text
    if _INT.match(text):
        # Python refuses to convert more than 4,300 digits; no value of a spec needs more
        # than a float holds, so a longer integer is read as the float it is (inf), which
        # the schema then refuses with its place.
        return int(text) if len(text) <= _LONGEST_INT else float(text)
    if _HEX.match(text):
        return int(text, 16)
    if _OCT.match(text):
        return int(text[2:], 8)
    if _FLOAT.match(text):
        return float(text)
    if _INF.match(text):
        return float("-inf") if text.startswith("-") else float("inf")
    if _NAN.match(text):
        return float("nan")
    return text


def _scalar_value(event: Any) -> Any:
    tag = event.tag
    plain = not event.style and event.implicit[0]
    if tag is None or tag == "!":
        return _resolve_plain(event.value) if plain else event.value
    kind = _CORE_TAGS.get(tag)
    line, column = _mark(event)
    if kind is None:
        raise _Unusable(
            line,
            column,
            "yaml-tag",
            f"the tag {tag!r} is not allowed",
            "specs are plain data: remove the tag",
        )
    if kind == "str":
        return event.value
    value = _resolve_plain(event.value)
    expected: Any = {"int": int, "float": (int, float), "bool": bool, "null": type(None)}.get(kind)
    if (
        expected is None
        or not isinstance(value, expected)
        or (kind in {"int", "float"} and isinstance(value, bool))
    ):
        raise _Unusable(
            line,
            column,
            "yaml-tag",
            f"{event.value!r} is not a valid {kind}",
            f"write a plain {kind}",
        )
    return float(value) if kind == "float" else value


def _check_tag(event: Any, allowed: str) -> None:
    if event.tag not in (None, "!") and _CORE_TAGS.get(event.tag) != allowed:
        line, column = _mark(event)
        raise _Unusable(
            line,
            column,
            "yaml-tag",
            f"the tag {event.tag!r} is not allowed",
            "specs are plain data: remove the tag",
        )


class _Frame:
    __slots__ = ("container", "key_event", "path", "pending_key", "size")

    def __init__(self, container: Any, path: KeyPath):
        self.container = container
        self.path = path
        self.pending_key: Any = None
        self.key_event: Any = None
        self.size = 1


class _DocumentBuilder:
    """Builds the document from libyaml's events, recording positions and enforcing limits.

    ``size`` counts values after alias expansion, so an exponential alias
    bomb is refused as it grows rather than after it was built.
    """

    def __init__(self) -> None:
        self.value_positions: dict[KeyPath, tuple[int, int]] = {}
        self.key_positions: dict[KeyPath, tuple[int, int]] = {}
        self.anchors: dict[str, tuple[Any, int]] = {}
        self.stack: list[_Frame] = []
        self.start_events: list[Any] = []
        self.root: Any = None
        self.root_set = False
        self.documents = 0
        self.expanded = 0

    def build(self, text: str) -> Any:
        try:
            for event in yaml.parse(text, Loader=_Parser):
                self._event(event)
        except yaml.YAMLError as exc:
            raise _syntax_error(exc, text) from None
        if not self.root_set:
            raise _Unusable(
                1,
                1,
                "empty-file",
                "the file is empty",
                "start from a bundled example: collabassess schema, or specs/",
            )
        return self.root

    def _event(self, event: Any) -> None:
        if isinstance(event, yaml.DocumentStartEvent):
            self.documents += 1
            if self.documents > 1:
                line, column = _mark(event)
                raise _Unusable(
                    line,
                    column,
                    "yaml-multidoc",
                    "the file holds more than one YAML document",
                    "keep one spec per file (remove the extra '---')",
                )
        elif isinstance(event, yaml.ScalarEvent):
            self._attach(_scalar_value(event), 1, event, event.anchor)
        elif isinstance(event, (yaml.MappingStartEvent, yaml.SequenceStartEvent)):
            self._open(event)
        elif isinstance(event, (yaml.MappingEndEvent, yaml.SequenceEndEvent)):
            frame = self.stack.pop()
            start = self.start_events.pop()
            self._attach(frame.container, frame.size, start, start.anchor)
        elif isinstance(event, yaml.AliasEvent):
            if event.anchor not in self.anchors:
                line, column = _mark(event)
                raise _Unusable(
                    line,
                    column,
                    "yaml-syntax",
                    f"unknown alias *{event.anchor}",
                    "define the anchor first",
                )
            value, size = self.anchors[event.anchor]
            self._attach(value, size, event, None)

    def _open(self, event: Any) -> None:
        is_map = isinstance(event, yaml.MappingStartEvent)
        _check_tag(event, "map" if is_map else "seq")
        if len(self.stack) >= MAX_DEPTH:
            line, column = _mark(event)
            raise _Unusable(
                line,
                column,
                "yaml-too-deep",
                f"the document nests deeper than {MAX_DEPTH} levels",
                "a spec needs only a few levels of nesting",
            )
        if (
            self.stack
            and isinstance(self.stack[-1].container, dict)
            and self.stack[-1].key_event is None
        ):
            line, column = _mark(event)
            raise _Unusable(
                line,
                column,
                "yaml-key",
                "a mapping key must be a plain scalar",
                "use a name as the key",
            )
        self.stack.append(_Frame({} if is_map else [], self._child_path()))
        self.start_events.append(event)

    def _child_path(self) -> KeyPath:
        if not self.stack:
            return ()
        frame = self.stack[-1]
        if isinstance(frame.container, list):
            return (*frame.path, len(frame.container))
        if frame.key_event is None:
            return (*frame.path, "<key>")
        return (*frame.path, frame.pending_key)

    def _attach(self, value: Any, size: int, event: Any, anchor: str | None) -> None:
        self.expanded += size
        if self.expanded > MAX_EXPANDED_NODES:
            line, column = _mark(event)
            raise _Unusable(
                line,
                column,
                "yaml-too-large",
                f"the document expands to more than {MAX_EXPANDED_NODES:,} values",
                "aliases that expand exponentially (a 'billion laughs' file) "
                "are refused; write the values out",
            )
        if anchor:
            self.anchors[anchor] = (value, size)
        if not self.stack:
            self.root, self.root_set = value, True
            self.value_positions[()] = _mark(event)
            return
        frame = self.stack[-1]
        frame.size += size
        if isinstance(frame.container, list):
            path = (*frame.path, len(frame.container))
            frame.container.append(value)
            self.value_positions.setdefault(path, _mark(event))
        elif frame.key_event is None:
            self._set_key(frame, value, event)
        else:
            frame.container[frame.pending_key] = value
            self.value_positions[(*frame.path, frame.pending_key)] = _mark(event)
            frame.key_event = None

    def _set_key(self, frame: _Frame, value: Any, event: Any) -> None:
        if isinstance(value, (dict, list)):
            line, column = _mark(event)
            raise _Unusable(
                line,
                column,
                "yaml-key",
                "a mapping key must be a plain scalar",
                "use a name as the key",
            )
        key = (
            value
            if isinstance(value, str)
            else (event.value if hasattr(event, "value") else str(value))
        )
        if key in frame.container:
            line, column = _mark(event)
            first = self.key_positions.get((*frame.path, key), (0, 0))[0]
            raise _Unusable(
                line,
                column,
                "duplicate-key",
                f"duplicate key {key!r} (first defined on line {first})",
                "each key may appear once in a mapping: remove or rename one",
            )
        frame.pending_key = key
        frame.key_event = event
        self.key_positions[(*frame.path, key)] = _mark(event)


def _syntax_error(exc: yaml.YAMLError, text: str) -> _Unusable:
    mark = getattr(exc, "problem_mark", None) or getattr(exc, "context_mark", None)
    line, column = (mark.line + 1, mark.column + 1) if mark is not None else (1, 1)
    problem = getattr(exc, "problem", None) or str(exc)
    lines = text.splitlines()
    if 0 < line <= len(lines) and "\t" in lines[line - 1]:
        column = lines[line - 1].index("\t") + 1
        return _Unusable(
            line,
            column,
            "yaml-tab",
            "this line holds a tab character, which YAML does not allow for indentation",
            "indent with spaces only (configure the editor to insert spaces)",
        )
    if "nesting depth" in problem:
        return _Unusable(
            line,
            column,
            "yaml-too-deep",
            f"the document nests too deeply ({problem})",
            "a spec needs only a few levels of nesting",
        )
    hint = "check the indentation and quoting around this place"
    if "unknown escape character" in problem or "expected hexdecimal number" in problem:
        # "C:\data" in double quotes: a backslash starts an escape there, not in single quotes.
        hint = (
            "inside double quotes a backslash starts an escape (\\n, \\t, \\x, \\u): use "
            "single quotes ('C:\\data'), forward slashes, or write each backslash twice "
            '(an escape that exists, such as \\t in "C:\\temp", is read silently)'
        )
    return _Unusable(line, column, "yaml-syntax", f"not valid YAML: {problem}", hint)


class _NotPlain(Exception):
    """The fast path met something only the position-tracking builder may judge."""


#: Tags the fast loader gives untagged nodes in place of YAML 1.1's resolution.
_PLAIN, _QUOTED, _MAP, _SEQ = "!plain", "!quoted", "!map", "!seq"


class _FastLoader(_Parser):  # type: ignore[misc]  # libyaml's loader has no stubs
    """libyaml composes the nodes; untagged ones are marked plain or quoted, not resolved."""

    def resolve(self, kind: Any, value: Any, implicit: tuple[bool, bool]) -> str:
        if kind is yaml.ScalarNode:
            return _PLAIN if implicit[0] else _QUOTED
        return _MAP if kind is yaml.MappingNode else _SEQ

    # Path-dependent resolvers are not used: skip their bookkeeping at every node.
    def descend_resolver(self, current_node: Any, current_index: Any) -> None:
        return None

    def ascend_resolver(self) -> None:
        return None


def _plain_data(node: Any, depth: int, counted: list[int]) -> Any:
    """The node's data, resolved as :class:`_DocumentBuilder` does; ``_NotPlain`` otherwise.

    Only the plain case is handled here (no explicit tag, scalar keys met
    once, nesting within MAX_DEPTH); anything else is left to the builder,
    which refuses it with its place.
    """
    counted[0] += 1
    tag = node.tag
    if node.__class__ is yaml.ScalarNode:
        if tag is _PLAIN and not node.style:
            return _resolve_plain(node.value)
        if tag is _PLAIN or tag is _QUOTED:
            return node.value
        raise _NotPlain
    if depth >= MAX_DEPTH:
        raise _NotPlain
    if tag is _SEQ:
        return [_plain_data(item, depth + 1, counted) for item in node.value]
    if tag is not _MAP:
        raise _NotPlain
    mapping: dict[Any, Any] = {}
    for key, value in node.value:
        if key.__class__ is not yaml.ScalarNode or key.tag not in (_PLAIN, _QUOTED):
            raise _NotPlain
        if key.value in mapping:
            raise _NotPlain
        counted[0] += 1
        mapping[key.value] = _plain_data(value, depth + 1, counted)
    return mapping


def _fast_data(text: str) -> Any:
    """The document's data through libyaml's composer, or ``_NotPlain``.

    Aliases are left to the builder (it locates each use, and bounds their
    expansion); so is a text that could hold more values than
    MAX_EXPANDED_NODES (a value takes at least one character), so that no
    oversized tree is composed first.
    """
    if "*" in text or len(text) >= MAX_EXPANDED_NODES:
        raise _NotPlain
    loader = _FastLoader(text)
    try:
        root = loader.get_single_node()
    except yaml.YAMLError:
        raise _NotPlain from None
    finally:
        loader.dispose()
    if root is None:
        raise _NotPlain
    counted = [0]
    data = _plain_data(root, 0, counted)
    if counted[0] > MAX_EXPANDED_NODES:
        raise _NotPlain
    return data


def _located_document(text: str, file: str) -> YamlDocument:
    """Parse with the position-tracking builder; raise :class:`SpecUnusable`."""
    builder = _DocumentBuilder()
    try:
        data = builder.build(text)
    except _Unusable as exc:
        raise SpecUnusable(
            [Diagnostic(file, exc.line, exc.column, (), exc.code, exc.message, exc.hint)]
        ) from None
    except RecursionError:  # pragma: no cover - guarded by MAX_DEPTH
        raise SpecUnusable(
            [Diagnostic(file, 1, 1, (), "yaml-too-deep", "the document nests too deeply", "")]
        ) from None
    return YamlDocument(file, data, builder.value_positions, builder.key_positions, text=text)


def parse_yaml_text(text: str, file: str = "<string>") -> YamlDocument:
    r"""Parse YAML text into a :class:`YamlDocument`; raise :class:`SpecUnusable`.

    libyaml composes the document first (about half the time of PyYAML's own
    ``yaml.load`` with libyaml); the positions are recorded only when a finding
    asks for one.  A text the fast path does not take as plain (an alias, a
    tag, a duplicate key, deep nesting, a syntax error) is read by the
    position-tracking builder at once, which locates the finding exactly as it
    always has.

    Examples
    --------
    >>> doc = parse_yaml_text("a:\n  - 1\n  - yes\n")
    >>> doc.data, doc.value_position(("a", 1))
    ({'a': [1, 'yes']}, (3, 5))
    """
    try:
        return YamlDocument(file, _fast_data(text), text=text)
    except _NotPlain:
        return _located_document(text, file)


def decode_source(raw: bytes, file: str) -> str:
    """Decode UTF-8 (with or without BOM); locate the first bad byte otherwise."""
    if raw.startswith(b"\xef\xbb\xbf"):
        raw = raw[3:]
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        before = raw[: exc.start]
        line = before.count(b"\n") + 1
        column = exc.start - (before.rfind(b"\n") + 1) + 1
        raise SpecUnusable(
            [
                Diagnostic(
                    file,
                    line,
                    column,
                    (),
                    "not-utf8",
                    f"byte 0x{raw[exc.start]:02x} is not valid UTF-8",
                    "save the file as UTF-8",
                )
            ]
        ) from None


def _unreadable(name: str, code: str, message: str, hint: str) -> SpecUnusable:
    return SpecUnusable([Diagnostic(name, 0, 0, (), code, message, hint)])


def _read_bytes(file_path: Path, name: str) -> bytes:
    """The file's bytes, within MAX_FILE_BYTES; each failure a finding about the file."""
    try:
        size = file_path.stat().st_size
        if size > MAX_FILE_BYTES:
            raise _unreadable(
                name,
                "file-too-large",
                f"the file is {size / 1048576:.1f} MiB; the limit is "
                f"{MAX_FILE_BYTES // 1048576} MiB",
                "split the study into several specs",
            )
        return file_path.read_bytes()
    except FileNotFoundError:
        raise _unreadable(
            name, "unreadable", "the file does not exist", "check the path (and the working folder)"
        ) from None
    except IsADirectoryError:
        raise _unreadable(
            name,
            "unreadable",
            "this is a folder, not a spec file",
            "name a .yaml file, or let `collabassess validate` search the folder",
        ) from None
    except OSError as exc:
        raise _unreadable(
            name,
            "unreadable",
            f"cannot read the file: {exc.strerror or exc}",
            "check the path and permissions",
        ) from None


def read_yaml_file(path: str | Path, display_name: str | None = None) -> YamlDocument:
    """Read and parse a spec file with size, encoding and structure limits.

    ``display_name`` is how findings and outputs name the file (default: the path).
    """
    name = display_name or str(path)
    return parse_yaml_text(decode_source(_read_bytes(Path(path), name), name), name)
