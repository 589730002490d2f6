"""The simulator's topics of a bag as numpy time series (:class:`RunData`), in seconds from the
run's first state stamp; the unstamped regime topic is put on the stamp clock through the joint
states (docs/analysis.md, "Time axis")."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from hybrid_sim.interface import topics as T
from hybrid_sim.interface.decoder import stamp_ns_of

from .columns import ColumnTopic, RawTopic, decoder_for, get_path
from .errors import AnalysisError, reraise_corrupt

if TYPE_CHECKING:
    from .bagfile import BagContents

DIAGNOSTICS_SAMPLE_PERIOD_S = 10.0
"""s of log time per decoded diagnostics or ledger message (plus the first and the last: their totals are cumulative)."""

ANALYSIS_TOPICS = (T.JOINT_STATES, T.BATTERY, T.ODOMETRY, T.FUEL, T.LEDGER, T.DIAGNOSTICS, T.LEGACY_DIAGNOSTICS,
                   T.REGIME, T.TARGET_SPEED)
"""The topics the analysis reads; ``load_run(path, extra_topics=...)`` adds torque_cmd."""


@dataclass
class Series:
    """One topic as arrays: ``t_s`` (relative seconds), ``stamp_ns``/``log_ns`` (absolute) and fields."""

    topic: str
    t_s: np.ndarray
    stamp_ns: np.ndarray
    log_ns: np.ndarray
    fields: dict[str, np.ndarray]

    def __len__(self) -> int:
        return int(self.t_s.size)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.fields[name]


@dataclass
class RunData:
    """Everything the analysis needs from a bag, as arrays (any member may be None: topic missing)."""

    path: Path
    joints: Series | None  # fields "position.<joint>", "velocity.<joint>", "effort.<joint>"
    joint_names: tuple[str, ...]
    battery: Series | None  # voltage_v, current_a (BatteryState sign: < 0 discharging), soc, charge_ah, capacity_ah
    odometry: Series | None  # distance_m, speed_mps
    fuel: Series | None  # fuel_g, fuel_rate_g_s, fuel_l
    target: Series | None  # speed_mps
    torque_cmd: Series | None  # "effort.<name>"
    regime_t_s: np.ndarray | None
    regime_names: list[str] | None
    diagnostics: list[tuple[float, dict[str, dict[str, str]]]]  # (t_s, {status name: {key: value}}), sampled
    message_counts: dict[str, int]
    metadata: dict | None
    truncated: bool = False  # a file had no summary and was read up to its last complete chunk
    stamp_periods: dict[str, np.ndarray] = field(default_factory=dict)  # topic -> stamp diffs (s)
    ledger: list[tuple[float, dict[str, float]]] = field(default_factory=list)  # /powertrain/ledger (t_s, {entry: J}), sampled


def _stamps(raw: ColumnTopic) -> np.ndarray:
    """The header stamps of a topic's messages, ns (its log times when it carries none)."""
    sec = raw.columnar.column("header.stamp.sec", dtype=np.int64, fill=0)
    nsec = raw.columnar.column("header.stamp.nanosec", dtype=np.int64, fill=0)
    if sec is None or nsec is None or (not np.any(sec) and not np.any(nsec)):
        return raw.log_time_ns.copy()
    return sec * 1_000_000_000 + nsec


