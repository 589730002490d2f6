"""Headless runs: the model and the controller in one process, without ROS, as the lockstep graph
runs them (docs/control.md, "Headless runs").
"""

from __future__ import annotations

import math
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np

from hybrid_sim.interface import topics
from hybrid_sim.interface.encoder import Encoder, Stamps
from hybrid_sim.interface.messages import battery_message, command_efforts, joint_state_message
from hybrid_sim.control import kernel as ck
from hybrid_sim.control.controller import Controller, ControllerSettings
from hybrid_sim.control.observation import observation_from_messages
from hybrid_sim.control.regimes import REGIME_CODE, REGIMES
from hybrid_sim.cycles import Cycle, load_cycle
from hybrid_sim.sim.loop import LoopConfig, PowertrainLoop

DEFAULT_DT_S = 0.001
"""The physics step of headless runs, s: the powertrain node's 1 kHz (coarser steps: tests/sim/test_dt.py)."""

MIN_DT_S = 1e-5
"""The finest step accepted, s (bounds the cost of a run: 100 000 steps per simulated second)."""

# the topics of a control period, in the order of the lockstep graph's first period
PERIOD_TOPICS: tuple[str, ...] = (topics.CLOCK, topics.BATTERY, topics.ODOMETRY, topics.FUEL, topics.LEDGER,
                                  topics.DIAGNOSTICS,
                                  topics.JOINT_STATES, topics.REGIME, topics.TARGET_SPEED, topics.DEMAND,
                                  topics.TORQUE_CMD)
# the topics a run gives its sink: the run's record once, before the first period, then the periods'
RECORDED_TOPICS: tuple[str, ...] = (*topics.RECORD_TOPICS, *PERIOD_TOPICS)
# a message sink: (topic, stamp_ns, serialized CDR) -> None
Sink = Callable[[str, int, bytes], None]


def bag_record(params: Any, settings: ControllerSettings | None = None) -> dict[str, str]:
    """``custom_data`` saying what a run of ``params`` with ``settings`` simulates
    (:func:`hybrid_sim.bag.record.run_record` of the texts of its record topics), for ``hybrid-sim analyze``."""
    from hybrid_sim.bag.record import run_record
    from hybrid_sim.interface.messages import controller_record, vehicle_record

    texts = {topics.VEHICLE: vehicle_record(params), topics.CONTROLLER_CONFIG: controller_record(settings or ControllerSettings())}
    return run_record(texts, vehicle_name=str(params.name))


HEADLESS_COMPRESSION = "zstd_fast"
"""A headless bag's MCAP chunk compression (:data:`~hybrid_sim.bag.mcap_file.COMPRESSIONS`): batch
output, so rosbag2's ``zstd_fast`` preset, not the recorder's ``zstd`` (docs/bags.md)."""


