"""Fault injection: a dead (SIGKILL) or stalled (SIGSTOP) controller, with the real controller node.

* realtime: the powertrain enters the safe state (motor torques 0, fuel cut) cmd_timeout_s of sim
  time after the last command it got, and leaves it when a controller is back;
* lockstep: the powertrain does not hang (one period per lockstep_timeout_s), reaches the safe state
  after cmd_timeout_s of sim time, and runs at full speed again when a controller comes back.
"""

from __future__ import annotations

import signal
import time
from pathlib import Path

import pytest

from reliability_helpers import NS, PERIOD_NS, GraphProbe, ros_argv, ros_env, write_cycle

pytestmark = pytest.mark.ros

CMD_TIMEOUT_S = 0.5


@pytest.fixture
def probe(rclpy_context):
    p = GraphProbe(rclpy_context)
    yield p
    p.close()


@pytest.fixture
def cycle(tmp_path: Path) -> Path:
    # 60 s: accelerate to 8 m/s and cruise (the controller must not finish during the test)
    return write_cycle(tmp_path / "cruise.csv", [(0.0, 0.0), (1.0, 0.0), (6.0, 8.0), (60.0, 8.0)])


def _safe(values: dict[str, str]) -> bool:
    return values.get("safe_state") == "true"


def _first_diag(probe: GraphProbe, after_wall: float, predicate):
    for stamp_ns, wall, values in probe.diags:
        if wall >= after_wall and predicate(values):
            return stamp_ns, wall, values
    return None


def _last_acceptance_stamp(probe: GraphProbe, before_ns: int) -> int:
    """Sim time (ns) at which the node accepted its last command before ``before_ns``: the stamp of
    the diagnostics where ``accepted_commands`` last increased (published every period)."""
    last, at = None, None
    for stamp_ns, _, values in probe.diags:
        if stamp_ns > before_ns:
            break
        n = int(values["accepted_commands"])
        if last is not None and n > last:
            at = stamp_ns
        last = n
    assert at is not None, "no accepted command seen in the diagnostics"
    return at


def _controller(start_process, cycle: Path, label: str):
    return start_process(ros_argv("controller", cycle=str(cycle), progress_period_s=0.0, exit_when_done=False),
                         name=label, env=ros_env())


def _check_safe_state(probe: GraphProbe, safe_stamp_ns: int) -> None:
    """At the safe state the applied motor torques are 0 and the engine is not fuelled."""
    later = [s for s in probe.states if s[0] > safe_stamp_ns + PERIOD_NS]
    assert later, "no joint_states after the safe state"
    _, _, _, effort = later[0]
    assert effort[2] == 0.0 and effort[3] == 0.0, f"MG1/MG2 effort {effort[2:4]} in the safe state"
    diag = next(v for s, _, v in probe.diags if s > safe_stamp_ns)
    assert diag.get("limits.engine_fuelled") == "false", diag


def _realtime_fault(probe: GraphProbe, start_process, cycle: Path, sig: int) -> dict[str, float]:
    pt = start_process(ros_argv("powertrain", mode="realtime", cmd_timeout_s=CMD_TIMEOUT_S), name="powertrain",
                       env=ros_env())
    ctl = _controller(start_process, cycle, "controller")
    # running: commands arrive and the car moves
    assert probe.spin_until(lambda: len(probe.commands) > 150 or pt.returncode is not None, 40.0), pt.output()[-2000:]
    assert probe.spin_until(lambda: probe.states and probe.states[-1][2][4] > 3.0, 20.0), "the car does not move"
    assert not _safe(probe.diags[-1][2])
    t_fault = time.monotonic()
    ctl.signal_group(sig)
    assert probe.spin_until(lambda: _first_diag(probe, t_fault, _safe) is not None, 10.0), "no safe state"
    safe_stamp, safe_wall, _ = _first_diag(probe, t_fault, _safe)
    accepted_at = _last_acceptance_stamp(probe, safe_stamp)
    latency_sim_s = (safe_stamp - accepted_at) / NS
    latency_wall_s = safe_wall - t_fault
    # the safe state comes cmd_timeout_s of sim time after the node took the last good command
    # (the timeout is strict, ">", so one more period, and the acceptance is known to one period)
    assert CMD_TIMEOUT_S <= latency_sim_s <= CMD_TIMEOUT_S + 0.031, latency_sim_s
    assert latency_wall_s <= CMD_TIMEOUT_S + 3.0, latency_wall_s  # a loaded machine slows the realtime loop
    probe.spin(0.3)
    _check_safe_state(probe, safe_stamp)
    assert pt.returncode is None
    # a controller comes back: the run resumes (commands accepted again, safe state left)
    t_back = time.monotonic()
    if sig == signal.SIGSTOP:
        ctl.signal_group(signal.SIGCONT)
    else:
        _controller(start_process, cycle, "controller2")
    resumed = probe.spin_until(lambda: _first_diag(probe, t_back, lambda v: not _safe(v)) is not None, 40.0)
    assert resumed, f"no resumption: {probe.diags[-1][2]}"
    resume_wall_s = _first_diag(probe, t_back, lambda v: not _safe(v))[1] - t_back
    probe.spin(1.0)
    assert not _safe(probe.diags[-1][2])
    assert pt.returncode is None, pt.output()[-2000:]
    # the car is driven again: MG2 torque applied
    assert any(abs(s[3][3]) > 1.0 for s in probe.states[-50:]), [s[3] for s in probe.states[-3:]]
    print(f"realtime {signal.Signals(sig).name}: safe state {latency_sim_s * 1e3:.0f} ms sim after the last "
          f"accepted command ({latency_wall_s * 1e3:.0f} ms wall after the signal); resumed {resume_wall_s:.2f} s wall after the "
          f"controller came back")
    return {"latency_sim_s": latency_sim_s, "latency_wall_s": latency_wall_s, "resume_wall_s": resume_wall_s}


