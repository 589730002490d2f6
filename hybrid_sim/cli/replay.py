"""``hybrid-sim replay BAG [--rate R] [--clock]``: republish a bag's messages on their topics with their
recorded timing, from an rclpy node (run it under ``python -m hybrid_sim.isolation`` when testing)."""

from __future__ import annotations

import argparse
import sys

from hybrid_sim.cli import fail


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("bag", help="rosbag2 bag folder (metadata.yaml + .mcap) or a bare .mcap file")
    parser.add_argument("--rate", type=float, default=1.0, help="playback rate factor (default 1.0 = recorded timing)")
    parser.add_argument("--clock", action="store_true", help="publish /clock from the recorded log times")
    parser.add_argument("--topic", action="append", metavar="TOPIC", help="replay only this topic (repeatable)")
    parser.add_argument("--wait-subscribers", type=float, default=0.0, metavar="S",
                        help="wait up to S seconds for a subscriber on every topic before starting")


def main(args: argparse.Namespace) -> int:
    from hybrid_sim.analysis import AnalysisError

    if not args.rate > 0:
        return fail("replay", f"--rate must be > 0, got {args.rate}")
    try:
        from hybrid_sim.nodes.replay_node import replay  # rclpy only here

        sent = replay(args.bag, rate=args.rate, clock=args.clock, topics=args.topic,
                      wait_subscribers_s=args.wait_subscribers,
                      log=lambda m: print(m, file=sys.stderr))
    except AnalysisError as exc:
        return fail("replay", str(exc))
    print(f"replayed {sent} messages")
    return 0