class BagSink:
    """A run's (topic, stamp_ns, CDR bytes) messages into a new bag folder ``path``: log and
    publish time = the stamp. ``run_headless(..., sink=BagSink(path))``, then ``close()``.
    With ``params`` (and ``settings``) ``metadata.yaml`` records what is simulated from the start
    (:func:`bag_record`); at :meth:`close` the record is that of the record topics' messages the run
    gave (``run_headless`` gives them first: its resolved parameter set, e.g. at the acceleration
    test mass). ``compression``: a :data:`~hybrid_sim.bag.mcap_file.COMPRESSIONS` name. Its chunks end
    on log time alone and hold the writer's cap, :data:`~hybrid_sim.bag.writer.MAX_CHUNK_DURATION_S`
    (the recorder's hold 0.5 s): batch output has no live run to lose, and half the chunk records
    (each with its message indexes, CRC and writes) cost less.

    The messages of one stamp (a control period's) are held and given to the writer in one
    :meth:`~hybrid_sim.bag.writer.BagWriter.write_batch` call when the next stamp's first message
    arrives, or by :meth:`close`: the bytes of one ``write_serialized`` call per message."""

    def __init__(self, path: str | Path, params: Any = None, settings: ControllerSettings | None = None,
                 compression: str = HEADLESS_COMPRESSION) -> None:
        from hybrid_sim.bag.writer import MAX_CHUNK_DURATION_S, BagWriter

        self.w = BagWriter(path, custom_data=bag_record(params, settings) if params is not None else None,
                           compression=compression, chunk_duration_s=MAX_CHUNK_DURATION_S,
                           wall_clock_chunks=False)  # chunks on log time alone: the same run, the same bytes
        for topic in RECORDED_TOPICS:
            self.w.add_topic(topic)
        self._period: list[tuple[str, bytes, int, int]] = []
        self._period_stamp_ns: int | None = None
        self._record: dict[str, bytes] = {}  # the last message of each record topic

    def write(self, topic: str, stamp_ns: int, data: bytes) -> None:
        if topic in topics.RECORD_TOPICS:
            self._record[topic] = data
        if stamp_ns != self._period_stamp_ns:
            self.flush()
            self._period_stamp_ns = stamp_ns
        self._period.append((topic, data, stamp_ns, stamp_ns))

    __call__ = write

    def write_messages(self, messages: Any) -> None:
        """Many messages at once (a :class:`~hybrid_sim.bag.writer.MessageArrays`, after the held
        ones): :meth:`~hybrid_sim.bag.writer.BagWriter.write_messages`, the bytes of :meth:`write`
        per message. :func:`run_headless` given this sink (not its ``write``) writes the compiled
        loop's recorded periods so."""
        self.flush()
        self._period_stamp_ns = None
        self.w.write_messages(messages)

    def flush(self) -> None:
        """Give the held messages to the writer."""
        period, self._period = self._period, []
        if period:
            self.w.write_batch(period)

    def close(self) -> None:
        from hybrid_sim.bag.record import record_updates

        try:
            self.flush()
            custom = self.w.metadata.custom_data
            custom.update(record_updates(self._record, custom))  # the run's own record, where it differs
        finally:
            self.w.close()


@dataclass
class RunResult:
    """A finished run: the summary (a flat dict of numbers), time series at the control rate and the
    command sequence (for comparisons with a ROS run): ``command_stamps_ns`` (int64, the stamp of
    the state each command answers) and ``command_efforts`` (float, one row per command in the
    order of ``topics.COMMAND_NAMES``), or as a list, :attr:`commands`; ``regime_codes`` (int64,
    each period's regime as its index in ``control.regimes.REGIMES``), or as names, :attr:`regimes`."""

    vehicle: str
    cycle: str
    summary: dict[str, Any]
    series: dict[str, np.ndarray] = field(repr=False)
    command_stamps_ns: np.ndarray = field(repr=False)
    command_efforts: np.ndarray = field(repr=False)
    regime_codes: np.ndarray = field(repr=False)
    wall_s: float = 0.0

    @cached_property
    def regimes(self) -> list[str]:
        """Each control period's regime name."""
        names = [r.value for r in REGIMES]
        return [names[code] for code in self.regime_codes.tolist()]

    @cached_property
    def commands(self) -> list[tuple[int, tuple[float, ...]]]:
        """(stamp ns, efforts) of every command, built when first asked for."""
        return _without_gc(lambda: list(zip(self.command_stamps_ns.tolist(), map(tuple, self.command_efforts.tolist()))))


def _resolve(vehicle, cycle):
    """The parameter set and the cycle; a full-demand (acceleration) scenario runs at the vehicle's
    acceleration test mass (curb + driver), every other cycle at its fuel-economy test mass."""
    from hybrid_sim.model import acceleration_test_params, load_params

    p = load_params(vehicle) if isinstance(vehicle, (str, Path)) else vehicle
    c = load_cycle(cycle) if isinstance(cycle, (str, Path)) else cycle
    if c.full_demand:
        p = acceleration_test_params(p)
    return p, c