def test_realtime_sigkill_controller(probe, start_process, cycle) -> None:
    _realtime_fault(probe, start_process, cycle, signal.SIGKILL)


def test_realtime_sigstop_controller(probe, start_process, cycle) -> None:
    _realtime_fault(probe, start_process, cycle, signal.SIGSTOP)


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGSTOP], ids=["SIGKILL", "SIGSTOP"])
def test_lockstep_dead_controller_does_not_hang(probe, start_process, cycle, sig) -> None:
    lockstep_timeout_s = 0.05
    pt = start_process(ros_argv("powertrain", mode="lockstep", cmd_timeout_s=CMD_TIMEOUT_S,
                                lockstep_timeout_s=lockstep_timeout_s, lockstep_start_subscribers=2),
                       name="powertrain", env=ros_env())
    ctl = _controller(start_process, cycle, "controller")
    assert probe.spin_until(lambda: probe.last_stamp_ns >= 3 * NS or pt.returncode is not None, 60.0), \
        f"lockstep run did not reach 3 s: {probe.last_stamp_ns}\n{pt.output()[-2000:]}"
    # fast while the controller answers: many periods per lockstep_timeout_s
    t_fault = time.monotonic()
    ctl.signal_group(sig)
    n_before = len(probe.states)
    stamp_before = probe.last_stamp_ns
    # no hang: the node goes on at one period per lockstep_timeout_s and reaches the safe state
    got_safe = probe.spin_until(lambda: _first_diag(probe, t_fault, _safe) is not None, 30.0)
    assert got_safe, f"no safe state; last stamp {probe.last_stamp_ns / NS} s\n{pt.output()[-2000:]}"
    safe_stamp, safe_wall, _ = _first_diag(probe, t_fault, _safe)
    periods = (safe_stamp - stamp_before) // PERIOD_NS
    assert periods >= int(CMD_TIMEOUT_S / 0.01) - 2, periods  # sim time advanced by about cmd_timeout_s
    # the pace without a controller, from the periods integrated on a lockstep timeout (the graph runs
    # several times real time: commands already in flight at the fault still answer a few periods)
    counts = [(st, w, int(v["lockstep_timeouts"])) for st, w, v in probe.diags if "lockstep_timeouts" in v]
    before = max((n for _, w, n in counts if w < t_fault), default=0)
    first = next(x for x in counts if x[1] >= t_fault and x[2] > before and x[0] <= safe_stamp)
    timed_out = safe_stamp // PERIOD_NS - first[0] // PERIOD_NS
    assert timed_out >= int(CMD_TIMEOUT_S / 0.01) // 2, (timed_out, first)
    per_period_s = (safe_wall - first[1]) / timed_out
    assert per_period_s <= 4 * lockstep_timeout_s, f"{per_period_s} s per period without a controller"
    assert per_period_s >= 0.8 * lockstep_timeout_s, f"{per_period_s} s per period: not waiting for commands?"
    assert "lockstep: no command answered" in pt.output()
    probe.spin(0.2)
    _check_safe_state(probe, safe_stamp)
    # the controller comes back: lockstep resumes at full speed (many periods per timeout)
    t_back = time.monotonic()
    if sig == signal.SIGSTOP:
        ctl.signal_group(signal.SIGCONT)
    else:
        _controller(start_process, cycle, "controller2")
    resumed = probe.spin_until(lambda: _first_diag(probe, t_back, lambda v: not _safe(v)) is not None, 40.0)
    assert resumed, f"no resumption: {probe.diags[-1][2]}\n{pt.output()[-2000:]}"
    back_stamp, back_wall, _ = _first_diag(probe, t_back, lambda v: not _safe(v))
    probe.spin(1.0)  # settle (a stalled controller first answers its backlog of old states: stale)
    s0, w0 = probe.last_stamp_ns, time.monotonic()
    timeouts_0 = int(probe.diags[-1][2]["lockstep_timeouts"])
    probe.spin(2.0)
    rate = (probe.last_stamp_ns - s0) / PERIOD_NS / (time.monotonic() - w0)
    timeouts = int(probe.diags[-1][2]["lockstep_timeouts"])
    # periods answered again: while the controller was away every period was a lockstep timeout, now
    # (almost) none is (a loaded 2-core machine can delay an answer beyond 50 ms now and then)
    periods_after = (probe.last_stamp_ns - s0) // PERIOD_NS
    assert timeouts - timeouts_0 <= 0.2 * periods_after, \
        f"{timeouts - timeouts_0} lockstep timeouts in {periods_after} periods after the controller came back"
    assert rate > 1.0 / lockstep_timeout_s, f"{rate:.0f} periods/s after the controller came back"
    assert pt.returncode is None
    print(f"lockstep {signal.Signals(sig).name}: {periods} periods in {safe_wall - t_fault:.2f} s wall to the safe state "
          f"({per_period_s * 1e3:.0f} ms/period, lockstep_timeout_s {lockstep_timeout_s}); resumed "
          f"{back_wall - t_back:.2f} s after the controller came back, then {rate:.0f} periods/s; "
          f"{timeouts - timeouts_0} lockstep timeouts in the {periods_after} periods after; {timeouts} timeouts in all")
