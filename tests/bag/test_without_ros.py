"""The bag core works without ROS: with rclpy and every ROS message package made unimportable, a
bag is written (definitions and hashes from msg_defs/) and read back, and its payloads equal those
of the same bag written in this (ROS-capable) process."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from bag_samples import write_sample_bag

from hybrid_sim.bag.reader import iter_messages

REPO = Path(__file__).resolve().parents[2]

SCRIPT = r"""
import importlib.abc, json, sys
BLOCKED = ("rclpy", "rosidl", "std_msgs", "sensor_msgs", "geometry_msgs", "nav_msgs", "diagnostic_msgs",
           "rosgraph_msgs", "builtin_interfaces", "ament_index_python")
class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path, target=None):
        if name.split(".")[0] in BLOCKED:
            raise ImportError(f"{name} blocked for this test")
sys.meta_path.insert(0, Block())
sys.path.insert(0, sys.argv[2])
from bag_samples import write_sample_bag
from hybrid_sim.bag.reader import iter_messages
write_sample_bag(sys.argv[1], 60)
msgs = list(iter_messages(sys.argv[1]))
print(json.dumps({"n": len(msgs), "data": [m.data.hex() for m in msgs],
                  "rclpy_loaded": any(k.split(".")[0] in BLOCKED for k in sys.modules)}))
"""


def test_write_and_read_without_rclpy_gives_the_same_payloads(tmp_path: Path) -> None:
    bag = tmp_path / "noros"
    proc = subprocess.run([sys.executable, "-c", SCRIPT, str(bag), str(Path(__file__).parent)],
                          cwd=REPO, capture_output=True, text=True, timeout=120,
                          env={"PATH": "/usr/bin:/bin", "PYTHONPATH": str(REPO)})
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = json.loads(proc.stdout)
    assert out["n"] == 60 * 9 + 2 and not out["rclpy_loaded"]
    ref = write_sample_bag(tmp_path / "withros", 60)
    assert [m.data.hex() for m in iter_messages(ref)] == out["data"]