def run_headless(
    vehicle: Any = "prius_gen2",
    cycle: Cycle | str | Path = "udds",
    *,
    settings: ControllerSettings | None = None,
    soc0: float | None = None,
    dt_s: float = DEFAULT_DT_S,
    control_rate_hz: float = 100.0,
    sink: Sink | None = None,
    progress: Callable[[float, float], None] | None = None,
    trajectory: Any = None,
) -> RunResult:
    """Run ``cycle`` with ``vehicle`` (a name, a YAML path or a loaded parameter set).

    ``soc0``: initial SOC (default: the controller's SOC target). ``dt_s``: the physics step, s, a
    whole fraction of the control period. ``sink`` receives every message as the CDR bytes the nodes
    publish (in a compiled run from a second thread, then, once the loop is done, from the caller's; one
    call at a time, until this returns).
    ``progress(t_s, duration_s)``: about once per simulated 10 s. ``trajectory``: for the ``dp`` strategy.
    """
    from hybrid_sim.model import Powertrain

    p, c = _resolve(vehicle, cycle)
    base = settings or ControllerSettings()
    if base.control_rate_hz != control_rate_hz:
        from dataclasses import replace

        base = replace(base, control_rate_hz=control_rate_hz)
    n_sub = steps_per_period(dt_s, control_rate_hz)
    ctrl = Controller(p, c, base, trajectory=trajectory)
    config = LoopConfig(mode="lockstep", rate_hz=int(round(control_rate_hz)) * n_sub,
                        publish_rate_hz=int(round(control_rate_hz)),
                        initial_soc=base.energy.soc_target if soc0 is None else soc0)
    loop = PowertrainLoop(Powertrain(p, dt_s=config.dt_s, warm_up=False), config)
    s = loop.state
    r = ctrl.wheel_radius_m

    from hybrid_sim.sim import compiled

    wall0 = time.perf_counter()
    if sink is not None:  # the run's record, once, as the nodes publish it before the first period
        for topic, data in Encoder(p).record_payloads(base):
            sink(topic, loop.stamp_ns, data)
    given = 0  # the periods whose messages the sink was given before the Python loop runs
    if compiled.available():
        done = _run_compiled(p, c, ctrl, loop, n_sub, progress, sink)
        if not isinstance(done, int):
            return _result(p, c, *done, loop, dt_s, control_rate_hz, wall0)
        given = done
        ctrl = Controller(p, c, base, trajectory=trajectory)  # afresh: the compiled loop ran them
        loop = PowertrainLoop(Powertrain(p, dt_s=config.dt_s, warm_up=False), config)
        s = loop.state
    cols: dict[str, list[float]] = {k: [] for k in SERIES_KEYS}  # float lists, not rows: no containers for the GC
    col_appends = tuple(cols[k].append for k in SERIES_KEYS)
    regime_codes: list[int] = []
    stamps: list[int] = []
    effort_rows: list[list[float]] = []
    clamped: Counter[str] = Counter()
    ratios = np.zeros(compiled.N_RATIOS)
    P = loop.model.kernel_arrays()[0]
    next_progress = 0.0
    last_regime: int | None = None
    enc = Encoder(p) if sink is not None else None
    diagnostics_every = max(1, round(config.publish_rate_hz / topics.DIAGNOSTICS_RATE_HZ))
    while True:
        stamp_ns = loop.stamp_ns
        recording = len(stamps) >= given
        if sink is not None and enc is not None and recording:  # the powertrain node's publication
            diagnostics = loop.diagnostics() if loop.period_index % diagnostics_every == 0 else None
            for topic, data in enc.state_payloads(s, stamp_ns, diagnostics):
                sink(topic, stamp_ns, data)
        obs = observation_from_messages(joint_state_message(s, stamp_ns), battery_message(s, p, stamp_ns), r)
        cmd, out = ctrl.command(obs)
        efforts = command_efforts(cmd)
        stamps.append(stamp_ns)
        effort_rows.append(efforts)
        regime = REGIME_CODE[out.regime]
        regime_codes.append(regime)
        if sink is not None and enc is not None and recording:  # the controller node's answer
            if regime != last_regime:
                sink(topics.REGIME, stamp_ns, enc.regime(out))
            sink(topics.TARGET_SPEED, stamp_ns, enc.target_speed(out, stamp_ns))
            sink(topics.DEMAND, stamp_ns, enc.demand(out, stamp_ns))
            sink(topics.TORQUE_CMD, stamp_ns, enc.torque_cmd(cmd, stamp_ns))
        last_regime = regime
        for append, value in zip(col_appends, _series_row(s, out, ctrl)):
            append(value)
        if progress is not None and s.t_s >= next_progress:
            progress(s.t_s, c.duration_s)
            next_progress += 10.0
        if out.done:
            break
        # the node's command callback: the gate validates the command (a refused one leaves the held
        # command, as the node's lockstep timeout then integrates with it), then one control period
        if not loop.offer_command(topics.COMMAND_NAMES, efforts, stamp_ns).accepted:
            loop.lockstep_timeouts += 1
        s, _ = loop.advance_period()
        compiled.check_limits(P, s.omega_engine, s.omega_mg1, s.omega_mg2, s.mg1_nm, s.mg2_nm,
                              s.battery_voltage_v * s.battery_current_a, s.soc, ratios)
        if s.clamped:
            clamped.update(s.clamped)
    series = {k: np.asarray(v) for k, v in cols.items()}
    efforts_array = np.array(effort_rows, dtype=float).reshape(-1, len(topics.COMMAND_NAMES))
    return _result(p, c, series, np.array(regime_codes, dtype=np.int64), np.array(stamps, dtype=np.int64), efforts_array,
                   clamped, ratios, s, loop, dt_s, control_rate_hz, wall0)


