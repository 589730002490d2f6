"""Export a bag's topics to CSV: one file per topic, one row per message, flattened fields
(docs/analysis.md, "Export")."""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

import numpy as np

from .bagfile import RawTopic, read_bag
from .columns import decode_columns, decoder_for, flatten_message
from .errors import output_folder, reraise_corrupt


def csv_names(topics: list[str]) -> dict[str, str]:
    """Topic -> file name (``/a/b``: ``a__b.csv``), unique: names that collide (``/a/b``, ``/a__b``)
    carry 8 hex digits of the topic's SHA-1."""
    import hashlib
    from collections import Counter

    plain = {t: t.strip("/").replace("/", "__") + ".csv" for t in topics}
    taken = Counter(plain.values())
    return {t: (name if taken[name] == 1 else
                f"{name[:-4]}.{hashlib.sha1(t.encode('utf-8')).hexdigest()[:8]}.csv")
            for t, name in plain.items()}


def _expand(strings: dict[str, Any], columns: dict[str, np.ndarray]) -> list[tuple[str, Any]]:
    """(column name, constant or array of values) of one template segment's fields."""
    out: list[tuple[str, Any]] = []
    for path, val in strings.items():
        out += [(f"{path}[{k}]", v) for k, v in enumerate(val)] if isinstance(val, list) else [(path, val)]
    for path, col in columns.items():
        out += [(path, col)] if col.ndim == 1 else [(f"{path}[{k}]", col[:, k]) for k in range(col.shape[1])]
    return out


def _fmt(v: Any) -> Any:
    """A cell: floats as their repr (round-trip exact), the rest (int, bool, str) as csv writes them."""
    return repr(v) if isinstance(v, float) else v


def _topic_rows(raw: RawTopic) -> tuple[list[str], list[dict[str, Any]]]:
    """The topic's columns in definition order (those of its first message, then the others as
    they appear) and one ``{column: cell}`` per message."""
    if len(raw) == 0:
        return [], []
    rows: list[dict[str, Any]] = [{} for _ in range(len(raw))]
    col = decode_columns(raw)
    seen: dict[str, None] = {}
    for seg in col.segments:
        idx = seg.indices.tolist()
        for nm, val in _expand(seg.strings, seg.columns):
            seen.setdefault(nm, None)
            for r, v in zip(idx, val.tolist() if isinstance(val, np.ndarray) else [val] * len(idx)):
                rows[r][nm] = _fmt(v)
    dec = decoder_for(raw)
    for i in col.leftover.tolist():
        rows[i] = {nm: _fmt(v) for nm, v in flatten_message(dec(raw.message_bytes(i))).items()}
        seen.update(dict.fromkeys(rows[i]))
    rank = {c: k for k, c in enumerate(flatten_message(dec(raw.message_bytes(0))))}
    appearance = list(seen)
    return sorted(appearance, key=lambda c: (rank.get(c, len(rank)), appearance.index(c))), rows


@reraise_corrupt
def export_csv(bag: str | Path, out_dir: str | Path, topics: list[str] | None = None,
               allow_truncated: bool = False) -> dict[str, Path]:
    """Write one CSV per topic of ``bag`` into ``out_dir``; returns topic -> file. Raises AnalysisError."""
    contents = read_bag(bag, topics=topics, allow_truncated=allow_truncated)
    out = output_folder(out_dir, "export")
    written: dict[str, Path] = {}
    names = csv_names(sorted(contents.topics))
    for topic, raw in sorted(contents.topics.items()):
        columns, rows = _topic_rows(raw)
        path = out / names[topic]
        with open(path, "w", newline="", encoding="utf-8") as fh:
            w = csv.writer(fh)
            w.writerow(["log_time_ns", "publish_time_ns", *columns])
            for i, row in enumerate(rows):
                w.writerow([int(raw.log_time_ns[i]), int(raw.publish_time_ns[i]), *(row.get(c, "") for c in columns)])
        written[topic] = path
    return written