def _scalar_series(raw: ColumnTopic, spec: dict[str, str]) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Stamps and the named scalar fields (``{out name: message path}``) of a stamped topic."""
    col = raw.columnar
    stamp = _stamps(raw)
    out = {}
    for name, path in spec.items():
        c = col.column(path)
        out[name] = c if c is not None else np.full(len(raw), np.nan)
    for i, m in _decoded(raw, col.leftover):  # the messages no template covered, one by one
        if getattr(getattr(m, "header", None), "stamp", None) is not None:
            stamp[i] = stamp_ns_of(m.header.stamp)
        for name, path in spec.items():
            try:
                out[name][i] = float(get_path(m, path))
            except (AttributeError, TypeError, ValueError, IndexError):
                out[name][i] = np.nan
    return stamp, out


def _named_series(raw: ColumnTopic, arrays: tuple[str, ...]) -> tuple[np.ndarray, dict[str, np.ndarray], list[str]]:
    """JointState-like topics: per-name columns ``"<array>.<name>"`` (names may differ per message)."""
    col = raw.columnar
    stamp = _stamps(raw)
    n = len(raw)
    out: dict[str, np.ndarray] = {}
    names: list[str] = []

    def put(key: str, idx, values) -> None:
        if key not in out:
            out[key] = np.full(n, np.nan)
        out[key][idx] = values

    for seg in col.segments:
        seg_names = seg.strings.get("name", [])
        for nm in seg_names:
            if nm not in names:
                names.append(nm)
        for arr in arrays:
            vals = seg.columns.get(arr)
            if vals is None:
                continue
            for j, nm in enumerate(seg_names[: vals.shape[1]]):
                put(f"{arr}.{nm}", seg.indices, vals[:, j])
    for i, m in _decoded(raw, col.leftover):
        stamp[i] = stamp_ns_of(m.header.stamp)
        names.extend(nm for nm in dict.fromkeys(m.name) if nm not in names)
        for arr in arrays:
            decoded = list(getattr(m, arr))
            for j, nm in enumerate(list(m.name)[: len(decoded)]):
                put(f"{arr}.{nm}", i, float(decoded[j]))
    return stamp, out, names


def _decoded(raw: Any, indices: np.ndarray | None = None):
    """``(index, message)`` of the messages ``indices`` (default all) of ``raw``, decoded one by one
    by the reference decoder."""
    if indices is not None and indices.size == 0:
        return
    dec = decoder_for(raw)
    for i in range(len(raw)) if indices is None else indices.tolist():
        try:
            m = dec(raw.message_bytes(i))
        except Exception as exc:  # assorted types; load_run's reraise_corrupt names the file
            raise ValueError(f"{raw.topic}: message {i} cannot be decoded ({exc})") from None
        yield i, m


def _parse_diagnostics(raw: RawTopic) -> list[tuple[int, dict[str, dict[str, str]]]]:
    """The sampled diagnostics: (stamp ns, or the log time when the stamp is 0; {status: {key: value}})."""
    return [(stamp_ns_of(m.header.stamp) or int(raw.log_time_ns[i]), {s.name: {kv.key: kv.value for kv in s.values} for s in m.status})
            for i, m in _decoded(raw)]


def _parse_ledger(raw: RawTopic) -> list[tuple[int, dict[str, float]]]:
    """The sampled /powertrain/ledger messages: (stamp ns, {entry: J})."""
    return [(stamp_ns_of(m.header.stamp), {str(k): float(v) for k, v in zip(m.name, m.position)}) for _, m in _decoded(raw)]


def _log_to_stamp(log_ns: np.ndarray, ref_log: np.ndarray | None, ref_stamp: np.ndarray | None,
                  offset_ns: int) -> np.ndarray:
    """Log times of an unstamped topic on the stamp clock (docs/analysis.md, "Time axis"): the stamp of
    the latest reference message logged at or before; before the first, log time − ``offset_ns``."""
    if ref_log is None or ref_stamp is None or ref_log.size == 0:
        return log_ns - offset_ns
    o = np.argsort(ref_log, kind="stable")
    rl, rs = ref_log[o], ref_stamp[o]
    k = np.searchsorted(rl, log_ns, side="right") - 1
    out = log_ns - offset_ns
    ok = k >= 0
    out[ok] = rs[k[ok]]
    return out


def _check_type(bag: BagContents, topic: str) -> Any:
    """The bag's topic (None when it is missing or empty); AnalysisError when it has another type."""
    raw = bag.topics.get(topic)
    if raw is None or len(raw) == 0:
        return None
    want = T.TOPIC_TYPES.get(topic) or T.LEGACY_TOPIC_TYPES[topic]
    if raw.type_name != want:
        raise AnalysisError(f"{bag.path}: topic {topic} has type {raw.type_name}, expected {want}")
    return raw


