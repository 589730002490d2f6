"""Columnar decoding of CDR messages into numpy arrays, one byte layout per message shape verified
against ``mcap_ros2``'s decoder (docs/analysis.md, "How a bag is read")."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .errors import AnalysisError

_PRIM = {
    "bool": ("u1", 1), "byte": ("u1", 1), "char": ("i1", 1), "int8": ("i1", 1), "uint8": ("u1", 1),
    "int16": ("i2", 2), "uint16": ("u2", 2), "int32": ("i4", 4), "uint32": ("u4", 4),
    "int64": ("i8", 8), "uint64": ("u8", 8), "float32": ("f4", 4), "float64": ("f8", 8),
}


@dataclass(frozen=True)
class ChannelInfo:
    """A channel of the bag (merged by topic over channels and files)."""

    topic: str
    type_name: str  # schema name, e.g. "sensor_msgs/msg/JointState"
    schema_encoding: str  # "ros2msg" expected
    schema_data: bytes  # the concatenated message definition
    message_encoding: str  # "cdr" expected
    metadata: dict[str, str]


class TopicView:
    """What a topic's reader hands the loaders besides payloads: its channel and log times."""

    channel: ChannelInfo
    log_time_ns: np.ndarray

    @property
    def topic(self) -> str:
        return self.channel.topic

    @property
    def type_name(self) -> str:
        return self.channel.type_name

    def __len__(self) -> int:
        return int(self.log_time_ns.size)


@dataclass
class RawTopic(TopicView):
    """All messages of one topic in log-time order; payload ``i`` is ``buffer[starts[i] : starts[i] + lengths[i]]``."""

    channel: ChannelInfo
    log_time_ns: np.ndarray  # int64, sorted
    publish_time_ns: np.ndarray  # int64
    buffer: np.ndarray  # uint8, the payloads back to back
    starts: np.ndarray  # int64
    lengths: np.ndarray  # int64
    total_count: int = 0  # messages of the topic in the bag (> len(self) when sampled)

    def message_bytes(self, i: int) -> bytes:
        """The serialized payload of message ``i`` (log-time order)."""
        s = int(self.starts[i])
        return self.buffer[s : s + int(self.lengths[i])].tobytes()


EMPTY_STRUCT_MEMBER = "structure_needs_at_least_one_member"  # rosbags' name for an empty message's one byte


class LayoutError(Exception):
    """A template could not be laid out or did not verify against the reference decoder."""


@dataclass(frozen=True)
class Leaf:
    path: str
    dtype: str  # numpy kind+size without byte order, e.g. "f8"
    offset: int  # byte offset of the first element in the payload
    count: int  # number of elements (1 for a scalar)
    is_array: bool
    is_bool: bool


@dataclass
class Layout:
    leaves: list[Leaf]
    strings: dict[str, Any]  # path -> str or list[str] (constant for this template)
    struct_pos: np.ndarray  # byte positions that define the shape
    little_endian: bool
    struct_values: np.ndarray | None = None  # the template's bytes at struct_pos


@dataclass
class Segment:
    """Messages of one template: their indices (into the topic), constant strings and numeric columns."""

    indices: np.ndarray
    strings: dict[str, Any]
    columns: dict[str, np.ndarray]  # path -> (n,) for scalars, (n, count) for arrays


@dataclass
class Columnar:
    segments: list[Segment]
    leftover: np.ndarray  # indices not covered by any template (decode them one by one)
    n: int

    def column(self, path: str, dtype=np.float64, fill=np.nan) -> np.ndarray | None:
        """One scalar column over all messages (``fill`` where a segment lacks it); None if absent."""
        out = None
        for seg in self.segments:
            col = seg.columns.get(path)
            if col is None or col.ndim != 1:
                continue
            if out is None:
                out = np.full(self.n, fill, dtype=dtype)
            out[seg.indices] = col
        return out


# ------------------------------------------------------------------ schema handling


