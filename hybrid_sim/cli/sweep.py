"""``hybrid-sim sweep SPEC.yaml --out DIR``: one headless run per point on Dask, one row each in
DIR/results.parquet and .csv, and a plot; exit status 0, 1 (points failed), 2 or 130 (interrupted) (docs/sweep.md)."""

from __future__ import annotations

import argparse
import functools
import sys

from hybrid_sim.cli import fail


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("spec", help="sweep spec YAML (grid and/or points; see examples/sweep.yaml)")
    parser.add_argument("--out", metavar="DIR", required=True,
                        help="output folder: results.parquet, results.csv, the plot, points/ (resume)")
    parser.add_argument("--scheduler", metavar="ADDRESS",
                        help="address of an existing Dask scheduler, e.g. tcp://127.0.0.1:8786 (default: an "
                             "embedded LocalCluster)")
    parser.add_argument("--workers", type=int, metavar="N",
                        help="worker processes of the embedded cluster (default: one per core)")
    parser.add_argument("--bag", action="store_true", help="record a bag per point under DIR/bags")
    parser.add_argument("--retry-failed", action="store_true", help="re-run the stored points that failed")
    parser.add_argument("--plot", metavar="FIGURE", help="the figure to plot (default: the spec's, else fuel_l_per_100km)")
    parser.add_argument("--x", metavar="INPUT", help="the input on the plot's x axis (default: the first swept)")
    parser.add_argument("--by", metavar="INPUT", help="one line per value of this input")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


_fail = functools.partial(fail, "sweep")


def main(args: argparse.Namespace) -> int:
    from hybrid_sim.sweep.runner import DEFAULT_FIGURE, default_plot, run_sweep
    from hybrid_sim.sweep.spec import SpecError, load_spec, parse_plot

    if args.workers is not None and args.workers < 1:
        return _fail(f"--workers must be >= 1, got {args.workers}")
    if args.workers is not None and args.scheduler:
        return _fail("--workers is for the embedded cluster; an external cluster has the workers it has")
    try:
        spec = load_spec(args.spec)
        plot = None
        if args.plot or args.x or args.by:
            base = spec.plot or default_plot(spec)
            plot = parse_plot({"figure": args.plot or (base.figure if base else DEFAULT_FIGURE),
                               "x": args.x or (base.x if base else None),
                               "by": args.by if args.by else (base.by if base and not args.x else None)},
                              spec.swept, spec.input_keys)
    except SpecError as exc:
        return _fail(str(exc))
    try:
        outcome = run_sweep(spec, args.out, scheduler=args.scheduler, workers=args.workers,
                            progress=not args.quiet, retry_failed=args.retry_failed, bag=args.bag or None, plot=plot)
    except TimeoutError as exc:  # before OSError, its base class
        where = f"scheduler {args.scheduler}" if args.scheduler else "the embedded cluster"
        return _fail(f"{where}: timed out ({exc or 'no answer'})")
    except OSError as exc:
        return _fail(f"{exc.filename or args.out}: {exc.strerror or exc or type(exc).__name__}")
    n = len(spec.points)
    ran = f"{outcome.ran} run on {outcome.workers} workers in {outcome.wall_s:.1f} s" if outcome.ran else "none run"
    print(f"points   {n} ({ran}, {outcome.skipped} already in {args.out})")
    print(f"failed   {outcome.errors}")
    for row in outcome.rows:
        if row["status"] != "ok":
            print(f"  point {row['index']}: {row['error']}")
    if outcome.parquet is not None and outcome.csv is not None:
        print(f"table    {outcome.parquet}  ({outcome.csv.name})")
    if outcome.plot is not None:
        print(f"plot     {outcome.plot}")
    if outcome.interrupted:
        print(f"interrupted: {len(outcome.missing)} points not run (re-run the same command to go on)", file=sys.stderr)
        return 130
    return 1 if outcome.errors else 0
