"""``hybrid-sim export BAG --csv DIR [--topic T ...]``: one CSV per topic (docs/analysis.md, "Export")."""

from __future__ import annotations

import argparse

from hybrid_sim.cli import fail


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("bag", help="rosbag2 bag folder (metadata.yaml + .mcap) or a bare .mcap file")
    parser.add_argument("--csv", metavar="DIR", required=True, help="folder for the CSV files (created)")
    parser.add_argument("--topic", action="append", metavar="TOPIC",
                        help="export only this topic (repeatable); default: every topic")
    parser.add_argument("--allow-truncated", action="store_true",
                        help="export a bag without a summary (recorder killed) up to its last complete chunk")


def main(args: argparse.Namespace) -> int:
    from hybrid_sim.analysis import AnalysisError
    from hybrid_sim.analysis.export import export_csv

    try:
        written = export_csv(args.bag, args.csv, topics=args.topic, allow_truncated=args.allow_truncated)
    except AnalysisError as exc:
        return fail("export", str(exc))
    except OSError as exc:
        return fail("export", f"{exc.filename or args.csv}: {exc.strerror}")
    if not written:
        return fail("export", f"{args.bag}: no topics to export")
    for topic, path in written.items():
        print(f"{topic} -> {path}")
    return 0
