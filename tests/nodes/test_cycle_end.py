"""The end of the controller's cycle in lockstep: the controller withdraws its torque command once
the cycle is done, also when it stays on the graph (``exit_when_done:=false``), so the powertrain
waits at the state that answers the last command instead of integrating further periods on the held
command (one per ``lockstep_timeout_s`` after a lease, as for a hung controller)."""

from __future__ import annotations

import re
import signal
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.ros

CYCLE = "time_s,speed_mps\n0.0,0.0\n1.0,2.0\n2.0,0.0\n3.0,0.0\n"  # 3 s
GONE = re.compile(r"the controller is gone .* sim time waits at t = ([0-9.]+) s")
HELD = "integrating with the held command"


def test_a_finished_controller_that_stays_leaves_the_powertrain_waiting(find_executable, start_process,
                                                                         tmp_path: Path) -> None:
    cycle = tmp_path / "short.csv"
    cycle.write_text(CYCLE)
    powertrain = start_process([find_executable("powertrain"), "--ros-args", "-p", "mode:=lockstep",
                                "-p", "lockstep_timeout_s:=0.2"], name="powertrain")
    controller = start_process([find_executable("controller"), "--ros-args", "-p", f"cycle:={cycle}",
                                "-p", "exit_when_done:=false", "-p", "progress_period_s:=0.0"], name="controller")
    deadline = time.monotonic() + 120.0
    # a held-command period comes lockstep_timeout_s + one lease (3 s) after the last state: wait for
    # either outcome
    while time.monotonic() < deadline and not (GONE.search(powertrain.output()) or HELD in powertrain.output()):
        assert controller.returncode is None and powertrain.returncode is None, controller.output()[-2000:]
        time.sleep(0.2)
    out = powertrain.output()
    assert "cycle short done at t = 3.00 s" in controller.output(), controller.output()[-2000:]
    assert HELD not in out, out[-3000:]
    gone = GONE.search(out)
    assert gone, out[-3000:]
    assert float(gone.group(1)) == pytest.approx(3.01)  # the answer to the last command, and no period more
    assert controller.returncode is None  # it stays on the graph
    assert controller.stop(signal.SIGINT, timeout_s=20) == 0, controller.output()[-2000:]
    assert powertrain.stop(signal.SIGINT, timeout_s=20) == 0, out[-2000:]
