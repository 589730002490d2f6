"""DDS isolation for every process of this project that talks ROS 2 (tests, demo, benchmarks).

A private network namespace, the packaged SHM-only Fast DDS profile and a ``ROS_DOMAIN_ID`` of its
own per run: docs/ros.md, "Network isolation". ``python -m hybrid_sim.isolation CMD [ARGS...]``
re-execs CMD isolated. Pure Python, no rclpy.
"""

from __future__ import annotations

import fcntl
import os
import random
import shutil
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from pathlib import Path

PROFILE_PATH: Path = Path(__file__).resolve().parent / "dds" / "shm_only.xml"
"""The packaged SHM-only Fast DDS participant profile."""

PROFILE_ENV = "FASTRTPS_DEFAULT_PROFILES_FILE"  # Fast DDS 2.x (Jazzy) reads this name
PROFILE_ENVS = (PROFILE_ENV, "FASTDDS_DEFAULT_PROFILES_FILE")  # both set: Fast DDS 3 reads the second
DOMAIN_ENV = "ROS_DOMAIN_ID"
RMW_ENV = "RMW_IMPLEMENTATION"
RMW = "rmw_fastrtps_cpp"  # the profile is a Fast DDS profile; any other middleware ignores it
NETNS_SCRIPT = 'ip link set lo up; exec "$@"'
DEFEATING_ENV = (
    "ROS_AUTOMATIC_DISCOVERY_RANGE",  # rmw_fastrtps then configures transports itself (UDP)
    "ROS_STATIC_PEERS",  # unicast peers over UDP
    "ROS_LOCALHOST_ONLY",  # deprecated alias of the discovery range: UDP on 0.0.0.0
    "ROS_DISCOVERY_SERVER",  # Fast DDS discovery server client (UDP)
    "ROS_SUPER_CLIENT",
    "SKIP_DEFAULT_XML",  # Fast DDS skips the default profiles file
    "CYCLONEDDS_URI",
)
"""Variables removed by :func:`isolated_env`: each makes the middleware ignore or override the
SHM-only profile; so does every other ``FASTDDS_*`` / ``FASTRTPS_*`` variable (removed too)."""
DEFEATING_PREFIXES = ("FASTDDS_", "FASTRTPS_")

_FASTDDS_NS = "{http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles}"

# ROS domain ids a run may get (docs/ros.md, "Network isolation"): not 0, and at most 232, the
# highest whose Fast DDS ports (RTPS 2.2 section 9.6.1.1: port base 7400, domain gain 250) stay
# within 65535; the SHM transport names its files by those ports: /dev/shm/fastrtps_port<port>.
DOMAIN_IDS = range(1, 233)
PORT_BASE, DOMAIN_GAIN = 7400, 250
SHM_DIR = Path("/dev/shm")
DOMAIN_LOCK_DIR = Path(tempfile.gettempdir()) / "hybrid_sim-domains"
"""One lock file per reserved domain (``<domain>.lock``, held with ``flock``)."""
_HELD_DOMAIN_LOCKS: list[int] = []  # descriptors of the domains this process holds, until it exits
_SHM_PORT_PREFIX = "fastrtps_port"


class IsolationError(RuntimeError):
    """The current process is not protected from touching the network through DDS."""


