"""The controller, the cycles and the headless runner import and run without rclpy."""

from __future__ import annotations

import subprocess
import sys

CODE = """
import sys
for name in ("rclpy", "sensor_msgs", "std_msgs", "geometry_msgs"):
    sys.modules[name] = None  # any import of them raises ImportError
from hybrid_sim.control import Controller, Regime
from hybrid_sim.cycles import load_cycle
from hybrid_sim.sim.headless import run_headless
r = run_headless("prius_gen2", load_cycle("reverse"))
print(r.summary["regime_time_s"]["REVERSE"])
"""


def test_control_cycles_headless_without_rclpy():
    out = subprocess.run([sys.executable, "-c", CODE], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert float(out.stdout.split()[-1]) > 10.0