def _result(p, c, series, regime_codes, stamps, efforts, clamped, ratios, s, loop, dt_s, control_rate_hz,
            wall0) -> RunResult:
    """The finished run: its summary from the series, the regimes (codes), the final state and the
    loop's counters; ``stamps`` (int64 ns) and ``efforts`` (one row each): the commands."""
    wall = time.perf_counter() - wall0
    from hybrid_sim.analysis.soc import correct_series
    from hybrid_sim.analysis.summary import summarize
    from hybrid_sim.sim.compiled import RATIO_NAMES

    summary = summarize(p, c, series, regime_codes, 1.0 / control_rate_hz)
    summary["ledger_j"] = {k: float(v) for k, v in s.ledger.items()}
    summary["clamped_steps"] = dict(clamped)
    summary["limit_ratio_max"] = dict(zip(RATIO_NAMES, ratios.tolist()))
    summary["loop"] = loop.diagnostics()
    summary["dt_s"] = dt_s
    drawn = summary["ledger_j"].get("battery_chemical_j")  # the stored-energy change, from the ledger
    summary.update(correct_series(p, series, summary["fuel_g"], None if drawn is None else -drawn).as_dict())
    summary["wall_s"] = wall
    return RunResult(p.name, c.name, summary, series, stamps, efforts, regime_codes, wall)

