"""The ROS-free core imports without rclpy: a fresh interpreter imports every core module and
checks that no rclpy (or other ROS Python package) was pulled in."""

import subprocess
import sys

CORE_MODULES = [
    "hybrid_sim.model",
    "hybrid_sim.control",
    "hybrid_sim.cycles",
    "hybrid_sim.bag",
    "hybrid_sim.analysis",
    "hybrid_sim.interface",
    "hybrid_sim.sim",
    "hybrid_sim.sweep",
    "hybrid_sim.optimal",
    "hybrid_sim.jit",
    "hybrid_sim.safe_yaml",
    "hybrid_sim.isolation",
]

PROBE = """
import importlib, pkgutil, sys
for name in {modules!r}:
    mod = importlib.import_module(name)
    for info in pkgutil.walk_packages(getattr(mod, "__path__", []), name + "."):
        importlib.import_module(info.name)
ros = sorted(m for m in sys.modules if m.split(".")[0] in ("rclpy", "rosidl_runtime_py", "rpyutils", "std_msgs", "sensor_msgs"))
print(",".join(ros))
"""


def test_core_imports_without_rclpy():
    out = subprocess.run(
        [sys.executable, "-c", PROBE.format(modules=CORE_MODULES)],
        capture_output=True,
        text=True,
        timeout=120,
        check=True,
    )
    assert out.stdout.strip() == "", f"core modules imported ROS packages: {out.stdout.strip()}"
