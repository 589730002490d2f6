"""The project's own DDS isolation: packaged SHM-only profile, isolated env, the refusal check and the
``python -m hybrid_sim.isolation`` wrapper. No rclpy here."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from hybrid_sim import isolation
from hybrid_sim.isolation import IsolationError, assert_isolated, isolated_env, shm_only_profile_active

UDP_PROFILE = """<?xml version="1.0" encoding="UTF-8" ?>
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor><transport_id>udp</transport_id><type>UDPv4</type></transport_descriptor>
  </transport_descriptors>
  <participant profile_name="p" is_default_profile="true">
    <rtps><userTransports><transport_id>udp</transport_id></userTransports>
    <useBuiltinTransports>false</useBuiltinTransports></rtps>
  </participant>
</profiles>
"""


def test_packaged_profile_is_inside_the_package_and_shm_only() -> None:
    assert isolation.PROFILE_PATH.is_file()
    assert isolation.PROFILE_PATH.parent.parent == Path(isolation.__file__).resolve().parent
    assert shm_only_profile_active({"FASTRTPS_DEFAULT_PROFILES_FILE": str(isolation.PROFILE_PATH)})


def test_profile_check_rejects_udp_missing_and_unset_profiles(tmp_path: Path) -> None:
    udp = tmp_path / "udp.xml"
    udp.write_text(UDP_PROFILE)
    assert not shm_only_profile_active({"FASTRTPS_DEFAULT_PROFILES_FILE": str(udp)})
    builtin_on = tmp_path / "builtin.xml"
    builtin_on.write_text(isolation.PROFILE_PATH.read_text().replace(">false<", ">true<"))
    assert not shm_only_profile_active({"FASTRTPS_DEFAULT_PROFILES_FILE": str(builtin_on)})
    assert not shm_only_profile_active({"FASTRTPS_DEFAULT_PROFILES_FILE": str(tmp_path / "missing.xml")})
    assert not shm_only_profile_active({})


def test_isolated_env_sets_profile_domain_and_ament_prefix() -> None:
    env = isolated_env({"PATH": "/usr/bin", "FASTRTPS_DEFAULT_PROFILES_FILE": "/elsewhere.xml"})
    assert env["FASTRTPS_DEFAULT_PROFILES_FILE"] == str(isolation.PROFILE_PATH)
    assert int(env["ROS_DOMAIN_ID"]) in isolation.DOMAIN_IDS
    assert sys.prefix in env["AMENT_PREFIX_PATH"].split(os.pathsep)
    assert env["PATH"] == "/usr/bin"
    kept = isolated_env({"ROS_DOMAIN_ID": "42", "AMENT_PREFIX_PATH": "/opt/ros/jazzy"})
    assert kept["ROS_DOMAIN_ID"] == "42"
    assert kept["AMENT_PREFIX_PATH"].split(os.pathsep) == ["/opt/ros/jazzy", sys.prefix]
    domains = {isolated_env({})["ROS_DOMAIN_ID"] for _ in range(50)}
    assert len(domains) > 5  # random per run


def _port_files(shm: Path, domain: int, participant: int = 0) -> list[Path]:
    """The SHM files a Fast DDS participant of ``domain`` leaves in /dev/shm (multicast discovery
    port with its shared-lock file, unicast metatraffic port with its exclusive-lock file)."""
    multicast = 7400 + 250 * domain
    unicast = multicast + 10 + 2 * participant
    paths = [shm / f"fastrtps_port{multicast}", shm / f"fastrtps_port{multicast}_sl",
             shm / f"fastrtps_port{unicast}", shm / f"fastrtps_port{unicast}_el",
             shm / f"sem.fastrtps_port{unicast}_mutex"]
    for path in paths:
        path.touch()
    return paths


def _locks(paths: list[Path]) -> str:
    """/proc/locks lines: a flock held on each path (major:minor in hex, as the kernel writes them)."""
    lines = []
    for i, path in enumerate(paths, 1):
        st = path.stat()
        lines.append(f"{i}: FLOCK  ADVISORY  WRITE 4242 {os.major(st.st_dev):02x}:{os.minor(st.st_dev):02x}:{st.st_ino} 0 EOF")
    return "\n".join(lines) + "\n"


def test_domains_in_use_from_shm_port_files_and_their_locks(tmp_path: Path) -> None:
    shm = tmp_path / "shm"
    shm.mkdir()
    stale = _port_files(shm, 3)
    live = _port_files(shm, 232, participant=62)  # Fast DDS's highest domain and participant id
    (shm / "fastrtps_7c1f00aa_el").touch()  # a data segment: no port, no domain
    (shm / "fastrtps_port7003").touch()  # below the port base: no ROS domain
    locks = tmp_path / "locks"
    locks.write_text(_locks([live[1]]) + "9: POSIX  ADVISORY  WRITE 17 00:00:1 0 EOF\n")
    assert isolation.domains_in_use(shm, locks) == ({3, 232}, {232})
    assert stale  # left alone: only their names and inodes were read
    assert all(p.exists() for p in stale + live)


def test_reserve_domain_prefers_domains_nobody_uses(tmp_path: Path) -> None:
    shm = tmp_path / "shm"
    shm.mkdir()
    locks = tmp_path / "locks"
    locks.write_text("")

    def choose() -> int:  # reserved and released at once: only the preference is looked at here
        domain, fd = isolation.reserve_domain(shm, locks, lock_dir=tmp_path / "held")
        os.close(fd)
        return domain

    assert {choose() for _ in range(300)} <= set(isolation.DOMAIN_IDS)
    assert 0 not in isolation.DOMAIN_IDS and max(isolation.DOMAIN_IDS) == 232
    files = {d: _port_files(shm, d) for d in isolation.DOMAIN_IDS if d != 77}
    assert {choose() for _ in range(20)} == {77}  # the one without files
    _port_files(shm, 77)  # now every domain has files; all but 150 have a live participant
    locks.write_text(_locks([paths[3] for d, paths in files.items() if d != 150] + [shm / "fastrtps_port26660_el"]))
    assert {choose() for _ in range(20)} == {150}
    locks.write_text(_locks([shm / f"fastrtps_port{7400 + 250 * d + 10}_el" for d in isolation.DOMAIN_IDS]))
    assert choose() in isolation.DOMAIN_IDS  # every domain busy: still one


def _domain_dirs(tmp_path: Path) -> tuple[Path, Path, Path]:
    """An empty SHM folder, an empty /proc/locks stand-in and the (absent) lock folder."""
    shm = tmp_path / "shm"
    shm.mkdir()
    locks = tmp_path / "locks"
    locks.write_text("")
    return shm, locks, tmp_path / "held"


def test_reserve_domain_never_gives_a_held_domain(tmp_path: Path) -> None:
    shm, locks, held = _domain_dirs(tmp_path)
    ids = range(5, 8)
    got = [isolation.reserve_domain(shm, locks, held, ids) for _ in ids]
    assert sorted(d for d, _ in got) == list(ids)  # three runs at once: three different domains
    assert held.stat().st_mode & 0o7777 == 0o1777  # other users' runs can reserve there too
    with pytest.raises(isolation.IsolationError, match="every ROS domain in 5..7 is held"):
        isolation.reserve_domain(shm, locks, held, ids)
    os.close(got[1][1])  # that run ended: its domain is free again
    assert isolation.reserve_domain(shm, locks, held, ids)[0] == got[1][0]


def test_a_domain_held_by_another_process_is_skipped(tmp_path: Path) -> None:
    shm, locks, held = _domain_dirs(tmp_path)
    held.mkdir()
    holder = subprocess.Popen([sys.executable, "-c", "import fcntl, os, sys; fd = os.open(sys.argv[1], os.O_RDONLY | os.O_CREAT);"
                               " fcntl.flock(fd, fcntl.LOCK_EX); print('held', flush=True); sys.stdin.read()",
                               str(held / "9.lock")], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout is not None and holder.stdout.readline().strip() == "held"
        assert isolation.reserve_domain(shm, locks, held, range(9, 11))[0] == 10
    finally:
        holder.communicate("", timeout=10)


def test_isolated_env_takes_a_fresh_domain_when_asked() -> None:
    mine, fd = isolation.reserve_domain()
    try:
        env = isolation.isolated_env({"ROS_DOMAIN_ID": str(mine)})
        assert env["ROS_DOMAIN_ID"] == str(mine)  # children of one run share its domain
        fresh = isolation.isolated_env({"ROS_DOMAIN_ID": str(mine)}, fresh_domain=True)
        assert fresh["ROS_DOMAIN_ID"] != str(mine) and int(fresh["ROS_DOMAIN_ID"]) in isolation.DOMAIN_IDS
        again = isolation.isolated_env({"ROS_DOMAIN_ID": str(mine)}, fresh_domain=True)
        assert again["ROS_DOMAIN_ID"] not in (str(mine), fresh["ROS_DOMAIN_ID"])  # both still held here
    finally:
        os.close(fd)


def test_assert_isolated_refuses_without_netns_and_profile(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(isolation, "non_loopback_interfaces", lambda: ["eth0"])
    monkeypatch.delenv("FASTRTPS_DEFAULT_PROFILES_FILE", raising=False)
    with pytest.raises(IsolationError, match="refusing to start rclpy.*eth0"):
        assert_isolated()
    # the profile alone is enough
    monkeypatch.setenv("FASTRTPS_DEFAULT_PROFILES_FILE", str(isolation.PROFILE_PATH))
    assert assert_isolated()["shm_profile"] is True
    # the namespace alone is enough
    monkeypatch.setattr(isolation, "non_loopback_interfaces", lambda: [])
    monkeypatch.delenv("FASTRTPS_DEFAULT_PROFILES_FILE")
    assert assert_isolated()["netns"] is True


PROBE = (
    "import json, os, sys; from hybrid_sim.isolation import isolation_status; "
    "s = isolation_status(); s['profile'] = os.environ.get('FASTRTPS_DEFAULT_PROFILES_FILE'); "
    "print(json.dumps(s)); sys.exit(int(sys.argv[1]))"
)


@pytest.mark.parametrize("code", [0, 3])
def test_cli_runs_command_isolated_and_passes_exit_code(code: int) -> None:
    env = {k: v for k, v in os.environ.items() if k not in ("ROS_DOMAIN_ID", "FASTRTPS_DEFAULT_PROFILES_FILE")}
    proc = subprocess.run(
        [sys.executable, "-m", "hybrid_sim.isolation", sys.executable, "-c", PROBE, str(code)],
        capture_output=True, text=True, timeout=60, env=env,
    )
    assert proc.returncode == code, proc.stderr
    status = json.loads(proc.stdout.strip().splitlines()[-1])
    assert status["shm_profile"] is True
    assert status["profile"] == str(isolation.PROFILE_PATH)
    assert int(status["domain_id"]) in isolation.DOMAIN_IDS
    if isolation.unshare_available() or isolation.in_private_netns():
        assert status["netns"] is True
    else:
        assert "WARNING" in proc.stderr


def test_cli_without_command_is_a_usage_error() -> None:
    proc = subprocess.run([sys.executable, "-m", "hybrid_sim.isolation"], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert "usage" in proc.stderr


@pytest.mark.parametrize("netns, unshare", [(False, True), (False, False), (True, True)])
def test_cli_chooses_namespace_or_profile_only(monkeypatch: pytest.MonkeyPatch, capsys, netns: bool, unshare: bool) -> None:
    calls = []
    monkeypatch.setattr(isolation, "in_private_netns", lambda: netns)
    monkeypatch.setattr(isolation, "unshare_available", lambda: unshare)
    monkeypatch.setattr(isolation.os, "execvpe", lambda file, argv, env: calls.append((file, argv, env)))
    isolation.main(["python", "-c", "pass"])
    (file, argv, env), = calls
    assert env["FASTRTPS_DEFAULT_PROFILES_FILE"] == str(isolation.PROFILE_PATH)
    if not netns and unshare:
        assert argv == ["unshare", "-n", "sh", "-c", 'ip link set lo up; exec "$@"', "sh", "python", "-c", "pass"]
    else:
        assert argv == ["python", "-c", "pass"]
    warned = "WARNING" in capsys.readouterr().err
    assert warned == (not netns and not unshare)