def decoder_for(raw: RawTopic) -> Callable[[bytes], Any]:
    """The ``mcap_ros2`` decoder for a topic's schema (raises AnalysisError if it cannot be built)."""
    from mcap_ros2.decoder import DecoderFactory

    from hybrid_sim.bag.reader import Schema

    ch = raw.channel
    try:
        dec = DecoderFactory().decoder_for(
            ch.message_encoding, Schema(id=1, name=ch.type_name, encoding=ch.schema_encoding, data=ch.schema_data))
    except Exception as exc:  # the vendored parser raises assorted exception types
        raise AnalysisError(f"{ch.topic}: cannot parse the schema of {ch.type_name} ({exc})") from None
    if dec is None:
        raise AnalysisError(f"{ch.topic}: no ROS 2 decoder for encoding {ch.message_encoding}/{ch.schema_encoding}")
    return dec


def _msgdefs(type_name: str, schema_text: str) -> dict[str, Any]:
    """The message definitions of a ``ros2msg`` schema, ``{"pkg/msg/Type": fields}``, parsed by
    rosbags' public parser (``rosbags.typesys.get_types_from_msg``; fields in its ``Nodetype`` form)."""
    from rosbags.typesys import get_types_from_msg

    return {name: fields for name, (_consts, fields) in get_types_from_msg(schema_text, type_name).items()}


class _Walker:
    def __init__(self, data: bytes, defs: dict[str, Any]):
        if len(data) < 4:
            raise LayoutError("payload shorter than the CDR header")
        self.data = data
        self.off = 4
        self.le = bool(data[1] & 1)
        self.defs = defs
        self.leaves: list[Leaf] = []
        self.strings: dict[str, Any] = {}
        self.struct: list[int] = [0, 1, 2, 3]

    def align(self, size: int) -> None:
        r = (self.off - 4) % size
        if r:
            self.off += size - r

    def u32(self) -> int:
        self.align(4)
        if self.off + 4 > len(self.data):
            raise LayoutError("length prefix beyond the payload")
        v = int.from_bytes(self.data[self.off : self.off + 4], "little" if self.le else "big")
        self.struct.extend(range(self.off, self.off + 4))
        self.off += 4
        return v

    def string(self) -> str:
        n = self.u32()
        if self.off + n > len(self.data):
            raise LayoutError("string beyond the payload")
        self.struct.extend(range(self.off, self.off + n))
        s = self.data[self.off : self.off + n - 1].decode("utf-8") if n > 1 else ""
        self.off += n
        return s

    def message(self, fields: Any, prefix: str) -> None:
        from rosbags.interfaces import Nodetype

        if [name for name, _ in fields] == [EMPTY_STRUCT_MEMBER]:
            self.off += 1  # the uint8 ROS 2 adds to empty structures
            return
        for name, (kind, detail) in fields:
            path = f"{prefix}{name}"
            is_array = kind in (Nodetype.ARRAY, Nodetype.SEQUENCE)
            n = 1
            if is_array:
                (element_kind, element_detail), length = detail
                n = length if kind == Nodetype.ARRAY else self.u32()
                kind, detail = element_kind, element_detail
            if kind == Nodetype.NAME:
                nested = self.defs.get(detail)
                if nested is None:
                    raise LayoutError(f"no definition for {detail}")
                if is_array:
                    for k in range(n):
                        self.message(nested, f"{path}[{k}].")
                else:
                    self.message(nested, f"{path}.")
                continue
            base = detail[0]
            if base == "string":
                self.strings[path] = [self.string() for _ in range(n)] if is_array else self.string()
                continue
            if base not in _PRIM:
                raise LayoutError(f"unsupported primitive {base}")  # wstring among them
            dt, size = _PRIM[base]
            if is_array:
                if n and size > 1:
                    self.align(size)
                start = self.off
                self.off += n * size
                self.leaves.append(Leaf(path, dt, start, n, True, base == "bool"))
            else:
                self.align(size)
                self.leaves.append(Leaf(path, dt, self.off, 1, False, base == "bool"))
                self.off += size
            if self.off > len(self.data):
                raise LayoutError("field beyond the payload")