@reraise_corrupt
def load_run(path: Path | str, extra_topics: tuple[str, ...] = (), allow_truncated: bool = False) -> RunData:
    """Read a bag and return its simulator topics as :class:`RunData` (raises AnalysisError).

    ``extra_topics``: also ``/powertrain/torque_cmd`` (the report plots it, the summary does not need it).
    ``allow_truncated``: read a file without a summary up to its last complete chunk instead of refusing it.
    """
    specs = {
        T.BATTERY: {"voltage_v": "voltage", "current_a": "current", "soc": "percentage", "charge_ah": "charge",
                    "capacity_ah": "capacity"},
        T.ODOMETRY: {"distance_m": "pose.pose.position.x", "speed_mps": "twist.twist.linear.x"},
        T.FUEL: {"fuel_g": "vector.x", "fuel_rate_g_s": "vector.y", "fuel_l": "vector.z"},
        T.TARGET_SPEED: {"speed_mps": "twist.linear.x"},
    }
    named = {T.JOINT_STATES: ("position", "velocity", "effort"), T.TORQUE_CMD: ("effort",)}
    columnar = {t: ("header.stamp", *spec.values()) for t, spec in specs.items()}
    columnar.update({t: ("header.stamp", "name", *arrays) for t, arrays in named.items()})
    columnar[T.REGIME] = ("data",)
    from .bagfile import read_bag  # the bag reader (mcap, zstandard) imported when a bag is read

    bag = read_bag(path, topics=ANALYSIS_TOPICS + tuple(extra_topics),
                   sample_period_s={t: DIAGNOSTICS_SAMPLE_PERIOD_S for t in (T.DIAGNOSTICS, T.LEGACY_DIAGNOSTICS, T.LEDGER)},
                   columnar=columnar,
                   allow_truncated=allow_truncated)
    stamps: dict[str, np.ndarray] = {}
    data: dict[str, dict[str, np.ndarray]] = {}
    logs: dict[str, np.ndarray] = {}
    joint_names: list[str] = []
    for topic, spec in specs.items():
        raw = _check_type(bag, topic)
        if raw is not None:
            stamps[topic], data[topic] = _scalar_series(raw, spec)
            logs[topic] = raw.log_time_ns
    for topic, arrays in named.items():
        raw = _check_type(bag, topic)
        if raw is not None:
            stamps[topic], data[topic], names = _named_series(raw, arrays)
            logs[topic] = raw.log_time_ns
            if topic == T.JOINT_STATES:
                joint_names = names
    diag_topic = T.DIAGNOSTICS if T.DIAGNOSTICS in bag.topics else T.LEGACY_DIAGNOSTICS  # older bags
    diag_raw = _check_type(bag, diag_topic)
    diags = _parse_diagnostics(diag_raw) if diag_raw is not None else []
    ledger_raw = _check_type(bag, T.LEDGER)
    ledger = _parse_ledger(ledger_raw) if ledger_raw is not None else []

    state_topics = [t for t in (T.JOINT_STATES, T.ODOMETRY, T.BATTERY, T.FUEL) if t in stamps]
    if not state_topics and not diags:
        present = ", ".join(sorted(bag.all_topics)) or "none"
        raise AnalysisError(f"{bag.path}: no simulator state topics in this bag (topics: {present})")
    ref = state_topics[0] if state_topics else None
    t0 = int(min(stamps[t].min() for t in state_topics)) if state_topics else int(min(d[0] for d in diags))
    log_offset = int(np.median(logs[ref] - stamps[ref])) if ref is not None else 0

    def series(topic: str) -> Series | None:
        if topic not in stamps:
            return None
        st = stamps[topic]
        o = np.argsort(st, kind="stable")
        if np.any(o != np.arange(o.size)):
            st = st[o]
            data[topic] = {k: v[o] for k, v in data[topic].items()}
            logs[topic] = logs[topic][o]
        return Series(topic, (st - t0) / 1e9, st, logs[topic], data[topic])

    regime_t = regime_names = None
    reg_raw = _check_type(bag, T.REGIME)
    if reg_raw is not None:
        regimes = np.empty(len(reg_raw), dtype=object)
        for seg in reg_raw.columnar.segments:
            regimes[seg.indices] = seg.strings.get("data", "")
        for i, m in _decoded(reg_raw, reg_raw.columnar.leftover):
            regimes[i] = m.data
        ref_log, ref_stamp = (logs[ref], stamps[ref]) if ref is not None else (None, None)
        regime_t = (_log_to_stamp(reg_raw.log_time_ns, ref_log, ref_stamp, log_offset) - t0) / 1e9
        regime_names = [str(x) for x in regimes.tolist()]

    built = {topic: series(topic) for topic in (*specs, *named)}
    return RunData(
        path=Path(path),
        joints=built[T.JOINT_STATES], joint_names=tuple(joint_names),
        battery=built[T.BATTERY], odometry=built[T.ODOMETRY], fuel=built[T.FUEL],
        target=built[T.TARGET_SPEED], torque_cmd=built[T.TORQUE_CMD],
        regime_t_s=regime_t, regime_names=regime_names,
        diagnostics=[((st - t0) / 1e9, s) for st, s in diags],
        message_counts=dict(bag.message_counts),
        metadata=bag.metadata, truncated=bool(bag.truncated_files),
        ledger=[((st - t0) / 1e9, values) for st, values in ledger],
        stamp_periods={t: np.diff(s.stamp_ns) / 1e9 for t, s in built.items() if s is not None and len(s) > 1},
    )
