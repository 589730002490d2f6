"""``hybrid-sim analyze BAG [--json] [--report DIR]``: summarise a recorded run (docs/analysis.md)."""

from __future__ import annotations

import argparse
import json
import sys

from hybrid_sim.cli import fail


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("bag", help="rosbag2 bag folder (metadata.yaml + .mcap) or a bare .mcap file")
    parser.add_argument("--json", action="store_true", help="print the figures as one JSON object")
    parser.add_argument("--report", metavar="DIR", help="write PNG plots and a self-contained report.html to DIR")
    parser.add_argument("--optimal", nargs="?", const="", default=None, metavar="FILE",
                        help="score the run against the fuel floor: the optimal trajectory FILE (hybrid-sim optimal --out), "
                             "or without FILE the DP computed now for the speed trace the car drove")
    parser.add_argument("--vehicle", metavar="NAME",
                        help="vehicle parameter set for --optimal when the bag does not name one (shipped name or YAML path)")
    parser.add_argument("--allow-truncated", action="store_true",
                        help="analyse a bag without a summary (recorder killed) up to its last complete chunk")


def main(args: argparse.Namespace) -> int:
    from hybrid_sim.interface import topics
    from hybrid_sim.analysis import AnalysisError, compute, format_summary, load_run
    from hybrid_sim.bag.errors import BagError
    from hybrid_sim.bag.loss import format_missing, missing_messages, unverified_topics

    try:
        extra = (topics.TORQUE_CMD,) if args.report else ()
        run = load_run(args.bag, extra_topics=extra, allow_truncated=args.allow_truncated)
        res = compute(run)
        optimal = None
        if args.optimal is not None:
            from hybrid_sim.optimal.score import score

            optimal = score(run, res, args.optimal, args.vehicle)
        report_path = None
        if args.report:
            from hybrid_sim.analysis.report import write_report

            report_path = write_report(run, args.report, res, optimal)
    except AnalysisError as exc:
        return fail("analyze", str(exc))
    except OSError as exc:
        return fail("analyze", f"{exc.filename or args.bag}: {exc.strerror}")
    if res.truncated:
        print(f"hybrid-sim analyze: warning: {args.bag}: truncated file read up to its last complete chunk",
              file=sys.stderr)
    # the recorder's loss accounting in metadata.yaml: the messages published but not recorded (None: no
    # accounting) and the topics with several publishers, whose loss could not be counted
    try:
        missing, unverified = missing_messages(args.bag), unverified_topics(args.bag)
    except BagError:
        missing, unverified = None, []
    if missing:
        print(f"hybrid-sim analyze: warning: {args.bag}: INCOMPLETE bag: {sum(missing.values())} messages were "
              f"published but not recorded ({format_missing(missing)})", file=sys.stderr)
    if unverified:
        print(f"hybrid-sim analyze: warning: {args.bag}: more than one publisher on {', '.join(unverified)}: "
              "their completeness cannot be verified", file=sys.stderr)
    if args.json:
        figures = res.to_json_dict()
        figures["missing_messages"] = missing  # None: the bag carries no loss accounting
        figures["unverified_topics"] = unverified
        figures.update(optimal[0] if optimal else {})
        print(json.dumps(figures, indent=2, sort_keys=False))
    else:
        state = "n/a (no loss accounting)" if missing is None else (
            f"INCOMPLETE: {format_missing(missing)} missing" if missing else
            f"complete where verifiable (several publishers on {', '.join(unverified)})" if unverified else
            "complete (every published message recorded)")
        print(format_summary(res, [("completeness", state)]))
        if optimal is not None:
            from hybrid_sim.analysis.report import format_optimal

            print(format_optimal(optimal[0]))
        if report_path is not None:
            print(f"report: {report_path}")
    return 0