def _np_dtype(leaf: Leaf, little: bool) -> np.dtype:
    return np.dtype(("<" if little else ">") + leaf.dtype)


def get_path(obj: Any, path: str) -> Any:
    """``get_path(msg, "status[0].values[1].value")``: follow attribute names and [k] indices."""
    cur = obj
    for part in path.split("."):
        name, _, rest = part.partition("[")
        cur = getattr(cur, name)
        while rest:
            k, _, rest = rest.partition("]")
            cur = cur[int(k)]
            rest = rest[1:] if rest.startswith("[") else rest
    return cur


def _same(a: Any, b: Any) -> bool:
    """Equal numbers (NaN equal to NaN) of the same shape; bytes as their values."""
    def floats(x: Any) -> np.ndarray:
        return np.asarray(list(x) if isinstance(x, (bytes, bytearray)) else x, dtype=float)

    return bool(np.array_equal(floats(a), floats(b), equal_nan=True))


def layout_of(data: bytes, defs: dict[str, Any], type_name: str, decoder: Callable[[bytes], Any]) -> Layout:
    """Lay out one template and verify it against the reference decoder."""
    root = defs.get(type_name)
    if root is None:
        raise LayoutError(f"no definition for {type_name}")
    w = _Walker(data, defs)
    try:
        w.message(root, "")
    except (UnicodeDecodeError, IndexError, ValueError) as exc:
        raise LayoutError(str(exc)) from None
    pos = np.asarray(sorted(set(w.struct)), dtype=np.int64)
    lay = Layout(leaves=w.leaves, strings=w.strings, struct_pos=pos, little_endian=w.le,
                 struct_values=np.frombuffer(data, dtype=np.uint8)[pos].copy())
    try:
        ref = decoder(data)
    except Exception as exc:  # the reference decoder raises assorted exception types
        raise LayoutError(f"reference decoder failed: {exc}") from None
    buf = np.frombuffer(data, dtype=np.uint8)
    for leaf in lay.leaves:
        dt = _np_dtype(leaf, lay.little_endian)
        vals = buf[leaf.offset : leaf.offset + leaf.count * dt.itemsize].view(dt)
        want = get_path(ref, leaf.path)
        got: Any = vals if leaf.is_array else vals[0]
        if leaf.is_bool:
            got = got != 0
        if not _same(got, want):
            raise LayoutError(f"field {leaf.path}: layout {got!r} != decoder {want!r}")
    for path, val in lay.strings.items():
        want = get_path(ref, path)
        if list(want) != val if isinstance(val, list) else want != val:
            raise LayoutError(f"field {path}: layout {val!r} != decoder {want!r}")
    return lay


# ------------------------------------------------------------------ bulk decoding


def _rows(raw: RawTopic, idx: np.ndarray, length: int) -> np.ndarray | None:
    """A zero-copy (n, length) view of messages ``idx`` when they lie back to back in the buffer."""
    if idx.size == 0:
        return None
    st = raw.starts[idx]
    s0 = int(st[0])
    if idx.size == 1 or np.all(np.diff(st) == length):
        return raw.buffer[s0 : s0 + idx.size * length].reshape(idx.size, length)
    return None


def _gather(raw: RawTopic, idx: np.ndarray, rows: np.ndarray | None, pos: np.ndarray) -> np.ndarray:
    if rows is not None:
        return rows[:, pos]
    return raw.buffer[raw.starts[idx][:, None] + pos[None, :]]


def _span(raw: RawTopic, idx: np.ndarray, rows: np.ndarray | None, start: int, nbytes: int) -> np.ndarray:
    if rows is not None:
        return np.ascontiguousarray(rows[:, start : start + nbytes])
    return raw.buffer[raw.starts[idx][:, None] + np.arange(start, start + nbytes)[None, :]]