def _run_compiled(p, c, ctrl, loop, n_sub: int, progress, sink: Sink | None = None) -> tuple[
        dict[str, Any], np.ndarray, np.ndarray, np.ndarray, Counter[str], np.ndarray, Any] | int:
    """The periods of a run in the compiled closed loop (:mod:`hybrid_sim.sim.compiled`). Returns
    (series, regime codes, command stamps and efforts, clamped, limit ratios, final state), or, if
    the gate refused a command, the number of first periods whose messages ``sink`` was given (the
    Python loop then runs from the start and gives it the rest). With a ``sink`` the loop records
    every period and :class:`_BagThread` gives their messages to the sink, a block at a time."""
    from hybrid_sim.model.powertrain import CLAMP_NAMES
    from hybrid_sim.sim import compiled as cl

    pt = loop.model
    config = loop.config
    trace = cl.trace_arrays(c, ctrl.settings.driver.lookahead_s, config.period_ns)
    n = len(trace)
    series = np.zeros((cl.N_SERIES, n))  # a row per key: the run's series are its rows
    chunk = np.zeros((cl.CHUNK_PERIODS, cl.N_SERIES))  # the loop's rows of a call, then into series
    regime_codes = np.zeros(n, dtype=np.int64)
    efforts = np.zeros((n, 5))
    counters = np.zeros(cl.N_COUNTERS, dtype=np.int64)
    counters[cl.N_CLAMP_FIRST:] = -1
    ratios = np.zeros(cl.N_RATIOS)
    s = s0 = loop.state
    diagnostics0 = loop.diagnostics()
    snaps = np.zeros((n + 1 if sink is not None else 0, cl.N_SNAP))
    plant = np.zeros(cl.N_PS)
    plant[cl.PS_MASK] = (1 if s.engine_held else 0) | (2 if s.mg1_locked else 0) | (4 if s.wheel_held else 0)
    al = ctrl.alloc
    obs, q = np.zeros(ck.N_OBS), np.zeros(cl.N_Q)
    strategy = ctrl.step_code
    sk, sx, ek, ex, rk = ctrl.step_arrays
    P, S, eng_w, eng_t, ocv_s, ocv_v, Y, dirs, flags, wk, cbuf, out = pt.kernel_arrays()
    out[0:4] = 0.0  # the applied torques of the reset state
    bag = None if sink is None else _BagThread(
        lambda blocks: _recorded_messages(Encoder(p), pt, s0, snaps, series, regime_codes, efforts, diagnostics0,
                                          config, n_sub, blocks),
        lambda messages: _write_messages(sink, messages))
    try:
        k = 0
        while k >= 0:
            k_next = cl.run_periods(k, min(k + cl.CHUNK_PERIODS, n), n_sub, config.period_ns, config.dt_s, ctrl.wheel_radius_m,
                                    p.gear.i24, P, S, eng_w, eng_t, ocv_s, ocv_v, Y, dirs, flags, wk, cbuf, out, plant,
                                    ctrl.limits.LK, sk, sx, ek, ex, rk, al.AK, al.AX, ctrl.DK, ctrl.DX, ctrl.VK,
                                    ctrl.CK, ctrl.CX, obs, al.AO, ctrl.CO, q, strategy, trace, chunk, regime_codes,
                                    efforts, counters, ratios, snaps)
            if k_next <= -2 or k_next >= n:  # refused by the gate (or, impossibly, past the end of the trace)
                return 0 if bag is None else bag.finish()
            stop = min(k + cl.CHUNK_PERIODS, n)
            series[:, k:stop] = chunk[:stop - k].T
            chunk[:] = 0.0  # the rows after the end stay 0
            if bag is not None and k_next > 0:
                bag.recorded(k_next, final=False)
            if progress is not None:
                progress(float(series[0, (k_next if k_next > 0 else n) - 1]), c.duration_s)
            k = k_next
        advances = int(counters[cl.N_ACCEPTED])
        if bag is not None:
            bag.recorded(advances + 1, final=True)
            bag.finish()
    finally:
        if bag is not None:
            bag.stop()
    if advances:
        s = pt.adopt(advances * n_sub, int(plant[cl.PS_BITS]))
    loop.state = s
    loop.steps += advances * n_sub
    loop.period_index += advances
    loop.accepted_commands += advances
    loop.clamped_periods += int(counters[cl.N_CLAMPED_PERIODS])
    clamped: Counter[str] = Counter()  # in the order the Python loop counts them: first period, then CLAMP_NAMES
    first = {name: int(counters[cl.N_CLAMP_FIRST + bit.bit_length() - 1]) for name, bit in CLAMP_NAMES}
    for name, bit in sorted(CLAMP_NAMES, key=lambda name_bit: first[name_bit[0]]):  # a stable sort
        if first[name] >= 0:
            clamped[name] = int(counters[cl.N_CLAMP_BITS + bit.bit_length() - 1])
    cols = dict(zip(SERIES_KEYS, series))
    stamps = np.arange(n, dtype=np.int64) * config.period_ns
    return cols, regime_codes, stamps, efforts, clamped, ratios, s


def _without_gc(build: Callable[[], Any]) -> Any:
    """``build()`` with the cyclic garbage collector paused: many new tuples of numbers (no cycles)
    would trigger collections that each scan the whole heap."""
    import gc

    paused = gc.isenabled()
    gc.disable()
    try:
        return build()
    finally:
        if paused:
            gc.enable()


BAG_BLOCK_PERIODS = 2000
"""A compiled run's recorded periods are encoded and written this many at a time (20 s at 100 Hz):
the arrays of a block are ~2 MB, not the whole run's ~250 MB (UDDS)."""


