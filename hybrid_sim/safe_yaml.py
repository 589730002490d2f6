"""The project's YAML loader, bounded for untrusted input (every YAML the project reads; RELIABILITY.md),
and its YAML writer (``metadata.yaml``, docs/bags.md).

:func:`load_yaml`: safe tags only, at most :data:`MAX_YAML_BYTES` of text, at most
:data:`MAX_YAML_NODES` nodes with every alias expanded (counted on the composed graph before
anything is constructed, so an alias bomb is refused in microseconds; a recursive alias is refused),
YAML 1.2 numbers (``1_0`` is the string ``"1_0"``; no sexagesimal ``1:30``). Errors are
:class:`YamlError` with one line that names the source and never formats the document's values.
"""

from __future__ import annotations

import math
import os
import re
import reprlib
from pathlib import Path
from typing import Any

import yaml

MAX_YAML_BYTES = 4 << 20
"""Largest YAML text accepted (4 MiB; the project's own files are below 50 kB)."""

MAX_YAML_NODES = 100_000
"""Largest document accepted, in nodes after alias expansion."""

_REPR_LIMIT = 80

_BaseLoader: type[yaml.SafeLoader] = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


class YamlError(ValueError):
    """A YAML text was refused: too large, too many expanded nodes, recursive, or not valid YAML."""


def bounded_repr(value: Any, limit: int = _REPR_LIMIT) -> str:
    """``repr(value)`` of at most about ``limit`` characters, at a cost bounded by ``limit``: the first
    items of a container, two levels deep; a cut string also says how long it was."""
    shown = reprlib.Repr()  # Python 3.11: limits are attributes, not constructor arguments
    shown.maxlevel, shown.maxdict = 2, 4
    shown.maxtuple = shown.maxlist = shown.maxarray = shown.maxset = shown.maxfrozenset = shown.maxdeque = 6
    shown.maxstring = shown.maxlong = shown.maxother = limit
    text = shown.repr(value)
    if len(text) > limit + 10:
        text = text[:limit] + "..."
    if isinstance(value, (str, bytes)) and len(value) > limit:
        text += f" ({len(value)} characters)"
    return text


class _Loader(_BaseLoader):  # type: ignore[misc, valid-type]  # the C loader when libyaml is there
    """Safe loader with YAML 1.2-style int/float resolution (no ``_`` digit separators, no base 60)."""


_Loader.yaml_implicit_resolvers = {
    key: [(tag, regexp) for tag, regexp in resolvers if tag not in ("tag:yaml.org,2002:int", "tag:yaml.org,2002:float")]
    for key, resolvers in _BaseLoader.yaml_implicit_resolvers.items()
}
_NUMBER_RESOLVERS = (
    ("tag:yaml.org,2002:int", re.compile(r"^(?:[-+]?0b[01]+|[-+]?0[0-7]+|[-+]?(?:0|[1-9][0-9]*)|[-+]?0x[0-9a-fA-F]+)$"),
     list("-+0123456789")),
    ("tag:yaml.org,2002:float", re.compile(
        r"^(?:[-+]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][-+]?[0-9]+)?|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$"),
     list("-+0123456789.")),
)
"""The loader's YAML 1.2-style numbers: (tag, pattern, first characters)."""
for _tag, _pattern, _first in _NUMBER_RESOLVERS:
    _Loader.add_implicit_resolver(_tag, _pattern, _first)


_LINE_BREAKS = "\n\x85\u2028\u2029"
_BREAK_RUNS = re.compile(f"([{_LINE_BREAKS}]+)")
_SPACE_BREAK = re.compile(f" [{_LINE_BREAKS}]")
_BREAK_SPACE = re.compile(f"[{_LINE_BREAKS}] ")
_NOT_PRINTABLE = {  # by allow_unicode: a character PyYAML's analyze_scalar calls special
    True: re.compile(r"[^\n\x20-\x7e\x85\xa0-\ud7ff\ue000-\ufefe\uff00-\ufffd\U00010000-\U0010fffe]"),
    False: re.compile(r"[^\n\x20-\x7e]"),
}
_ANALYSES: dict[tuple[str, bool], Any] = {}
_ANALYSES_MAX_CHARS = 1 << 20
"""The scalar analyses :class:`_Dumper` keeps (PyYAML's ``ScalarAnalysis`` by text), at most this many characters of text."""
_analysed_chars = 0


