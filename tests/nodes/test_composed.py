"""The composed deployment (``python -m hybrid_sim.nodes.composed``: powertrain + controller in one
process, one EventsExecutor), isolated: a lockstep run over a short UDDS window gives exactly the
headless command sequence and exits 0 when the cycle is done; bad parameters exit 2 with one line."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from hybrid_sim.cycles import load_cycle

pytestmark = pytest.mark.ros

WINDOW_S = 15.0  # UDDS 0-15 s: EV launch with the engine held, the first acceleration


def composed_argv(**params) -> list[str]:
    argv = [sys.executable, "-m", "hybrid_sim.nodes.composed", "--ros-args"]
    for key, value in params.items():
        node, name = key.split("__", 1)
        argv += ["-p", f"{node}:{name}:={value}"]
    return argv


def test_composed_lockstep_equals_headless(start_process, tmp_path: Path) -> None:
    from hybrid_sim.headless import run_headless

    c = load_cycle("udds").window(0.0, WINDOW_S)
    cycle = tmp_path / "window.csv"
    cycle.write_text("time_s,speed_mps\n" + "".join(f"{float(t)!r},{float(v)!r}\n" for t, v in zip(c.time_s, c.speed_mps)))
    log = tmp_path / "commands.csv"
    proc = start_process(composed_argv(powertrain__mode="lockstep", powertrain__vehicle="prius_gen2",
                                       powertrain__lockstep_start_subscribers=1, powertrain__lockstep_timeout_s=10.0,
                                       controller__vehicle="prius_gen2", controller__cycle=str(cycle),
                                       controller__command_log=str(log), controller__progress_period_s=0.0),
                         name="composed")
    rc = proc.wait(timeout_s=180.0)
    assert rc == 0, proc.output()[-3000:]
    ros = []
    for line in log.read_text().splitlines():
        stamp, *eff = line.split(",")
        ros.append((int(stamp), tuple(float(e) for e in eff)))
    headless = run_headless("prius_gen2", load_cycle(cycle))
    assert len(ros) == len(headless.commands) == int(WINDOW_S * 100) + 1
    first_diff = next((k for k, (a, b) in enumerate(zip(ros, headless.commands)) if a != b), None)
    assert first_diff is None, f"first difference at period {first_diff}: {ros[first_diff]} vs {headless.commands[first_diff]}"


def test_composed_bad_parameter_exits_2(start_process, tmp_path: Path) -> None:
    proc = start_process(composed_argv(powertrain__mode="sideways"), name="composed_bad")
    rc = proc.wait(timeout_s=60.0)
    out = proc.output()
    assert rc == 2, out[-2000:]
    assert "invalid parameters" in out and "mode" in out
