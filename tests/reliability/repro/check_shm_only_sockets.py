"""Repro of the open isolation bug (see RELIABILITY.md): with the environment of
``hybrid_sim.isolation.isolated_env()`` a DDS participant must open no UDP/TCP socket (SHM-only
profile). Today ``isolated_env()`` sets ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, with which
rmw_fastrtps adds a UDP transport: 4 UDP sockets bound to 0.0.0.0 per participant.

    python -m hybrid_sim.isolation python tests/reliability/repro/check_shm_only_sockets.py

Exit 0 when no socket is open; 1 otherwise (prints the sockets, and the same without the variable).
Not a pytest test on purpose (it fails until hybrid_sim/isolation.py is fixed).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path[:0] = [str(HERE.parents[2]), str(HERE.parent)]

CHILD = r"""
import os, sys, time
sys.path[:0] = sys.argv[1:3]
import rclpy
rclpy.init()
node = rclpy.create_node("shm_check")
time.sleep(1.0)
from test_network_safety import inet_sockets
print([(s["kind"], s["local"], s["port"]) for s in inet_sockets(os.getpid())])
"""


def sockets_with(env: dict[str, str]) -> str:
    out = subprocess.run([sys.executable, "-c", CHILD, str(HERE.parents[2]), str(HERE.parent)], env=env,
                         capture_output=True, text=True, timeout=60)
    return out.stdout.strip().splitlines()[-1] if out.stdout.strip() else out.stderr[-500:]


def main() -> int:
    from hybrid_sim.isolation import assert_isolated, isolated_env

    assert_isolated()
    env = isolated_env()
    with_var = sockets_with(env)
    print(f"isolated_env() (ROS_AUTOMATIC_DISCOVERY_RANGE={env.get('ROS_AUTOMATIC_DISCOVERY_RANGE')}): {with_var}")
    env.pop("ROS_AUTOMATIC_DISCOVERY_RANGE", None)
    print(f"same without ROS_AUTOMATIC_DISCOVERY_RANGE: {sockets_with(env)}")
    return 0 if with_var == "[]" else 1


if __name__ == "__main__":
    sys.exit(main())