class _Dumper(yaml.SafeDumper):
    """Safe dumper that indents a sequence under its key (yaml-cpp's layout), writes no anchors and
    quotes every string that YAML 1.1 or :class:`_Loader` would read as another type (``yes``, ``1e5``).
    A scalar's analysis is kept for the next dump of the same text (that of a multi-line one found by
    regular expressions), a plain scalar is written whole, a literal block line by line (PyYAML's emitter
    does all three character by character): the same text, at a cost that does not grow with each dump
    of a long literal (a bag's ``custom_data``, dumped three times per bag)."""

    def ignore_aliases(self, data: Any) -> bool:
        return True

    def increase_indent(self, flow: bool = False, indentless: bool = False) -> None:
        super().increase_indent(flow, False)

    def analyze_scalar(self, scalar: str) -> Any:
        """PyYAML's analysis of ``scalar``, kept by text (it depends on the text and ``allow_unicode`` only)."""
        global _analysed_chars
        key = (scalar, bool(self.allow_unicode))
        analysis = _ANALYSES.get(key)
        if analysis is None:
            analysis = self._analyze_lines(scalar) if _BREAK_RUNS.search(scalar) else super().analyze_scalar(scalar)
            if _analysed_chars + len(scalar) > _ANALYSES_MAX_CHARS:
                _ANALYSES.clear()
                _analysed_chars = 0
            _ANALYSES[key] = analysis
            _analysed_chars += len(scalar)
        return analysis

    def _analyze_lines(self, scalar: str) -> Any:
        """PyYAML's analysis of a scalar with a line break, from four searches: such a scalar is never plain;
        single-quoted unless a space meets a break or a character is special, a block unless a space ends
        it, a space precedes a break or a character is special."""
        special = _NOT_PRINTABLE[bool(self.allow_unicode)].search(scalar) is not None
        space_break = _SPACE_BREAK.search(scalar) is not None
        return yaml.emitter.ScalarAnalysis(
            scalar=scalar, empty=False, multiline=True, allow_flow_plain=False, allow_block_plain=False,
            allow_single_quoted=not (special or space_break or _BREAK_SPACE.search(scalar)), allow_double_quoted=True,
            allow_block=not (special or space_break or scalar.endswith(" ")))

    def write_plain(self, text: str, split: bool = True) -> None:
        """PyYAML's ``Emitter.write_plain`` in one write where it cannot fold a line (infinite width, no
        line break in ``text``): the text, after a space unless one was just written."""
        if self.best_width != math.inf or _BREAK_RUNS.search(text):
            super().write_plain(text, split)
            return
        if self.root_context:
            self.open_ended = True
        if not text:
            return
        if not self.whitespace:
            text = " " + text
        self.whitespace = self.indention = False
        self.column += len(text)
        self.stream.write(text.encode(self.encoding) if self.encoding else text)

    def write_literal(self, text: str) -> None:
        """PyYAML's ``Emitter.write_literal``, a run of line breaks or of other characters at a time."""
        hints = self.determine_block_hints(text)
        self.write_indicator("|" + hints, True)
        if hints[-1:] == "+":
            self.open_ended = True
        self.write_line_break()
        parts = _BREAK_RUNS.split(text)  # lines and runs of breaks, alternating; the first and last are lines
        for i, part in enumerate(parts):
            if i % 2:
                for br in part:
                    self.write_line_break(None if br == "\n" else br)
            elif part:
                self.write_indent()
                self.stream.write(part.encode(self.encoding) if self.encoding else part)
                if i == len(parts) - 1:
                    self.write_line_break()

    def represent_str(self, data: str) -> yaml.ScalarNode:
        """A multi-line string as a literal block (``|``) when it can be one, else quoted."""
        return self.represent_scalar("tag:yaml.org,2002:str", data, style="|" if "\n" in data else None)


for _tag, _pattern, _first in _NUMBER_RESOLVERS:
    _Dumper.add_implicit_resolver(_tag, _pattern, _first)
_Dumper.add_representer(str, _Dumper.represent_str)


