"""The powertrain node's loop logic without ROS: fixed steps, command gate, timeouts, reset."""

from __future__ import annotations

import pytest

from hybrid_sim.model import Command, Powertrain, load_params
from hybrid_sim.sim.loop import LoopConfig, LoopConfigError, PowertrainLoop, safe_command

PARAMS = load_params("prius_gen2")
P = 10_000_000  # control period, ns


def make(mode: str = "lockstep", **kw) -> PowertrainLoop:
    config = LoopConfig(mode=mode, **kw)
    return PowertrainLoop(Powertrain(PARAMS, dt_s=config.dt_s), config)


@pytest.mark.parametrize("kw, words", [
    ({"mode": "fast"}, "mode = 'fast'"),
    ({"rate_hz": 0}, "rate_hz = 0 must be a positive integer"),
    ({"rate_hz": 1000, "publish_rate_hz": 300}, "publish_rate_hz = 300 must divide rate_hz = 1000"),
    ({"rate_hz": 3000, "publish_rate_hz": 100}, "rate_hz = 3000 must divide 1e9"),
    ({"cmd_timeout_s": -1.0}, "cmd_timeout_s = -1.0"),
    ({"initial_soc": 1.5}, "initial_soc = 1.5"),
])
def test_config_errors_name_the_parameter(kw, words) -> None:
    with pytest.raises(LoopConfigError, match=words):
        LoopConfig(**kw)


def test_period_integrates_steps_per_period_with_the_nominal_dt() -> None:
    loop = make(rate_hz=1000, publish_rate_hz=50)
    assert loop.config.steps_per_period == 20 and loop.config.period_ns == 20_000_000
    assert loop.offer_command(["mg2"], [100.0], 0).answers
    state, _ = loop.advance_period()
    ref = Powertrain(PARAMS, dt_s=1e-3)
    ref.reset(speed_mps=0.0, soc=0.6)
    for _ in range(20):
        expected = ref.step(Command(0.0, 0.0, 100.0))
    assert state.omega_mg2 == expected.omega_mg2
    assert loop.stamp_ns == 20_000_000 and loop.steps == 20


def test_lockstep_accepts_only_the_answering_stamp() -> None:
    loop = make()
    loop.advance_period()
    out = loop.offer_command(["mg2"], [50.0], 0)  # answers t = 0, but the state is at 10 ms
    assert not out.accepted and "stale stamp" in out.problem and loop.stale_commands == 1
    out = loop.offer_command(["mg2"], [50.0], P)
    assert out.accepted and out.answers and loop.command.mg2_nm == 50.0


def test_rejected_command_keeps_the_last_good_one() -> None:
    loop = make()
    loop.offer_command(["mg2", "brake"], [80.0, 0.0], 0)
    out = loop.offer_command(["mg2"], [float("nan")], 0)
    assert not out.accepted and "not finite" in out.problem and "last good command kept" in out.problem
    assert loop.command == Command(0.0, 0.0, 80.0, 0.0, False) and loop.rejected_commands == 1


def test_safe_state_after_cmd_timeout_of_sim_time() -> None:
    loop = make(cmd_timeout_s=0.05)
    loop.offer_command(["mg2"], [150.0], 0)
    entered_at = None
    for k in range(10):
        state, entered = loop.advance_period()
        if entered:
            entered_at = k
    assert entered_at == 6  # the period starting at 0.06 s: strictly more than 0.05 s since the command
    assert loop.safe_state and loop.cmd_timeouts == 1
    assert state.mg2_nm == 0.0 and state.mg1_nm == 0.0 and not state.engine_fuelled
    assert loop.offer_command(["mg2"], [10.0], loop.stamp_ns).accepted
    assert not loop.safe_state


def test_safe_command_brakes_only_when_stopped() -> None:
    assert safe_command(PARAMS, 0.0).brake_nm == PARAMS.vehicle.max_brake_torque_nm
    assert safe_command(PARAMS, 10.0) == Command(0.0, 0.0, 0.0, 0.0, False)


def test_cmd_timeout_zero_disables() -> None:
    loop = make(cmd_timeout_s=0.0)
    for _ in range(100):
        loop.advance_period()
    assert not loop.safe_state and loop.cmd_timeouts == 0


def test_realtime_zero_stamp_taken_as_now_and_old_stamp_stale() -> None:
    loop = make(mode="realtime", cmd_timeout_s=0.1)
    for _ in range(30):
        loop.advance_period()
    out = loop.offer_command(["mg2"], [5.0], 0)
    assert out.accepted and "zero stamp" in out.warn_once
    assert loop.offer_command(["mg2"], [6.0], 0).warn_once == ""  # warned once
    out = loop.offer_command(["mg2"], [7.0], loop.stamp_ns - 200_000_000)
    assert not out.accepted and "older than cmd_timeout_s" in out.problem
    assert loop.command.mg2_nm == 6.0


def test_reset_restores_initial_conditions_and_time_runs_forward() -> None:
    loop = make(initial_speed_mps=5.0)
    loop.offer_command(["brake"], [500.0], 0)
    for _ in range(3):
        loop.advance_period()
    before = loop.stamp_ns
    state = loop.reset()
    assert loop.stamp_ns == before + P and loop.resets == 1
    assert state.speed_mps == pytest.approx(5.0) and loop.command == Command(0.0, 0.0, 0.0, 0.0, False)
