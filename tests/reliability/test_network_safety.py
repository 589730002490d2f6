"""Network safety: under the project's isolation wrapper (this session runs in it), the simulator's
processes (powertrain, controller, recorder, and this test's own rclpy node) hold no UDP/TCP socket
on a non-loopback address: their network namespace has no interface besides ``lo`` and no socket is
bound to a specific non-loopback address, so the wildcard (0.0.0.0) sockets they do hold are
reachable through loopback only.

Both protections hold on their own: the namespace has only ``lo``, and with the SHM-only profile
the participants open no TCP/UDP socket at all. (``isolated_env()`` once set
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``, which made rmw_fastrtps add a UDP transport, 4 sockets
on 0.0.0.0 per participant; it now removes that variable: tests/reliability/repro/check_shm_only_sockets.py.)

Sockets are attributed to a process through its ``/proc/<pid>/fd`` socket inodes, matched against
``/proc/<pid>/net/{tcp,tcp6,udp,udp6}`` (per network namespace)."""

from __future__ import annotations

import ipaddress
import json
import os
import socket
import subprocess
import sys
from pathlib import Path

import pytest

from hybrid_sim.isolation import PROFILE_PATH, inet_sockets
from reliability_helpers import REPO, GraphProbe, ros_argv, ros_env, write_cycle

pytestmark = pytest.mark.ros


def _interfaces(pid: int) -> list[str]:
    lines = Path(f"/proc/{pid}/net/dev").read_text().splitlines()[2:]
    return [ln.split(":", 1)[0].strip() for ln in lines if ":" in ln]


def test_parser_sees_a_real_socket() -> None:
    """Control: the /proc attribution finds a socket this process opens (so an empty result below
    means no socket, not a blind parser)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
        mine = inet_sockets(os.getpid())
        assert any(x["local"] == "127.0.0.1" and x["port"] == port and x["kind"] == "udp" for x in mine), mine


def test_simulator_processes_hold_no_network_sockets(rclpy_context, start_process, tmp_path: Path) -> None:
    probe = GraphProbe(rclpy_context, name="netcheck_probe")
    try:
        cycle = write_cycle(tmp_path / "c.csv", [(0.0, 0.0), (2.0, 5.0), (60.0, 5.0)])
        procs = {
            "powertrain": start_process(ros_argv("powertrain", mode="realtime"), name="powertrain", env=ros_env()),
            "controller": start_process(ros_argv("controller", cycle=str(cycle), progress_period_s=0.0),
                                        name="controller", env=ros_env()),
            "recorder": start_process(ros_argv("recorder", bag_dir=str(tmp_path / "bags"), name="net"),
                                      name="recorder", env=ros_env()),
        }
        # the graph is live: states and commands flow (so every participant has its transports up)
        assert probe.spin_until(lambda: len(probe.states) > 100 and len(probe.commands) > 50, 60.0), \
            {k: p.output()[-500:] for k, p in procs.items()}
        report = {}
        for label, proc in {**procs}.items():
            assert proc.returncode is None, proc.output()[-2000:]
            report[label] = inet_sockets(proc.proc.pid)
        report["pytest"] = inet_sockets(os.getpid())
        for label, proc in procs.items():
            assert _interfaces(proc.proc.pid) == ["lo"], (label, _interfaces(proc.proc.pid))
        assert _interfaces(os.getpid()) == ["lo"]

        def specific_non_loopback(sock) -> bool:
            ip = ipaddress.ip_address(sock["local"])
            return not (ip.is_loopback or ip.is_unspecified)

        bad = {k: [s for s in v if specific_non_loopback(s)] for k, v in report.items()}
        assert not any(bad.values()), f"sockets on non-loopback addresses: {bad}"
        counts = {k: len(v) for k, v in report.items()}
        # SHM-only transport: no participant opens any TCP/UDP socket, wildcard-bound or not
        assert all(n == 0 for n in counts.values()), f"inet sockets per process: {report}"
        print(f"network safety: inet sockets per process {counts}; interfaces {_interfaces(os.getpid())}")
    finally:
        probe.close()


UDP_PROFILE = """<?xml version="1.0" encoding="UTF-8" ?>
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor><transport_id>udp</transport_id><type>UDPv4</type></transport_descriptor>
  </transport_descriptors>
  <participant profile_name="udp_participant" is_default_profile="true">
    <rtps><userTransports><transport_id>udp</transport_id></userTransports>
      <useBuiltinTransports>true</useBuiltinTransports></rtps>
  </participant>
</profiles>
"""

# A participant with a publisher and a subscription, spun for 1.5 s (discovery announcements sent),
# then the verified isolation status of the process.
NODE = """
import json, os, time
import rclpy
from std_msgs.msg import String
from hybrid_sim.isolation import isolation_status
rclpy.init()
node = rclpy.create_node("isolation_probe")
pub = node.create_publisher(String, "/probe", 10)
sub = node.create_subscription(String, "/probe", lambda m: None, 10)
end = time.monotonic() + 1.5
while time.monotonic() < end:
    pub.publish(String(data="x"))
    rclpy.spin_once(node, timeout_sec=0.05)
