"""Export a bag's topics to CSV: one file per topic, one row per message, flattened fields
(docs/analysis.md, "Export")."""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

import numpy as np

from .bagfile import RawTopic, read_bag
from .columns import decode_columns, decoder_for, flatten_message
from .errors import AnalysisError, reraise_corrupt

__all__ = ["csv_name", "csv_names", "export_csv"]


def csv_name(topic: str) -> str:
    return topic.strip("/").replace("/", "__") + ".csv"


def csv_names(topics: list[str]) -> dict[str, str]:
    """Topic -> file name, unique: colliding names carry a hash of the topic (module docstring)."""
    import hashlib
    from collections import Counter

    plain = {t: csv_name(t) for t in topics}
    taken = Counter(plain.values())
    return {t: (name if taken[name] == 1 else
                f"{name[:-4]}.{hashlib.sha1(t.encode('utf-8')).hexdigest()[:8]}.csv")
            for t, name in plain.items()}


def _expand(seg_strings: dict[str, Any], seg_cols: dict[str, np.ndarray]) -> tuple[list[str], list[Any]]:
    """Column names and per-column values (constant or array) of one template segment."""
    names: list[str] = []
    values: list[Any] = []
    for path, val in seg_strings.items():
        if isinstance(val, list):
            for k, s in enumerate(val):
                names.append(f"{path}[{k}]")
                values.append(s)
        else:
            names.append(path)
            values.append(val)
    for path, col in seg_cols.items():
        if col.ndim == 1:
            names.append(path)
            values.append(col)
        else:
            for k in range(col.shape[1]):
                names.append(f"{path}[{k}]")
                values.append(col[:, k])
    return names, values


def _fmt(v: Any) -> Any:
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, (bytes, bytearray)):
        return v.hex()
    return v


def _topic_rows(raw: RawTopic) -> tuple[list[str], list[list[Any]]]:
    n = len(raw)
    per_msg: list[dict[str, Any] | None] = [None] * n
    order: dict[str, None] = {}
    col = decode_columns(raw)
    seg_data = []
    for seg in col.segments:
        names, values = _expand(seg.strings, seg.columns)
        # field order as in the definition: rebuild from the template's flattened decode
        for nm in names:
            order.setdefault(nm, None)
        seg_data.append((seg.indices, names, values))
    if col.leftover.size:
        dec = decoder_for(raw)
        for i in col.leftover.tolist():
            flat = flatten_message(dec(raw.message_bytes(i)))
            per_msg[i] = flat
            for nm in flat:
                order.setdefault(nm, None)
    columns = list(order)
    index = {c: k for k, c in enumerate(columns)}
    rows: list[list[Any]] = [[""] * len(columns) for _ in range(n)]
    for idx, names, values in seg_data:
        for nm, val in zip(names, values):
            k = index[nm]
            if isinstance(val, np.ndarray):
                lst = val.tolist()
                for r, v in zip(idx.tolist(), lst):
                    rows[r][k] = _fmt(v)
            else:
                for r in idx.tolist():
                    rows[r][k] = val
    for i, decoded in enumerate(per_msg):
        if decoded is not None:
            for nm, v in decoded.items():
                rows[i][index[nm]] = _fmt(v)
    return columns, rows


def _definition_order(raw: RawTopic, columns: list[str]) -> list[str]:
    """Order the columns as the message definition does (a decoded first message gives the order)."""
    if len(raw) == 0:
        return columns
    first = list(flatten_message(decoder_for(raw)(raw.message_bytes(0))))
    rank = {c: k for k, c in enumerate(first)}
    return sorted(columns, key=lambda c: (rank.get(c, len(rank)), columns.index(c)))


@reraise_corrupt
def export_csv(bag: str | Path, out_dir: str | Path, topics: list[str] | None = None,
               allow_truncated: bool = False) -> dict[str, Path]:
    """Write one CSV per topic of ``bag`` into ``out_dir``; returns topic -> file. Raises AnalysisError."""
    contents = read_bag(bag, topics=topics, allow_truncated=allow_truncated)
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise AnalysisError(f"{out}: cannot create the export folder ({exc.strerror})") from None
    written: dict[str, Path] = {}
    names = csv_names(sorted(contents.topics))
    for topic, raw in sorted(contents.topics.items()):
        columns, rows = _topic_rows(raw)
        ordered = _definition_order(raw, columns)
        perm = [columns.index(c) for c in ordered]
        path = out / names[topic]
        with open(path, "w", newline="", encoding="utf-8") as fh:
            w = csv.writer(fh)
            w.writerow(["log_time_ns", "publish_time_ns", *ordered])
            for i, row in enumerate(rows):
                w.writerow([int(raw.log_time_ns[i]), int(raw.publish_time_ns[i]), *(row[k] for k in perm)])
        written[topic] = path
    return written