class SchemaCache:
    """Parsed definitions, the reference decoder and the verified layouts of one topic, reused across
    calls (the reader decodes a topic chunk by chunk)."""

    def __init__(self, raw: RawTopic) -> None:
        self.decoder = decoder_for(raw)
        try:
            self.defs: dict[str, Any] | None = _msgdefs(raw.type_name, raw.channel.schema_data.decode("utf-8"))
        except Exception:  # noqa: BLE001 - a schema rosbags cannot parse: everything is decoded one by one
            self.defs = None
        self.layouts: dict[int, list[Layout]] = {}
        self.selected: dict[tuple[int, tuple[str, ...] | None], tuple[list[Leaf], dict[str, Any]]] = {}


def decode_columns(raw: RawTopic, fields: Sequence[str] | None = None, *, max_templates: int = 64,
                   cache: SchemaCache | None = None) -> Columnar:
    """Decode a topic's numeric fields (path prefixes ``fields``, e.g. ``("header.stamp", "velocity")``;
    default all) into columns, reusing the topic's ``cache``; the messages of templates that fail to lay
    out or verify are left over (``Columnar.leftover``). Raises AnalysisError if the schema cannot be built."""
    n = len(raw)
    if n == 0:
        return Columnar([], np.zeros(0, np.int64), 0)
    cache = cache or SchemaCache(raw)
    if cache.defs is None:
        return Columnar([], np.arange(n), n)

    def wanted(path: str) -> bool:
        if fields is None:
            return True
        return any(path == f or path.startswith(f + ".") or path.startswith(f + "[") for f in fields)

    done = np.zeros(n, dtype=bool)
    skipped = np.zeros(n, dtype=bool)
    segments: list[Segment] = []
    lengths = raw.lengths
    while len(segments) < max_templates:
        pending = np.flatnonzero(~(done | skipped))
        if pending.size == 0:
            break
        i0 = int(pending[0])
        length = int(lengths[i0])
        cand = pending[lengths[pending] == length]
        rows = _rows(raw, cand, length)
        lay: Layout | None = None
        ok = np.zeros(0, dtype=bool)  # the candidates that match lay
        for known in cache.layouts.get(length, ()):
            test = np.all(_gather(raw, cand, rows, known.struct_pos) == known.struct_values, axis=1)
            if test[0]:
                lay, ok = known, test
                break
        if lay is None:
            tmpl = raw.message_bytes(i0)
            try:
                lay = layout_of(tmpl, cache.defs, raw.type_name, cache.decoder)
            except LayoutError:
                skipped[i0] = True  # decoded one by one by the caller
                continue
            cache.layouts.setdefault(length, []).append(lay)
            ok = np.all(_gather(raw, cand, rows, lay.struct_pos) == lay.struct_values, axis=1)
        match = cand[ok]
        if not ok.all():
            rows = _rows(raw, match, length)
        key = (id(lay), tuple(fields) if fields is not None else None)
        sel = cache.selected.get(key)
        if sel is None:
            sel = cache.selected[key] = ([leaf for leaf in lay.leaves if wanted(leaf.path)],
                                         {p: v for p, v in lay.strings.items() if wanted(p)})
        cols: dict[str, np.ndarray] = {}
        for leaf in sel[0]:
            dt = _np_dtype(leaf, lay.little_endian)
            nbytes = leaf.count * dt.itemsize
            vals = _span(raw, match, rows, leaf.offset, nbytes).view(dt).reshape(match.size, leaf.count)
            vals = vals.astype(dt.newbyteorder("=")) if not dt.isnative else vals
            if leaf.is_bool:
                vals = vals != 0
            cols[leaf.path] = vals if leaf.is_array else vals[:, 0]
        segments.append(Segment(indices=match, strings=sel[1], columns=cols))
        done[match] = True
    leftover = np.flatnonzero(~done)
    return Columnar(segments, leftover, n)


