"""``hybrid-sim demo``: the ROS 2 graph (powertrain in lockstep, controller, recorder), a process each,
isolated, over a drive cycle, then the analysis of its bag (docs/ros.md, "The demo")."""

from __future__ import annotations

import argparse
import datetime as _dt
import os
import re
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import IO

from hybrid_sim.bag.watch import wait_until_quiet
from hybrid_sim.isolation import DOMAIN_ENV, DOMAIN_IDS, in_private_netns, isolated_env
from hybrid_sim.safe_yaml import bounded_repr

PROGRESS_RE = re.compile(r"t\s*=\s*([0-9.]+)\s*/\s*([0-9.]+)\s*s")
DONE_RE = re.compile(r"done at t = ([0-9.]+)")
STOP_TIMEOUT_S = 20.0


EXIT_INPUT = 2  # bad arguments, cycle or vehicle (as every other command)
EXIT_FAILED = 1  # the graph failed during the run
EXIT_INCOMPLETE = 3  # the run finished but the bag lacks messages (counts printed, and in metadata.yaml)


class DemoError(RuntimeError):
    """The demo graph could not run (a node missing or failing); the message says which."""


class DemoInputError(DemoError):
    """The demo's arguments are wrong (cycle, vehicle, --out, --name); nothing was started."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--cycle", default="udds",
                        help="drive cycle: shipped name (udds, hwfet, nedc, wltc, ...) or CSV path (default: udds)")
    parser.add_argument("--vehicle", default="prius_gen2",
                        help="vehicle parameter set: prius_gen2, prius_gen4 or a YAML path (default: prius_gen2)")
    parser.add_argument("--out", default="bags", help="folder receiving the bag (default: bags)")
    parser.add_argument("--name", default="", help="bag folder name (default: demo_<cycle>_<vehicle>_<time>)")
    parser.add_argument("--timeout-s", type=float, default=0.0,
                        help="wall-clock limit for the whole run, s (default: 10 x the cycle duration + 120 s)")
    parser.add_argument("--strategy", choices=("rule", "ecms", "dp"), default="rule",
                        help="the controller's energy management (default: rule; dp needs --optimal FILE)")
    parser.add_argument("--optimal", metavar="FILE", type=Path, help="optimal trajectory for --strategy dp (hybrid-sim optimal --out)")
    parser.add_argument("--no-summary", action="store_true", help="do not analyse the bag at the end")
    parser.add_argument("--domain-id", type=int, default=None, metavar="N",
                        help="ROS_DOMAIN_ID of the demo's graph, e.g. to watch it with ros2 tools (default: a free "
                             "domain reserved for this run, printed at the start)")


def find_param_file(vehicle: str) -> Path | None:
    """``config/<vehicle>.yaml``: in the source tree (editable install), then the installed share
    directory (pip / colcon), then the ament index. None for a vehicle without a shipped file."""
    name = f"{vehicle}.yaml"
    candidates = [Path(__file__).resolve().parents[2] / "config" / name,
                  Path(sys.prefix) / "share" / "hybrid_sim" / "config" / name]
    for candidate in candidates:
        if candidate.is_file():
            return candidate
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
    except ImportError:
        return None
    try:
        candidate = Path(get_package_share_directory("hybrid_sim")) / "config" / name
    except PackageNotFoundError:
        return None
    return candidate if candidate.is_file() else None


def _executable(name: str) -> str:
    for candidate in (Path(sys.executable).parent / name, shutil.which(name)):
        if candidate and Path(candidate).is_file() and os.access(candidate, os.X_OK):
            return str(candidate)
    raise DemoError(f"executable {name!r} not found next to {sys.executable} nor on PATH "
                    "(install the package: pip install -e '.[ros]')")


class _Proc:
    """A node process in its own process group; output to a log file (controller: also parsed)."""

    def __init__(self, name: str, argv: list[str], env: dict[str, str], log_path: Path, pipe: bool = False) -> None:
        self.name = name
        self.log_path = log_path
        self.log_file = open(log_path, "w", buffering=1)  # noqa: SIM115 - closed in close()
        self.proc = subprocess.Popen(argv, env=env, stdin=subprocess.DEVNULL, start_new_session=True,
                                     stdout=subprocess.PIPE if pipe else self.log_file, stderr=subprocess.STDOUT,
                                     text=True, bufsize=1)

    def interrupt(self, timeout_s: float = STOP_TIMEOUT_S) -> int:
        """SIGINT to the group, then SIGKILL if it does not end in time."""
        if self.proc.poll() is None:
            try:
                os.killpg(self.proc.pid, signal.SIGINT)
                self.proc.wait(timeout=timeout_s)
            except ProcessLookupError:
                pass
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait(timeout=5.0)
        return self.proc.wait()

    def tail(self, lines: int = 15) -> str:
        try:
            return "\n".join(self.log_path.read_text(errors="replace").splitlines()[-lines:])
        except OSError:
            return ""

    def close(self) -> None:
        self.log_file.close()


class _Progress:
    """A one-line progress bar (stderr); on a non-terminal, a line every 10 %."""

    def __init__(self, label: str, total_s: float, stream: IO[str] = sys.stderr) -> None:
        self.label, self.total_s, self.stream = label, max(total_s, 1e-9), stream
        self.tty = stream.isatty()
        self.t0 = time.monotonic()
        self._last_decile = -1

    def update(self, t_s: float) -> None:
        frac = min(max(t_s / self.total_s, 0.0), 1.0)
        wall = time.monotonic() - self.t0
        speed = t_s / wall if wall > 0 else 0.0
        if self.tty:
            bar = "#" * int(frac * 30)
            self.stream.write(f"\r{self.label} [{bar:<30}] {frac * 100:5.1f} %  t = {t_s:7.1f} s  ({speed:4.1f}x real time)")
            self.stream.flush()
        elif int(frac * 10) > self._last_decile:
            self._last_decile = int(frac * 10)
            self.stream.write(f"{self.label}: {frac * 100:5.1f} %  t = {t_s:7.1f} / {self.total_s:.0f} s  "
                              f"({speed:.1f}x real time)\n")
            self.stream.flush()

    def done(self) -> None:
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()


def _loaded(option: str, value: str, load):
    """``load(value)``, or DemoInputError naming ``option`` and why (one line)."""
    try:
        return load(value)
    except Exception as exc:  # noqa: BLE001 - CycleError, ParameterError and friends, reported as one line
        raise DemoInputError(f"{option} {bounded_repr(value)}: {exc}") from None


def _bag_name(name: str) -> str:
    """A bag folder name that stays inside --out: one path component, not '.' or '..'."""
    if name in (".", "..") or "/" in name or "\\" in name or "\0" in name or name != name.strip() or len(name) > 200:
        raise DemoInputError(f"--name {bounded_repr(name)} must be a plain folder name (no '/', not '.' or '..')")
    return name


def _remove_if_empty(bag: Path) -> bool:
    """Remove a bag folder this run created when it holds no message (a failed start)."""
    if not bag.is_dir():
        return False
    try:
        from hybrid_sim.bag.reader import read_bag_info

        if read_bag_info(bag).message_count > 0:
            return False
    except Exception:  # noqa: BLE001 - unreadable: keep it only if it holds data
        if any(p.stat().st_size > 64 for p in bag.iterdir() if p.is_file()):
            return False
    shutil.rmtree(bag, ignore_errors=True)
    return True


def _follow_controller(proc: _Proc, progress: _Progress, state: dict) -> None:
    """Log the controller's output and follow its simulated time (``state["t_s"]``, s) on the bar."""
    assert proc.proc.stdout is not None
    for line in proc.proc.stdout:
        proc.log_file.write(line)
        for m in (PROGRESS_RE.search(line), DONE_RE.search(line)):  # the done line's time last
            if m:
                state["t_s"] = float(m.group(1))
                progress.update(state["t_s"])