class _BagThread:
    """The recorded blocks' messages (``encode(blocks)``, :func:`_recorded_messages`) encoded and
    written (``write(messages)``, :func:`_write_messages`) on a second thread while the compiled loop
    (without the GIL) computes the next periods; the queue holds the bounds of blocks the loop has
    recorded whole. Once the loop is done (:meth:`finish`), its thread writes the blocks the bag thread
    encodes from then on, in their order: the loop's core is free, and writing (zstd, the CRCs, the
    file) releases the GIL.

    :meth:`recorded` (from the loop) queues the blocks recorded so far (whole ones of
    :data:`BAG_BLOCK_PERIODS` until ``final``); :meth:`finish` writes and waits as above and returns
    the periods given, or raises the first error (e.g. ``DiskFullError``); :meth:`stop` ends the
    thread without raising."""

    HANDED_OVER = 2
    """Encoded blocks waiting for :meth:`finish` to write them, at most (each ~5 MB at 1 ms)."""

    def __init__(self, encode: Callable[[Any], Any], write: Callable[[Any], None]) -> None:
        import queue
        import threading

        self._blocks: queue.SimpleQueue[tuple[int, int] | None] = queue.SimpleQueue()
        self._write = write
        self._lock = threading.Lock()  # held by a write on the thread, and to hand the writes over
        self._handover: queue.Queue[Any] | None = None  # set by finish(): the thread's encoded blocks
        self._done = False
        self.given = 0  # the end of the blocks queued, periods
        self.error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, args=(encode,), name="hybrid_sim bag", daemon=True)
        self._thread.start()

    def _run(self, encode: Callable[[Any], Any]) -> None:
        try:
            for messages in encode(iter(self._blocks.get, None)):
                with self._lock:
                    handover = self._handover
                    if handover is None:
                        self._write(messages)
                if handover is not None:
                    handover.put(messages)
        except BaseException as exc:  # noqa: BLE001 - re-raised by finish() in the caller's thread
            self.error = exc
            while self._blocks.get() is not None:  # the loop's later blocks, unread
                pass
        finally:
            with self._lock:
                self._done = True
                handover = self._handover
            if handover is not None:
                handover.put(None)

    def recorded(self, periods: int, final: bool) -> None:
        if self.error is not None:
            raise self.error
        while self.given < periods and (final or self.given + BAG_BLOCK_PERIODS <= periods):
            stop = min(periods, self.given + BAG_BLOCK_PERIODS)
            self._blocks.put((self.given, stop))
            self.given = stop

    def finish(self) -> int:
        import queue

        with self._lock:
            if not self._done:
                self._handover = queue.Queue(maxsize=self.HANDED_OVER)
            handover = self._handover
        self._blocks.put(None)
        if handover is not None:
            try:
                for messages in iter(handover.get, None):  # encoded before any error of the thread's
                    self._write(messages)
            except BaseException as exc:
                self.error = self.error or exc
                while handover.get() is not None:  # the thread's later blocks, unwritten
                    pass
        self._thread.join()
        if self.error is not None:
            raise self.error
        return self.given

    def stop(self) -> None:
        if self._thread.is_alive():
            self._blocks.put(None)
            self._thread.join()


def _write_messages(sink: Sink, messages: Any) -> None:
    """A block's messages (:func:`_recorded_messages`) to a :class:`BagSink` in bulk, to any other
    sink one call per message."""
    if isinstance(sink, BagSink):
        sink.write_messages(messages)
    else:
        for topic, data, stamp_ns, _ in messages:
            sink(topic, stamp_ns, data)


