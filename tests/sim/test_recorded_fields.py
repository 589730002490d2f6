"""The bulk path of headless bags: ``Powertrain.recorded_fields`` (the States of many recorded
periods on arrays) and the message columns (``joint_columns``, ``battery_columns``, ``fuel_columns``,
``ledger_columns``) are, period by period and to the bit, the per-period ``recorded_state`` and the
message functions of a State (``joint_arrays``, ``battery_values``, ``fuel_vector``, ``ledger_arrays``):
on the recorded periods of short compiled runs."""

from __future__ import annotations

import struct

import numpy as np
import pytest

from hybrid_sim.cycles import load_cycle
from hybrid_sim.interface import messages
from hybrid_sim.model import load_params
from hybrid_sim.model.components import interp
from hybrid_sim.model.powertrain import Powertrain
from hybrid_sim.sim import headless

pytestmark = pytest.mark.filterwarnings("ignore::hybrid_sim.model.params.ParameterWarning")


def _bits(value) -> bytes:
    """The IEEE double of a number (so that 0.0 and -0.0 differ)."""
    return struct.pack("<d", float(value))


def _recorded(monkeypatch, tmp_path, vehicle: str, end_s: float, dt_s: float):
    """(plant, snapshots, plant steps per period) of a compiled run with a bag, as ``_recorded_messages`` got them."""
    got = {}
    recorded_messages = headless._recorded_messages

    def keep(enc, pt, s0, snaps, *rest):
        *args, blocks = rest
        stops = []

        def seen():
            for first, stop in blocks:
                stops.append(stop)
                yield first, stop

        yield from recorded_messages(enc, pt, s0, snaps, *args, seen())
        got.update(pt=pt, snaps=snaps[:stops[-1]].copy(), n_sub=args[-1])

    monkeypatch.setattr(headless, "_recorded_messages", keep)
    headless.run_headless(vehicle, load_cycle("udds").window(0.0, end_s), dt_s=dt_s,
                          sink=headless.BagSink(tmp_path / "bag"))
    return got["pt"], got["snaps"], got["n_sub"]


@pytest.mark.parametrize("vehicle, end_s, dt_s", [("prius_gen4", 60.0, 0.001), ("prius_gen2", 200.0, 0.01)])
def test_the_states_and_message_values_of_a_block_are_those_of_each_period(monkeypatch, tmp_path, vehicle, end_s,
                                                                          dt_s) -> None:
    pt, snaps, n_sub = _recorded(monkeypatch, tmp_path, vehicle, end_s, dt_s)
    p = pt.params
    periods = range(1, len(snaps))  # period 0 of a bag is the State of the reset, not a snapshot
    fields = pt.recorded_fields(snaps[1:], np.arange(1, len(snaps)) * n_sub)
    names, ledger = messages.ledger_columns(fields)
    columns = (np.stack(messages.joint_columns(fields), axis=1), messages.battery_columns(fields, p),
               messages.fuel_columns(fields, p), ledger)
    seen = {"fuelled": 0, "dragging": 0, "held": 0, "charging": 0, "discharging": 0, "braking": 0}
    for row, k in enumerate(periods):
        s = pt.recorded_state(snaps[k], k * n_sub)
        for name, value in vars(s).items():
            if name == "clamped":
                continue
            if name == "ledger":
                assert tuple(fields["ledger"]) == tuple(value)
                for key, x in value.items():
                    assert _bits(fields["ledger"][key][row]) == _bits(x), (k, key)
            elif isinstance(value, bool):
                assert bool(fields[name][row]) is value, (k, name)
            else:
                assert _bits(fields[name][row]) == _bits(value), (k, name, fields[name][row], value)
        names_k, ledger_k = messages.ledger_arrays(s)
        assert names == names_k
        per_period = (messages.joint_arrays(s), messages.battery_values(s, p), messages.fuel_vector(s, p), ledger_k)
        for bulk, one in zip(columns, per_period):
            assert [_bits(v) for v in np.ravel(bulk[row])] == [_bits(v) for v in np.ravel(np.array(one, dtype=float))], k
        seen["fuelled"] += s.engine_fuelled
        seen["dragging"] += not s.engine_fuelled and not s.engine_held and s.engine_nm != 0.0
        seen["held"] += s.wheel_held
        seen["charging"] += s.battery_current_a < 0.0
        seen["discharging"] += s.battery_current_a > 0.0
        seen["braking"] += s.brake_nm > 0.0 and not s.wheel_held
    assert all(count > 0 for count in seen.values()), seen  # every branch of the State and its messages


def test_interp_on_an_array_is_interp_of_each_element() -> None:
    battery = load_params("prius_gen4").battery
    xs, ys = battery.ocv_soc, battery.ocv_v_table
    points = np.concatenate(([xs[0] - 0.1, xs[0], xs[-1], xs[-1] + 0.1], np.asarray(xs),
                             np.random.default_rng(12).uniform(xs[0] - 0.05, xs[-1] + 0.05, 2000)))
    assert [_bits(v) for v in interp(points, xs, ys)] == [_bits(interp(x, xs, ys)) for x in points.tolist()]
    power = np.random.default_rng(13).uniform(-60e3, 60e3, 2000)
    soc = np.random.default_rng(14).uniform(0.3, 0.8, 2000)
    assert ([_bits(v) for v in battery.current_a(soc, power)]
            == [_bits(battery.current_a(s, w)) for s, w in zip(soc.tolist(), power.tolist())])


def test_maps_on_arrays_are_the_maps_of_each_element() -> None:
    """The array path of the fuel and loss maps (each cell tried first at the previous point's) gives
    each point's scalar value, on a drive-like sequence and on points in random order."""
    p = load_params("prius_gen4")
    rng = np.random.default_rng(15)
    sweep = np.linspace(-900.0, 900.0, 1500)
    speeds = np.concatenate((sweep, rng.uniform(-1200.0, 1200.0, 1500)))
    torques = np.concatenate((80.0 * np.sin(sweep / 50.0), rng.uniform(-250.0, 250.0, 1500)))
    for machine in (p.mg1, p.mg2):
        assert ([_bits(v) for v in machine.loss_w(speeds, torques)]
                == [_bits(machine.loss_w(w, t)) for w, t in zip(speeds.tolist(), torques.tolist())])
    engine_speeds, engine_torques = np.abs(speeds) / 2.0, np.abs(torques) / 2.0
    assert ([_bits(v) for v in p.engine.fuel_rate_g_per_s(engine_speeds, engine_torques)]
            == [_bits(p.engine.fuel_rate_g_per_s(w, t)) for w, t in zip(engine_speeds.tolist(), engine_torques.tolist())])


def test_kinetic_energy_on_arrays_squares_as_python_floats_do() -> None:
    """Speeds squared on arrays are Python's ``x ** 2`` (libm ``pow``), not ``x * x``: among these
    speeds some differ in the last bit between the two, and the array answer is the float one."""
    pt = Powertrain(load_params("prius_gen4"))
    rng = np.random.default_rng(16)
    carrier, ring = rng.uniform(-600.0, 600.0, 20000), rng.uniform(-600.0, 600.0, 20000)
    assert np.count_nonzero(carrier * carrier != np.array([x**2 for x in carrier.tolist()])) > 0
    assert ([_bits(v) for v in pt.kinetic_energy_j(carrier, ring)]
            == [_bits(pt.kinetic_energy_j(a, b)) for a, b in zip(carrier.tolist(), ring.tolist())])