def run_graph(args: argparse.Namespace) -> tuple[Path, float, float]:
    """Start the graph, wait for the controller, stop the rest. Returns (bag path, sim s, wall s)."""
    if not str(args.out).strip():
        raise DemoInputError("--out must name a folder (it is empty)")
    from hybrid_sim.cycles import load_cycle
    from hybrid_sim.model.params import load_params

    duration_s = float(_loaded("--cycle", args.cycle, load_cycle).duration_s)
    _loaded("--vehicle", args.vehicle, load_params)
    if args.domain_id is not None and not 0 <= args.domain_id <= DOMAIN_IDS[-1]:
        raise DemoInputError(f"--domain-id {args.domain_id}: not a ROS domain id (0..{DOMAIN_IDS[-1]})")
    stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    name = _bag_name(args.name) if args.name else f"demo_{Path(args.cycle).stem}_{Path(args.vehicle).stem}_{stamp}"
    out = Path(args.out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise DemoInputError(f"--out {bounded_repr(str(out))}: cannot create the folder ({exc.strerror})") from None
    bag = out / name
    if bag.exists():
        raise DemoInputError(f"bag folder {bag} exists already (choose another --name)")
    if (args.strategy == "dp") != bool(args.optimal):
        raise DemoInputError("--strategy dp needs --optimal FILE (hybrid-sim optimal --out FILE), and --optimal is only for dp")
    logs = out / f"{name}.logs"
    logs.mkdir(parents=True, exist_ok=True)
    if args.domain_id is None:
        env = isolated_env(fresh_domain=True)  # a domain no other run holds, for every node of this one
    else:
        env = isolated_env({**os.environ, DOMAIN_ENV: str(args.domain_id)})
    print(f"demo: {DOMAIN_ENV}={env[DOMAIN_ENV]}", file=sys.stderr)
    env["PYTHONUNBUFFERED"] = "1"
    params_file = find_param_file(args.vehicle)
    common = ["--ros-args"] + (["--params-file", str(params_file)] if params_file else [])
    common += ["-p", f"vehicle:={args.vehicle}"]
    timeout_s = args.timeout_s or (10.0 * duration_s + 120.0)

    procs: list[_Proc] = []
    failed = False
    t_start = time.monotonic()
    state = {"t_s": 0.0}
    try:
        procs.append(_Proc("recorder", [_executable("recorder"), "--ros-args", "-p", f"bag_dir:={out}",
                                        "-p", f"name:={name}", "-p", "use_sim_time:=true"],
                           env, logs / "recorder.log"))
        procs.append(_Proc("powertrain", [_executable("powertrain"), *common, "-p", "mode:=lockstep",
                                          "-p", "lockstep_start_subscribers:=2", "-p", "lockstep_start_recorders:=1"],
                           env, logs / "powertrain.log"))
        strategy = ["-p", f"strategy:={args.strategy}"]
        if args.optimal:
            strategy += ["-p", f"optimal_trajectory:={Path(args.optimal).resolve()}"]
        controller = _Proc("controller", [_executable("controller"), *common, "-p", f"cycle:={args.cycle}", *strategy,
                                          "-p", "exit_when_done:=true", "-p", "start_subscribers:=1",
                                          "-p", f"progress_period_s:={max(duration_s / 200.0, 0.5)}"],
                           env, logs / "controller.log", pipe=True)
        procs.append(controller)
        progress = _Progress(f"demo {Path(args.cycle).stem}", duration_s)
        follower = threading.Thread(target=_follow_controller, args=(controller, progress, state), daemon=True)
        follower.start()
        while controller.proc.poll() is None:
            for p in procs[:2]:
                if p.proc.poll() is not None:
                    raise DemoError(f"{p.name} exited with code {p.proc.poll()} during the run:\n{p.tail()}")
            if time.monotonic() - t_start > timeout_s:
                raise DemoError(f"the run took longer than {timeout_s:.0f} s (--timeout-s); stopped at "
                                f"t = {state['t_s']:.1f} s of {duration_s:.0f} s")
            time.sleep(0.1)
        follower.join(timeout=5.0)
        progress.done()
        if controller.proc.poll() != 0:
            raise DemoError(f"controller exited with code {controller.proc.poll()}:\n{controller.tail()}")
        # the recorder may lag behind the graph: let it drain (the powertrain waits without a
        # controller, so nothing new arrives) before SIGINT closes the bag
        wait_until_quiet(bag, quiet_s=1.5, limit_s=120.0)
    except DemoError:
        failed = True
        raise
    finally:
        wall_s = time.monotonic() - t_start
        for p in reversed(procs):
            p.interrupt()  # a process that has exited is only reaped
        for p in procs:
            p.close()
        if failed and _remove_if_empty(bag):
            print(f"hybrid-sim demo: removed the empty bag folder {bag}", file=sys.stderr)
    rec = next(p for p in procs if p.name == "recorder")
    if rec.proc.poll() not in (0, None):
        raise DemoError(f"recorder exited with code {rec.proc.poll()}:\n{rec.tail()}")
    return bag, state["t_s"] or duration_s, wall_s


def main(args: argparse.Namespace) -> int:
    if not in_private_netns():
        print("hybrid-sim demo: note: not in a private network namespace; the nodes use the SHM-only DDS "
              "profile (run `bash tools/demo` or `python -m hybrid_sim.isolation hybrid-sim demo` for both)",
              file=sys.stderr)
    try:
        bag, sim_s, wall_s = run_graph(args)
    except DemoError as exc:
        print(f"hybrid-sim demo: error: {exc}", file=sys.stderr)
        return EXIT_INPUT if isinstance(exc, DemoInputError) else EXIT_FAILED
    print(f"demo: {sim_s:.1f} s of {args.cycle} simulated in {wall_s:.1f} s wall "
          f"({sim_s / wall_s if wall_s else 0.0:.1f}x real time); bag: {bag}")
    code = _completeness(bag)
    if args.no_summary:
        return code
    from hybrid_sim.analysis import analyze_bag, format_summary

    try:
        print(format_summary(analyze_bag(bag)))
    except Exception as exc:  # noqa: BLE001 - the run itself succeeded; say why there is no table
        print(f"demo: the bag {bag} could not be analysed: {exc}", file=sys.stderr)
        return EXIT_FAILED
    return code


def _completeness(bag: Path) -> int:
    """EXIT_INCOMPLETE (with the counts on stderr) when the recorder found messages missing."""
    from hybrid_sim.bag.errors import BagError
    from hybrid_sim.bag.loss import format_missing, missing_messages, unverified_topics

    try:
        missing = missing_messages(bag)
    except BagError as exc:
        print(f"hybrid-sim demo: error: the bag's metadata cannot be read: {exc}", file=sys.stderr)
        return EXIT_FAILED
    if missing is None:
        print(f"hybrid-sim demo: error: {bag} carries no loss accounting (recorder metadata missing)", file=sys.stderr)
        return EXIT_INCOMPLETE
    if missing:
        print(f"hybrid-sim demo: error: bag INCOMPLETE: {sum(missing.values())} messages published but not "
              f"recorded ({format_missing(missing)})", file=sys.stderr)
        return EXIT_INCOMPLETE
    foreign = unverified_topics(bag)
    if foreign:
        print(f"hybrid-sim demo: error: bag NOT VERIFIABLE: more than one publisher on {', '.join(foreign)} "
              "(the demo's graph has one per topic: another graph shares its ROS domain)", file=sys.stderr)
        return EXIT_INCOMPLETE
    return 0