def dump_yaml(value: Any) -> str:
    """``value`` as block YAML: keys in their given order, UTF-8 text, long lines not folded."""
    return yaml.dump(value, Dumper=_Dumper, default_flow_style=False, sort_keys=False, allow_unicode=True,
                     width=float("inf"))


def _expanded_size(root: yaml.Node, what: str) -> int:
    """Nodes of the document with every alias expanded (memoised over the shared node graph)."""
    sizes: dict[int, int] = {}
    on_path: set[int] = set()
    stack: list[tuple[yaml.Node, bool]] = [(root, False)]
    while stack:
        node, done = stack.pop()
        key = id(node)
        if done:
            on_path.discard(key)
            if isinstance(node, yaml.MappingNode):
                total = 1 + sum(sizes[id(k)] + sizes[id(v)] for k, v in node.value)
            elif isinstance(node, yaml.SequenceNode):
                total = 1 + sum(sizes[id(v)] for v in node.value)
            else:
                total = 1
            if total > MAX_YAML_NODES:
                raise YamlError(f"{what}: YAML expands to more than {MAX_YAML_NODES} nodes (alias bomb?); refused")
            sizes[key] = total
            continue
        if key in sizes:
            continue
        if key in on_path:
            raise YamlError(f"{what}: YAML holds a recursive alias; refused")
        on_path.add(key)
        stack.append((node, True))
        if isinstance(node, yaml.MappingNode):
            for k, v in node.value:
                stack.extend(((v, False), (k, False)))
        elif isinstance(node, yaml.SequenceNode):
            stack.extend((v, False) for v in node.value)
    return sizes[id(root)]


def _one_line(exc: yaml.YAMLError) -> str:
    mark = getattr(exc, "problem_mark", None)
    problem = getattr(exc, "problem", None) or type(exc).__name__
    where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
    return f"{str(problem)[:_REPR_LIMIT]}{where}"


def load_yaml(text: str | bytes, what: str = "<yaml>") -> Any:
    """Parse one YAML document within the limits (see the module docstring); ``what`` names it in errors."""
    if len(text) > MAX_YAML_BYTES:
        unit = "bytes" if isinstance(text, bytes) else "characters"
        raise YamlError(f"{what}: {len(text)} {unit} of YAML, over the limit of {MAX_YAML_BYTES}")
    if isinstance(text, bytes):
        try:
            text = text.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise YamlError(f"{what}: not UTF-8 text (byte {exc.start})") from None
    loader = _Loader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        _expanded_size(node, what)
        return loader.construct_document(node)
    except yaml.YAMLError as exc:
        raise YamlError(f"{what}: not valid YAML ({_one_line(exc)})") from None
    except RecursionError:
        raise YamlError(f"{what}: YAML nested too deeply") from None
    finally:
        loader.dispose()


class FileLimitError(ValueError):
    """A file that :func:`read_limited_file` refuses; the message says why (one line)."""


def read_limited_file(path: Path, max_bytes: int, limit_name: str) -> bytes:
    """The bytes of the regular file ``path`` (at most ``max_bytes``; reads at most one byte more).
    ``limit_name`` names the limit in the error, e.g. ``MAX_YAML_BYTES``."""
    try:
        if not path.is_file():
            raise FileLimitError("not a regular file (a device, FIFO or folder)")
        with open(path, "rb") as handle:
            data = handle.read(max_bytes + 1)
    except OSError as exc:
        raise FileLimitError(f"cannot read ({exc.strerror or type(exc).__name__})") from None
    if len(data) > max_bytes:
        raise FileLimitError(f"larger than {max_bytes} bytes (the limit {limit_name})")
    return data


def read_yaml_file(path: str | os.PathLike[str]) -> bytes:
    """The bytes of the regular file ``path``, at most :data:`MAX_YAML_BYTES` (:class:`YamlError` otherwise)."""
    p = Path(path)
    try:
        return read_limited_file(p, MAX_YAML_BYTES, "MAX_YAML_BYTES")
    except FileLimitError as exc:
        raise YamlError(f"{p}: {exc}") from None


def load_yaml_file(path: str | os.PathLike[str]) -> Any:
    """:func:`load_yaml` of a regular file, reading at most ``MAX_YAML_BYTES + 1`` bytes of it."""
    return load_yaml(read_yaml_file(path), str(Path(path)))
