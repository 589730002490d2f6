"""``hybrid-sim run --headless``: a drive cycle with the model and the controller in this process,
without ROS, as the lockstep graph runs it (docs/control.md); the ROS graph is ``hybrid-sim demo``."""

from __future__ import annotations

import argparse
import contextlib
import functools
import gc
import json
import sys
from collections.abc import Iterator
from pathlib import Path

from hybrid_sim.cli import fail


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--cycle", default="udds",
                        help="shipped cycle (udds, hwfet, nedc, wltc), scenario (accel_0_100, cruise_120, "
                             "reverse) or a CSV path with columns time_s,speed_mps (default: udds)")
    parser.add_argument("--vehicle", default="prius_gen2",
                        help="shipped parameter set (prius_gen2, prius_gen4) or a YAML path (default: prius_gen2)")
    parser.add_argument("--headless", action="store_true", help="run in-process without ROS")
    parser.add_argument("--out", metavar="DIR", help="write the run as a rosbag2 MCAP bag folder DIR")
    parser.add_argument("--bag-compression", metavar="NAME",
                        help="MCAP chunk compression of --out: zstd_fast (rosbag2's preset: zstd level -5), zstd "
                             "(level 3, the recorder's), lz4 or none (default: zstd_fast)")
    parser.add_argument("--soc-balance", action="store_true",
                        help="re-run until |ΔSOC| < 0.5 %% (or correct the fuel) and report SOC-balanced economy")
    parser.add_argument("--strategy", choices=("rule", "ecms", "dp"), default="rule",
                        help="energy management: rule-based, A-ECMS, or dp (follow the optimal trajectory of "
                             "--optimal FILE, else computed now by `hybrid-sim optimal`'s DP) (default: rule)")
    parser.add_argument("--optimal", metavar="FILE", help="optimal trajectory for --strategy dp (from `hybrid-sim optimal --out`)")
    parser.add_argument("--soc0", type=float, default=None, help="initial SOC 0..1 (default: the controller's target)")
    parser.add_argument("--dt", type=float, default=None, metavar="SECONDS",
                        help="physics step of the headless run, a whole fraction of the 10 ms control period "
                             "(default 0.001, as the powertrain node; 0.01 for batch work)")
    parser.add_argument("--window", nargs=2, type=float, metavar=("START_S", "END_S"),
                        help="run only this part of the cycle (re-based to start at 0 s)")
    parser.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    parser.add_argument("--quiet", action="store_true", help="no progress line")


def load_cycle_and_vehicle(args: argparse.Namespace, fail):
    """(cycle, params) from ``--cycle`` (with ``--window``) and ``--vehicle``, or the exit status of
    ``fail(message)`` (one line naming what was wrong). Shared by ``run`` and ``optimal``."""
    from hybrid_sim.cycles import CycleError, load_cycle
    from hybrid_sim.model import ModelError, load_params

    try:
        cycle = load_cycle(args.cycle)
        if getattr(args, "window", None):
            cycle = cycle.window(*args.window)
    except CycleError as exc:
        return fail(str(exc))
    try:
        params = load_params(args.vehicle)
    except ModelError as exc:
        return fail(str(exc).splitlines()[0] if str(exc) else exc.__class__.__name__)
    except (OSError, ValueError) as exc:
        return fail(f"cannot load vehicle {args.vehicle!r}: {exc}")
    return cycle, params


_fail = functools.partial(fail, "run")


@contextlib.contextmanager
def _imports_frozen() -> Iterator[None]:
    """The cyclic garbage collector paused during the run's imports (numpy's and numba's ~10⁵ long-lived
    objects), which are then frozen (``gc.freeze``) so that later collections do not scan them again."""
    paused = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        gc.freeze()
        if paused:
            gc.enable()


def main(args: argparse.Namespace) -> int:
    if not args.headless:
        print("hybrid-sim run: without --headless this needs the ROS graph; use `hybrid-sim demo` for the "
              "lockstep ROS run, or add --headless to run in-process.", file=sys.stderr)
        return 2
    with _imports_frozen():
        from hybrid_sim.model import ModelError
        from hybrid_sim.sim.headless import DEFAULT_DT_S, run_headless, soc_balanced, steps_per_period

    if args.soc0 is not None and not (0.0 < args.soc0 < 1.0):
        return _fail(f"--soc0 must be between 0 and 1, got {args.soc0}")
    dt_s = DEFAULT_DT_S if args.dt is None else args.dt
    try:
        steps_per_period(dt_s)
    except ValueError as exc:
        return _fail(f"--dt: {exc}")
    loaded = load_cycle_and_vehicle(args, _fail)
    if isinstance(loaded, int):
        return loaded
    cycle, params = loaded
    if args.out and args.soc_balance:
        return _fail("--out and --soc-balance cannot be combined (the bag records one run)")
    if args.bag_compression and not args.out:
        return _fail("--bag-compression is for --out")

    from hybrid_sim.control.controller import ControllerSettings
    from hybrid_sim.control.energy import EnergyParams

    settings = ControllerSettings(energy=EnergyParams(strategy=args.strategy))
    trajectory = None
    if args.strategy == "dp":
        from hybrid_sim.optimal import Trajectory, TrajectoryError, solve

        if args.soc_balance:
            return _fail("--strategy dp follows one trajectory from its start SOC; --soc-balance does not apply")
        try:
            if args.optimal:
                trajectory = Trajectory.read(args.optimal)
            else:
                soc0 = settings.energy.soc_target if args.soc0 is None else args.soc0
                trajectory = solve(params, cycle, soc_start=soc0)
        except (TrajectoryError, ValueError) as exc:
            return _fail(str(exc))
        if abs(trajectory["t_s"][-1] - cycle.duration_s) > 1e-6:
            return _fail(f"the optimal trajectory lasts {trajectory['t_s'][-1]:.0f} s, the cycle {cycle.duration_s:.0f} s")
    elif args.optimal:
        return _fail("--optimal FILE is for --strategy dp")

    def progress(t: float, dur: float) -> None:
        if not args.quiet and not args.json:
            print(f"\r  {t:7.1f} / {dur:.0f} s", end="", file=sys.stderr, flush=True)

    writer = None
    if args.out:
        from hybrid_sim.bag.errors import BagError
        from hybrid_sim.sim.headless import HEADLESS_COMPRESSION, BagSink

        try:
            writer = BagSink(Path(args.out), params, settings,
                             compression=args.bag_compression or HEADLESS_COMPRESSION)
        except BagError as exc:
            return _fail(str(exc))
    try:
        if args.soc_balance:
            result = soc_balanced(params, cycle, settings=settings, progress=progress, dt_s=dt_s)
        else:
            result = run_headless(params, cycle, settings=settings, soc0=args.soc0, sink=writer, progress=progress,
                                  trajectory=trajectory, dt_s=dt_s)
    except ModelError as exc:
        return _fail(str(exc).splitlines()[0])
    finally:
        if writer is not None:
            writer.close()
    if not args.quiet and not args.json:
        print("", file=sys.stderr)
    s = result.summary
    if args.json:
        from hybrid_sim.analysis.metrics import jsonable

        print(json.dumps(jsonable(s), sort_keys=True))
    else:
        from hybrid_sim.analysis import format_summary
        from hybrid_sim.analysis.summary import result_from_summary

        print(format_summary(result_from_summary(s)))
        print(f"wall time: {result.wall_s:.1f} s" + (f"; bag: {args.out}" if args.out else ""))
    return 0