def _recorded_messages(enc: Encoder, pt, s0, snaps: np.ndarray, series: np.ndarray, regime_codes: np.ndarray,
                       efforts: np.ndarray, diagnostics0: dict[str, Any], config: LoopConfig, n_sub: int, blocks):
    """The messages of the recorded periods of a compiled run, one
    :class:`~hybrid_sim.bag.writer.MessageArrays` per block ``(first, stop)`` of ``blocks``
    (consecutive from period 0), in the order of the Python loop: per period the state topics (of
    ``Powertrain.recorded_fields``; ``s0`` at period 0), then the controller's answer. Each topic is
    encoded for a block at once (the encoder's ``*_rows``), ``/diagnostics`` and the regime per message."""
    from hybrid_sim.bag.writer import MessageArrays
    from hybrid_sim.interface.messages import (battery_columns, diagnostic_columns, fuel_columns, joint_columns,
                                               ledger_arrays, ledger_columns)
    from hybrid_sim.model.powertrain import CLAMP_NAMES
    from hybrid_sim.sim import compiled as cl

    p = enc.params
    every = max(1, round(config.publish_rate_hz / topics.DIAGNOSTICS_RATE_HZ))
    steps0, accepted0, clamped0 = diagnostics0["steps"], diagnostics0["accepted_commands"], diagnostics0["clamped_periods"]
    ledger_names, ledger_entries = ledger_arrays(s0)[0], tuple(s0.ledger)
    regime_bytes: dict[int, bytes] = {}
    clamped_before = 0  # clamped periods before the block

    def state_columns(first: int, fields: dict[str, Any]) -> tuple[Any, ...]:
        """The JointState arrays (position, velocity, effort, each ``(m, 5)``), the battery values,
        the fuel vectors, the ledger's values and distance and speed of the block from period
        ``first``, computed on its recorded ``fields`` at once."""
        names, ledger = ledger_columns(fields)
        if tuple(names) != ledger_entries:
            raise ValueError(f"the ledger's entries changed: {tuple(names)} after {ledger_entries}")
        joint = joint_columns(fields)
        battery, fuel = battery_columns(fields, p), fuel_columns(fields, p)
        return joint, battery, fuel, ledger, fields["distance_m"], fields["speed_mps"]

    def diagnostics_of(first: int, fields: dict[str, Any], rows: np.ndarray, clamped: list[int]) -> list[bytes]:
        """The /diagnostics of the block's periods ``rows`` (from period ``first``), from its recorded
        ``fields``; ``clamped``: the clamped periods so far at each of them."""
        chosen: dict[str, Any] = {k: v[rows] for k, v in fields.items() if k != "ledger"}
        chosen["ledger"] = {k: v[rows] for k, v in fields["ledger"].items()}
        bits = snaps[first + rows, cl.SN_BITS].astype(np.int64).tolist()
        names = [tuple(name for name, bit in CLAMP_NAMES if b & bit) for b in bits]
        if first == 0 and len(rows) and rows[0] == 0:
            names[0] = tuple(s0.clamped)
        periods = (first + rows).tolist()
        loops = [dict(diagnostics0, steps=steps0 + k * n_sub, accepted_commands=accepted0 + k,
                      clamped_periods=clamped0 + clamped[k - first]) for k in periods]
        return enc.diagnostics_rows((first + rows) * config.period_ns, diagnostic_columns(chosen, names, loops))

    for first, stop in blocks:
        m = stop - first
        clamped = clamped_before + np.cumsum((snaps[first:stop, cl.SN_BITS].astype(np.int64) & 0x1F) != 0)
        clamped_before = int(clamped[-1])
        fields = pt.recorded_fields(snaps[first:stop], np.arange(first, stop, dtype=np.int64) * n_sub)
        if first == 0:  # period 0 is the reset State s0, not a snapshot (copies: some fields are views of snaps)
            fields = {k: ({name: np.array(v) for name, v in value.items()} if k == "ledger" else np.array(value))
                      for k, value in fields.items()}
            for k, value in fields.items():
                if k == "ledger":
                    for name, v in value.items():
                        v[0] = s0.ledger[name]
                else:
                    value[0] = getattr(s0, k)
        publishing = np.arange((-first) % every, m, every)  # the block's periods that publish /diagnostics
        diagnostics = diagnostics_of(first, fields, publishing, clamped.tolist())
        joint, battery, fuel, ledger, distance, speed = state_columns(first, fields)
        stamps = np.arange(first, stop, dtype=np.int64) * config.period_ns
        header_stamps = Stamps(stamps)  # their sec/nanosec, once for every topic
        periods = np.arange(m)
        codes = regime_codes[max(first - 1, 0):stop]  # from the period before the block's
        changes = np.flatnonzero(np.r_[True, codes[1:] != codes[:-1]] if first == 0 else codes[1:] != codes[:-1])
        for code in set(codes.tolist()) - regime_bytes.keys():
            regime_bytes[code] = enc.regime(SimpleNamespace(regime=REGIMES[code]))  # all it reads of an answer
        topic_blocks: dict[str, tuple[np.ndarray, Any]] = {  # topic -> (the block's periods that publish it, their messages)
            topics.CLOCK: (periods, enc.clock_rows(header_stamps)),
            topics.BATTERY: (periods, enc.battery_rows(header_stamps, battery)),
            topics.ODOMETRY: (periods, enc.odometry_rows(header_stamps, distance, speed)),
            topics.FUEL: (periods, enc.fuel_rows(header_stamps, fuel)),
            topics.LEDGER: (periods, enc.ledger_rows(ledger_names, header_stamps, ledger)),
            topics.DIAGNOSTICS: (publishing, diagnostics),
            topics.JOINT_STATES: (periods, enc.joint_states_rows(header_stamps, *joint)),
            topics.REGIME: (changes, [regime_bytes[code] for code in regime_codes[first + changes].tolist()]),
            topics.TARGET_SPEED: (periods, enc.target_speed_rows(header_stamps, series[2, first:stop])),
            topics.DEMAND: (periods, enc.demand_rows(header_stamps, efforts[first:stop, 3], series[14, first:stop])),
            topics.TORQUE_CMD: (periods, enc.torque_efforts_rows(header_stamps, efforts[first:stop])),  # lock 1.0 / 0.0
        }
        # a period's messages in the graph's order (the Python loop's): PERIOD_TOPICS
        yield MessageArrays.interleave(stamps, [(topic, *topic_blocks[topic]) for topic in PERIOD_TOPICS],
                                       next_log_time_ns=stop * config.period_ns)  # the next block's first stamp


