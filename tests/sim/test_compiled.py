"""The compiled closed loop (hybrid_sim.sim.compiled) gives the run of the Python loop of
run_headless, bit for bit: commands, regimes, every series and every summary figure, on short
segments that pass through every forward regime, at 1 ms and 10 ms, with the rule, ecms and dp
strategies; it is what run_headless uses, and with a sink (a bag) it gives the sink the Python loop's
messages, byte for byte."""

from __future__ import annotations

from collections import defaultdict

import numpy as np
import pytest

from hybrid_sim.cycles import load_cycle
from hybrid_sim.sim import compiled, headless

pytestmark = pytest.mark.filterwarnings("ignore::hybrid_sim.model.params.ParameterWarning")

SEGMENTS = [("prius_gen4", "udds", 120.0, 0.01), ("prius_gen2", "udds", 40.0, 0.001), ("prius_gen2", "wot", 10.0, 0.01),
            ("prius_gen4", "cruise_120", 45.0, 0.01), ("prius_gen2", "reverse", 17.0, 0.01)]
ECMS_SEGMENTS = [("prius_gen4", "udds", 200.0, 0.01), ("prius_gen4", "cruise_120", 45.0, 0.01)]


# a trajectory for the dp replay: the engine on 25-50 s of every minute, at speeds and torques that vary
_T = np.arange(0.0, 201.0, 1.0)
_ON = ((_T % 60) > 25) & ((_T % 60) < 50)
TRAJECTORY = {"t_s": _T, "engine_on": _ON.astype(float), "engine_speed_rad_s": np.where(_ON, 150.0 + 0.3 * (_T % 60), 0.0),
              "engine_torque_nm": np.where(_ON, 40.0 + (_T % 7), 0.0), "soc": 0.6 + 0.01 * np.sin(_T / 30.0)}
DP_SEGMENTS = [("prius_gen4", "udds", 200.0, 0.01)]


def dp():
    from hybrid_sim.control.controller import ControllerSettings
    from hybrid_sim.control.energy import EnergyParams

    return ControllerSettings(energy=EnergyParams(strategy="dp"))


def ecms():
    from hybrid_sim.control.controller import ControllerSettings
    from hybrid_sim.control.energy import EnergyParams

    return ControllerSettings(energy=EnergyParams(strategy="ecms"))


def _python_run(monkeypatch, *args, **kw):
    with monkeypatch.context() as m:
        m.setattr(compiled, "available", lambda: False)
        return headless.run_headless(*args, **kw)


def test_the_compiled_loop_is_what_headless_runs_use():
    from hybrid_sim.control.controller import Controller
    from hybrid_sim.model import load_params

    from hybrid_sim.control import kernel as ck

    p, c = load_params("prius_gen4"), load_cycle("udds")
    assert compiled.available()  # with or without a bag: recorded, encoded after
    assert Controller(p, c).step_code == ck.STEP_RULE
    assert Controller(p, c, ecms()).step_code == ck.STEP_ECMS
    assert Controller(p, c, dp(), trajectory=TRAJECTORY).step_code == ck.STEP_DP


@pytest.mark.parametrize("vehicle, cycle, end_s, dt_s, strategy",
                         [(*s, "rule") for s in SEGMENTS] + [(*s, "ecms") for s in ECMS_SEGMENTS]
                         + [(*s, "dp") for s in DP_SEGMENTS])
def test_compiled_and_python_loops_give_the_same_run(monkeypatch, vehicle, cycle, end_s, dt_s, strategy):
    segment = load_cycle(cycle).window(0.0, end_s)
    settings = {"ecms": ecms, "dp": dp}[strategy]() if strategy != "rule" else None
    trajectory = TRAJECTORY if strategy == "dp" else None
    fast = headless.run_headless(vehicle, segment, dt_s=dt_s, settings=settings, trajectory=trajectory)
    slow = _python_run(monkeypatch, vehicle, segment, dt_s=dt_s, settings=settings, trajectory=trajectory)
    assert fast.commands == slow.commands
    assert fast.regimes == slow.regimes
    for key in headless.SERIES_KEYS:
        np.testing.assert_array_equal(fast.series[key], slow.series[key], err_msg=key)
    a, b = dict(fast.summary), dict(slow.summary)
    a.pop("wall_s"), b.pop("wall_s")
    assert repr(a) == repr(b)  # every figure, in the same order


def test_the_segments_pass_through_every_regime():
    regimes = set()
    for vehicle, cycle, end_s, dt_s in SEGMENTS:
        regimes |= set(headless.run_headless(vehicle, load_cycle(cycle).window(0.0, end_s), dt_s=dt_s).regimes)
    assert regimes == {"EV_LAUNCH", "ENGINE_START", "POWER_SPLIT", "MAX_POWER", "MG1_LOCKED", "REGEN_BRAKING", "REVERSE"}


BAG_SEGMENTS = [("prius_gen4", "udds", 60.0, 0.01), ("prius_gen2", "udds", 30.0, 0.001), ("prius_gen2", "wot", 10.0, 0.01),
                ("prius_gen2", "reverse", 17.0, 0.01)]


@pytest.mark.parametrize("vehicle, cycle, end_s, dt_s", BAG_SEGMENTS)
def test_compiled_and_python_loops_give_a_sink_the_same_messages(monkeypatch, vehicle, cycle, end_s, dt_s):
    segment = load_cycle(cycle).window(0.0, end_s)
    fast: list[tuple[str, int, bytes]] = []
    slow: list[tuple[str, int, bytes]] = []
    fast_run = headless.run_headless(vehicle, segment, dt_s=dt_s, sink=lambda *message: fast.append(message))
    slow_run = _python_run(monkeypatch, vehicle, segment, dt_s=dt_s, sink=lambda *message: slow.append(message))
    counts = defaultdict(int)
    for topic, _, _ in slow:
        counts[topic] += 1
    assert list(counts) == list(headless.RECORDED_TOPICS) and counts["/diagnostics"] > 1, counts
    assert len(fast) == len(slow)
    first_difference = next((i for i, (a, b) in enumerate(zip(fast, slow)) if a != b), None)
    assert first_difference is None, f"message {first_difference} differs: {slow[first_difference][:2]}"
    assert fast_run.commands == slow_run.commands
    a, b = dict(fast_run.summary), dict(slow_run.summary)
    a.pop("wall_s"), b.pop("wall_s")
    assert repr(a) == repr(b)