def isolated_env(base: Mapping[str, str] | None = None, *, fresh_domain: bool = False) -> dict[str, str]:
    """The environment for an isolated ROS 2 run, from ``base`` (default ``os.environ``; docs/ros.md),
    with a ``ROS_DOMAIN_ID`` that :func:`reserve_domain` holds for this process's lifetime, unless one
    is set already and ``fresh_domain`` is false (children of a run share its domain)."""
    env = {k: v for k, v in (os.environ if base is None else base).items() if not _defeats(k)}
    for name in PROFILE_ENVS:
        env[name] = str(PROFILE_PATH)
    if fresh_domain or not env.get(DOMAIN_ENV, "").strip():
        domain, fd = reserve_domain()
        if fd >= 0:
            _HELD_DOMAIN_LOCKS.append(fd)
        env[DOMAIN_ENV] = str(domain)
    env[RMW_ENV] = RMW
    prefixes = [p for p in env.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    if sys.prefix not in prefixes:
        prefixes.append(sys.prefix)
    env["AMENT_PREFIX_PATH"] = os.pathsep.join(prefixes)
    return env


def domains_in_use(shm_dir: Path = SHM_DIR, locks_path: Path = Path("/proc/locks")) -> tuple[set[int], set[int]]:
    """``(with_files, live)``: the ROS domains that have Fast DDS SHM port files in ``shm_dir`` (stale
    ones stay after a crash), and those among them with a live participant: one of their port files
    is locked (``flock``) by a process, as ``/proc/locks`` lists it."""
    with_files: set[int] = set()
    inode_domain: dict[int, int] = {}
    try:
        entries = list(os.scandir(shm_dir))
    except OSError:
        return set(), set()
    for entry in entries:
        if not entry.name.startswith(_SHM_PORT_PREFIX):
            continue
        digits = entry.name[len(_SHM_PORT_PREFIX):].split("_", 1)[0]
        if not digits.isdigit() or int(digits) < PORT_BASE:
            continue
        domain = (int(digits) - PORT_BASE) // DOMAIN_GAIN
        with_files.add(domain)
        try:
            inode_domain[entry.inode()] = domain
        except OSError:
            continue
    live: set[int] = set()
    try:
        device = os.stat(shm_dir).st_dev
        locks = locks_path.read_text().splitlines()
    except OSError:
        return with_files, with_files  # no lock table: any domain with files may be live
    wanted = f"{os.major(device):02x}:{os.minor(device):02x}:"
    for line in locks:
        for field in line.split():
            if field.startswith(wanted):  # major:minor:inode of the locked file
                tail = field[len(wanted):]
                if tail.isdigit() and int(tail) in inode_domain:
                    live.add(inode_domain[int(tail)])
    return with_files, live


def reserve_domain(shm_dir: Path = SHM_DIR, locks_path: Path = Path("/proc/locks"),
                   lock_dir: Path | None = None, ids: Sequence[int] = DOMAIN_IDS) -> tuple[int, int]:
    """``(domain, fd)``: a ``ROS_DOMAIN_ID`` of ``ids`` for a new isolated run (docs/ros.md), held by an
    exclusive ``flock`` on ``lock_dir/<domain>.lock`` through ``fd`` (-1, unreserved, when the lock
    folder cannot be used). Raises :class:`IsolationError` when every domain of ``ids`` is held."""
    folder = DOMAIN_LOCK_DIR if lock_dir is None else lock_dir
    with_files, live = domains_in_use(shm_dir, locks_path)  # live ⊆ with_files
    rng = random.SystemRandom()
    # the domains without any SHM port file first, then those without a live participant, then the
    # rest; random within each tier
    order = sorted(ids, key=lambda d: (2 if d in live else 1 if d in with_files else 0, rng.random()))
    try:
        folder.mkdir()
        folder.chmod(0o1777)  # as /tmp: every user's runs reserve here (the umask would drop o+w)
    except FileExistsError:
        pass
    except OSError:
        return order[0], -1
    for domain in order:
        try:
            fd = os.open(folder / f"{domain}.lock", os.O_RDONLY | os.O_CREAT, 0o644)
        except OSError:
            continue
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            continue
        return domain, fd
    raise IsolationError(f"every ROS domain in {ids[0]}..{ids[-1]} is held by another hybrid_sim run ({folder})")


def _defeats(name: str) -> bool:
    """True for a variable that :func:`isolated_env` removes."""
    return name in DEFEATING_ENV or (name.startswith(DEFEATING_PREFIXES) and name not in PROFILE_ENVS)


def defeating_variables(env: Mapping[str, str] | None = None) -> list[str]:
    """The variables of ``env`` (default ``os.environ``) that could defeat the SHM-only profile:
    a ``DEFEATING_ENV`` or stray ``FASTDDS_*``/``FASTRTPS_*`` variable, a profile variable naming
    another file, or a middleware other than rmw_fastrtps_cpp."""
    env = os.environ if env is None else env
    bad = sorted(k for k, v in env.items() if _defeats(k) and v != "")
    second = env.get(PROFILE_ENVS[1], "")
    if second and second != env.get(PROFILE_ENV):
        bad.append(PROFILE_ENVS[1])
    if env.get(RMW_ENV, RMW) != RMW:
        bad.append(RMW_ENV)
    return bad


def _hex_address(text: str, v6: bool) -> tuple[str, int]:
    import ipaddress

    addr, port = text.split(":")
    raw = bytes.fromhex(addr)
    if v6:  # four little-endian 32-bit words
        raw = b"".join(raw[i : i + 4][::-1] for i in range(0, 16, 4))
        return str(ipaddress.IPv6Address(raw)), int(port, 16)
    return str(ipaddress.IPv4Address(raw[::-1])), int(port, 16)


def inet_sockets(pid: int | str = "self") -> list[dict[str, object]]:
    """The TCP/UDP sockets (v4 and v6) process ``pid`` holds, with their local addresses: the socket
    inodes of ``/proc/<pid>/fd`` matched against ``/proc/<pid>/net/{tcp,tcp6,udp,udp6}``."""
    inodes = set()
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        try:
            target = os.readlink(fd)
        except OSError:
            continue
        if target.startswith("socket:["):
            inodes.add(target[8:-1])
    found: list[dict[str, object]] = []
    for kind in ("tcp", "tcp6", "udp", "udp6"):
        try:
            lines = Path(f"/proc/{pid}/net/{kind}").read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            cols = line.split()
            if len(cols) > 9 and cols[9] in inodes:
                addr, port = _hex_address(cols[1], kind.endswith("6"))
                found.append({"kind": kind, "local": addr, "port": port, "inode": cols[9]})
    return found


def non_loopback_interfaces() -> list[str]:
    """Network interfaces of this process's network namespace other than ``lo``, from
    ``/proc/self/net/dev`` (``/sys/class/net`` shows the host's inside ``unshare -n``), else ``ip -o link``."""
    try:
        lines = Path("/proc/self/net/dev").read_text().splitlines()[2:]
        names = [line.split(":", 1)[0].strip() for line in lines if ":" in line]
    except OSError:
        ip = shutil.which("ip")
        if ip is None:
            raise IsolationError("cannot list network interfaces: no /proc/self/net/dev and no `ip`") from None
        out = subprocess.run([ip, "-o", "link"], capture_output=True, text=True, check=True).stdout
        names = [line.split(":")[1].strip().split("@")[0] for line in out.splitlines() if line.count(":") >= 2]
    return [n for n in names if n != "lo"]


def in_private_netns() -> bool:
    """True if the process is in a network namespace with no interface other than loopback."""
    return not non_loopback_interfaces()


def shm_only_profile_active(env: Mapping[str, str] | None = None) -> bool:
    """True if ``FASTRTPS_DEFAULT_PROFILES_FILE`` names a readable profile whose default participant
    uses only SHM transports and disables the builtin (UDP) transports, and no variable that
    overrides the profile's transports (``DEFEATING_ENV``) is set."""
    env = os.environ if env is None else env
    path = env.get(PROFILE_ENV, "")
    if not path or defeating_variables(env):
        return False
    try:
        root = ET.parse(path).getroot()
    except (OSError, ET.ParseError):
        return False

    def find_all(node: ET.Element, tag: str) -> list[ET.Element]:
        return node.findall(f".//{_FASTDDS_NS}{tag}") + node.findall(f".//{tag}")

    kinds = {}
    for desc in find_all(root, "transport_descriptor"):
        tid = next(iter(find_all(desc, "transport_id")), None)
        typ = next(iter(find_all(desc, "type")), None)
        if tid is not None and typ is not None:
            kinds[(tid.text or "").strip()] = (typ.text or "").strip()
    for part in find_all(root, "participant"):
        if part.get("is_default_profile") != "true":
            continue
        builtin = next(iter(find_all(part, "useBuiltinTransports")), None)
        if builtin is None or (builtin.text or "").strip().lower() != "false":
            return False
        used = [(t.text or "").strip() for t in find_all(part, "transport_id")]
        return bool(used) and all(kinds.get(t) == "SHM" for t in used)
    return False


def isolation_status() -> dict[str, object]:
    """What protects this process, verified rather than intended: ``netns`` (no interface besides
    ``lo``), ``shm_profile`` (the SHM-only profile is configured, nothing defeats it and the process
    holds no TCP/UDP socket now: call it after the node is created), ``domain_id``."""
    sockets = inet_sockets()
    return {
        "netns": in_private_netns(),
        "shm_profile": shm_only_profile_active() and not sockets,
        "domain_id": os.environ.get(DOMAIN_ENV),
        "inet_sockets": [f"{s['kind']} {s['local']}:{s['port']}" for s in sockets],
        "defeating": defeating_variables(),
    }


def assert_isolated() -> dict[str, object]:
    """Raise ``IsolationError`` unless the process is in a private network namespace or the SHM-only
    profile is active. Call before ``rclpy.init``. Returns ``isolation_status()``."""
    status = isolation_status()
    if not (status["netns"] or shm_only_profile_active()):
        raise IsolationError(
            "refusing to start rclpy: not in a private network namespace (interfaces: "
            f"{', '.join(non_loopback_interfaces())}) and {PROFILE_ENV} is not an SHM-only profile "
            f"({os.environ.get(PROFILE_ENV)!r}); run under `python -m hybrid_sim.isolation CMD...` "
            "(e.g. `bash tools/test`)"
        )
    return status


def unshare_available() -> bool:
    """True if ``unshare -n`` works here (needs privileges or user namespaces)."""
    exe = shutil.which("unshare")
    if exe is None:
        return False
    try:
        return subprocess.run([exe, "-n", "true"], capture_output=True, timeout=10).returncode == 0
    except (OSError, subprocess.TimeoutExpired):
        return False


def main(argv: Sequence[str] | None = None) -> int:
    """Re-exec ``argv`` isolated (does not return on success)."""
    cmd = list(sys.argv[1:] if argv is None else argv)
    if cmd and cmd[0] == "--":
        cmd = cmd[1:]
    if not cmd or cmd[0] in ("-h", "--help"):
        print(__doc__.split("\n\n")[0] + "\n\nusage: python -m hybrid_sim.isolation CMD [ARGS...]", file=sys.stderr)
        return 2
    env = isolated_env()
    for fd in _HELD_DOMAIN_LOCKS:
        os.set_inheritable(fd, True)  # the command keeps the domain reserved until it ends
    if in_private_netns():
        argv_exec = cmd  # already inside a private namespace (nested call): only set the env
    elif unshare_available():
        argv_exec = ["unshare", "-n", "sh", "-c", NETNS_SCRIPT, "sh", *cmd]  # loopback up in a fresh namespace
    else:
        print(
            "hybrid_sim.isolation: WARNING: `unshare -n` is not available here; running with the "
            "SHM-only DDS profile only (no private network namespace)",
            file=sys.stderr,
        )
        argv_exec = cmd
    sys.stdout.flush()
    sys.stderr.flush()
    try:
        os.execvpe(argv_exec[0], argv_exec, env)
    except OSError as exc:
        print(f"hybrid_sim.isolation: cannot run {argv_exec[0]!r}: {exc.strerror}", file=sys.stderr)
        return 127
    return 0  # not reached


if __name__ == "__main__":
    sys.exit(main())