class ColumnTopic(TopicView):
    """A topic decoded into ``columnar`` (log-time-ordered indices) while reading, payloads never copied;
    ``message_bytes(i)`` of the left-over messages only."""

    def __init__(self, channel, log, columnar: Columnar, leftover_bytes: dict[int, bytes], total: int):
        self.channel = channel
        self.log_time_ns = log
        self.columnar = columnar
        self._leftover = leftover_bytes
        self.total_count = total

    def message_bytes(self, i: int) -> bytes:
        try:
            return self._leftover[int(i)]
        except KeyError:
            raise IndexError(f"{self.topic}: message {i} was decoded into columns, its bytes are not kept") from None


class ColumnAccumulator:
    """Reader sink: decodes each chunk's messages of a topic into columns right away."""

    def __init__(self, channel, fields: Sequence[str] | None) -> None:
        self.channel = channel
        self.fields = tuple(fields) if fields is not None else None
        self.cache: SchemaCache | None = None
        self.parts: list[tuple[Columnar, int]] = []
        self.log: list[np.ndarray] = []
        self.leftover: dict[int, bytes] = {}
        self.n = 0

    def add_records(self, data: bytes, log: np.ndarray, pub: np.ndarray, lengths: np.ndarray,
                    starts: np.ndarray) -> None:
        """Decode one chunk's messages of the topic (payload ``i``: ``lengths[i]`` bytes at ``starts[i]``;
        never none: the reader passes the messages it found)."""
        view = RawTopic(channel=self.channel, log_time_ns=log, publish_time_ns=pub,
                        buffer=np.frombuffer(data, dtype=np.uint8), starts=starts, lengths=lengths)
        if self.cache is None:
            self.cache = SchemaCache(view)
        col = decode_columns(view, self.fields, max_templates=16, cache=self.cache)
        for i in col.leftover.tolist():
            self.leftover[self.n + i] = view.message_bytes(i)
        self.parts.append((col, self.n))
        self.log.append(log)
        self.n += len(view)

    def finish(self, channel) -> ColumnTopic:
        log = np.concatenate(self.log) if self.log else np.zeros(0, np.int64)
        order = np.argsort(log, kind="stable")
        inverse = np.empty_like(order)
        inverse[order] = np.arange(order.size)
        segments = []
        for col, base in self.parts:
            for seg in col.segments:
                segments.append(Segment(indices=inverse[base + seg.indices], strings=seg.strings, columns=seg.columns))
        leftover = {int(inverse[i]): b for i, b in self.leftover.items()}
        columnar = Columnar(segments, np.array(sorted(leftover), dtype=np.int64), int(log.size))
        return ColumnTopic(channel, log[order], columnar, leftover, int(log.size))


def flatten_message(msg: Any, prefix: str = "") -> dict[str, Any]:
    """Flatten a decoded message into ``{"a.b[2].c": value}`` (numbers, strings; bytes as lists)."""
    out: dict[str, Any] = {}
    slots = getattr(type(msg), "__slots__", None)
    names = list(slots) if slots else list(vars(msg))
    for name in names:
        val = getattr(msg, name)
        path = f"{prefix}{name}"
        if hasattr(val, "__slots__") or hasattr(val, "__dict__") and not isinstance(val, (str, bytes)):
            out.update(flatten_message(val, path + "."))
        elif isinstance(val, (list, tuple, bytes, bytearray, np.ndarray)):
            items = list(val)
            if items and (hasattr(items[0], "__slots__") or hasattr(items[0], "__dict__")):
                for k, it in enumerate(items):
                    out.update(flatten_message(it, f"{path}[{k}]."))
            else:
                for k, it in enumerate(items):
                    out[f"{path}[{k}]"] = it
        else:
            out[path] = val
    return out