print("STATUS " + json.dumps(isolation_status()), flush=True)
os._exit(0)  # the status is the result; a UDP participant's teardown has hung for minutes under load
"""


def _hostile_env(tmp_path: Path) -> dict[str, dict[str, str]]:
    udp = tmp_path / "udp.xml"
    udp.write_text(UDP_PROFILE)
    env_file = tmp_path / "fastdds_env.json"
    env_file.write_text(json.dumps({"environment": [{"name": "ROS_DISCOVERY_SERVER", "value": "127.0.0.1:11811"}]}))
    return {
        "ROS_LOCALHOST_ONLY": {"ROS_LOCALHOST_ONLY": "1"},
        "ROS_AUTOMATIC_DISCOVERY_RANGE": {"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"},
        "ROS_STATIC_PEERS": {"ROS_STATIC_PEERS": "127.0.0.1"},
        "ROS_DISCOVERY_SERVER": {"ROS_DISCOVERY_SERVER": "127.0.0.1:11811"},
        "ROS_SUPER_CLIENT": {"ROS_SUPER_CLIENT": "TRUE", "ROS_DISCOVERY_SERVER": "127.0.0.1:11811"},
        "FASTDDS_BUILTIN_TRANSPORTS": {"FASTDDS_BUILTIN_TRANSPORTS": "UDPv4"},
        "FASTRTPS_DEFAULT_PROFILES_FILE": {"FASTRTPS_DEFAULT_PROFILES_FILE": str(udp)},
        "FASTDDS_DEFAULT_PROFILES_FILE": {"FASTDDS_DEFAULT_PROFILES_FILE": str(udp)},
        "FASTDDS_ENVIRONMENT_FILE": {"FASTDDS_ENVIRONMENT_FILE": str(env_file)},
        "SKIP_DEFAULT_XML": {"SKIP_DEFAULT_XML": "1"},
        "RMW_IMPLEMENTATION": {"RMW_IMPLEMENTATION": "rmw_cyclonedds_cpp"},
    }


def _run_nodes(envs: dict[str, dict[str, str]], isolated: bool) -> dict[str, subprocess.CompletedProcess]:
    """Start the probe node once per environment (a few at a time), through the isolation module or not."""
    prefix = [sys.executable, "-m", "hybrid_sim.isolation"] if isolated else []
    results: dict[str, subprocess.CompletedProcess] = {}
    labels = list(envs)
    for i in range(0, len(labels), 4):
        procs = {}
        for label in labels[i:i + 4]:
            env = {**os.environ, "PYTHONPATH": str(REPO), **envs[label]}
            procs[label] = subprocess.Popen([*prefix, sys.executable, "-c", NODE], env=env, text=True,
                                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, stdin=subprocess.DEVNULL)
        for label, proc in procs.items():
            out, err = proc.communicate(timeout=120)
            results[label] = subprocess.CompletedProcess(proc.args, proc.returncode, out, err)
    return results


def _status(proc: subprocess.CompletedProcess) -> dict:
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("STATUS ")]
    assert proc.returncode == 0 and lines, proc.stderr[-2000:]
    return json.loads(lines[-1][7:])


def test_no_environment_variable_defeats_the_isolation(tmp_path: Path) -> None:
    """With each DDS-relevant variable set, a node run under ``python -m hybrid_sim.isolation`` holds
    no TCP/UDP socket and its verified status says so. Control: the same node with the variable
    left in (the isolation's environment plus the variable) does open UDP sockets, so the check
    can fail (this session is in a private network namespace: those sockets reach nothing)."""
    envs = _hostile_env(tmp_path)
    isolated = _run_nodes(envs, isolated=True)
    report = {}
    for label, proc in isolated.items():
        status = _status(proc)
        report[label] = status["inet_sockets"]
        assert status["inet_sockets"] == [] and status["shm_profile"] is True and status["defeating"] == [], (label, status)
    from hybrid_sim.isolation import isolated_env

    base = isolated_env()
    leaky = _run_nodes({k: {**base, **envs[k], "PYTHONPATH": str(REPO)} for k in ("ROS_LOCALHOST_ONLY", "ROS_AUTOMATIC_DISCOVERY_RANGE")},
                       isolated=False)
    for label, proc in leaky.items():
        status = _status(proc)
        assert status["inet_sockets"] and status["shm_profile"] is False, (label, status)
        assert label in status["defeating"]
    print(f"isolation: {len(envs)} variables, sockets under the isolation {report}; without stripping: "
          f"{ {k: len(_status(p)['inet_sockets']) for k, p in leaky.items()} } UDP sockets")
    assert PROFILE_PATH.is_file()