def steps_per_period(dt_s: float, control_rate_hz: float = 100.0) -> int:
    """Physics steps of ``dt_s`` per control period; ValueError unless the period is a whole number
    (>= 1) of steps of at least MIN_DT_S and of a whole number of nanoseconds (the stamps)."""
    period_s = 1.0 / control_rate_hz
    if not (isinstance(dt_s, (int, float)) and math.isfinite(dt_s) and MIN_DT_S <= dt_s <= period_s * (1 + 1e-12)):
        raise ValueError(f"dt {dt_s!r} s must be between {MIN_DT_S:g} s and the control period {period_s:g} s")
    ratio = period_s / dt_s
    n_sub = int(round(ratio))
    dt_ns = dt_s * 1e9
    if abs(ratio - n_sub) > 1e-9 * n_sub or abs(dt_ns - round(dt_ns)) > 1e-6:
        raise ValueError(f"dt {dt_s!r} s must divide the control period {period_s:g} s into whole steps of whole ns")
    return n_sub


SERIES_KEYS: tuple[str, ...] = (
    "t_s", "speed_mps", "target_mps", "soc", "fuel_g", "distance_m", "omega_engine", "omega_mg1",
    "omega_mg2", "engine_nm", "mg1_nm", "mg2_nm", "brake_nm", "battery_power_w", "wheel_demand_nm",
    "saturated")


def _series_row(s, out, ctrl) -> tuple[float, ...]:
    """The values of SERIES_KEYS at one control instant."""
    return (s.t_s, s.speed_mps, out.target_speed_mps, s.soc, s.fuel_g, s.distance_m, s.omega_engine, s.omega_mg1,
            s.omega_mg2, s.engine_nm, s.mg1_nm, s.mg2_nm, s.brake_nm, s.battery_voltage_v * s.battery_current_a,
            out.wheel_torque_demand_nm, ctrl.DX[ck.DX_SAT_HIGH])


def soc_balanced(
    vehicle: Any,
    cycle: Any,
    *,
    settings: ControllerSettings | None = None,
    tol: float | None = None,
    max_runs: int = 4,
    **kw: Any,
) -> RunResult:
    """Re-run from the previous run's final SOC until |ΔSOC| <= ``tol`` (default
    ``hybrid_sim.analysis.soc.BALANCE_TOLERANCE``, 0.005); if that does not converge within
    ``max_runs``, the last run's fuel is SOC-corrected. The summary says which: ``soc_balance`` =
    "iterated" / "corrected"."""
    from hybrid_sim.analysis.soc import BALANCE_TOLERANCE
    from hybrid_sim.analysis.summary import economy

    if max_runs < 1:
        raise ValueError(f"max_runs = {max_runs} must be at least 1")
    tol = BALANCE_TOLERANCE if tol is None else tol
    p, c = _resolve(vehicle, cycle)
    st = settings or ControllerSettings()
    soc0 = st.energy.soc_target
    for n in range(1, max_runs + 1):
        res = run_headless(p, c, settings=st, soc0=soc0, **kw)
        dsoc = res.summary["soc_end"] - res.summary["soc_start"]
        res.summary["soc_runs"] = n
        if abs(dsoc) <= tol:
            res.summary["soc_balance"] = "iterated"
            res.summary["fuel_g_corrected"] = res.summary["fuel_g"]
            break
        soc0 = res.summary["soc_end"]
    else:
        res.summary["soc_balance"] = "corrected"
        res.summary["fuel_g_corrected"] = res.summary["fuel_g_soc_corrected"]
    s = res.summary
    s["fuel_l_per_100km"], s["mpg_us"] = economy(p, s["fuel_g_corrected"], s["distance_m"])
    return res
