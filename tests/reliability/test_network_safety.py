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
import os
import socket
from pathlib import Path

import pytest

from reliability_helpers import GraphProbe, ros_argv, ros_env, write_cycle

pytestmark = pytest.mark.ros


def _hex_addr(text: str, v6: bool) -> tuple[str, int]:
    addr, port = text.split(":")
    raw = bytes.fromhex(addr)
    if v6:  # four little-endian 32-bit words
        raw = b"".join(raw[i:i + 4][::-1] for i in range(0, 16, 4))
        return str(ipaddress.IPv6Address(raw)), int(port, 16)
    return str(ipaddress.IPv4Address(raw[::-1])), int(port, 16)


def inet_sockets(pid: int) -> list[dict[str, object]]:
    """The TCP/UDP sockets (v4 and v6) the process ``pid`` holds, with their local addresses."""
    inodes = set()
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        try:
            target = os.readlink(fd)
        except OSError:
            continue
        if target.startswith("socket:["):
            inodes.add(target[8:-1])
    found = []
    for kind in ("tcp", "tcp6", "udp", "udp6"):
        lines = Path(f"/proc/{pid}/net/{kind}").read_text().splitlines()[1:]
        for line in lines:
            cols = line.split()
            if cols[9] in inodes:
                addr, port = _hex_addr(cols[1], kind.endswith("6"))
                found.append({"kind": kind, "local": addr, "port": port, "inode": cols[9]})
    return found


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
