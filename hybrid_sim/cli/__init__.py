"""``hybrid-sim`` command line: one subcommand per module in this package.

Each subcommand module defines ``add_arguments(parser)`` and ``main(args) -> int`` (exit status 2 with
a one-line error, :func:`fail`, on bad input). Modules are imported lazily: ``analyze`` never imports rclpy.
"""

from __future__ import annotations

import argparse
import importlib
import sys

# subcommand (the module hybrid_sim.cli.<subcommand>) -> one-line help
SUBCOMMANDS: dict[str, str] = {
    "demo": "run the ROS graph in lockstep over a drive cycle and print a summary",
    "run": "run a drive cycle (headless, without ROS, with --headless)",
    "sweep": "run a parameter sweep spec on Dask: one headless run and one table row per point",
    "optimal": "the fuel floor of a cycle by dynamic programming (--out FILE: the optimal trajectory)",
    "analyze": "summarise a recorded bag (table, --json, --report DIR)",
    "replay": "republish a bag's messages on their topics",
    "export": "export a bag's topics to CSV files",
    "bag": "bag maintenance (repair)",
}


def fail(command: str, message: str) -> int:
    """Say ``hybrid-sim COMMAND: error: MESSAGE`` on stderr (one line); returns the exit status, 2."""
    print(f"hybrid-sim {command}: error: {message}", file=sys.stderr)
    return 2


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = argparse.ArgumentParser(prog="hybrid-sim", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, help_text in SUBCOMMANDS.items():
        sub.add_parser(name, help=help_text, add_help=False)
    if not argv or argv[0] not in SUBCOMMANDS:
        parser.parse_args(argv or ["--help"])
        return 2
    name = argv[0]
    module = importlib.import_module(f"hybrid_sim.cli.{name}")
    sub_parser = argparse.ArgumentParser(prog=f"hybrid-sim {name}", description=SUBCOMMANDS[name])
    module.add_arguments(sub_parser)
    args = sub_parser.parse_args(argv[1:])
    try:
        return int(module.main(args) or 0)
    except BrokenPipeError:  # e.g. `hybrid-sim analyze --json BAG | head`: the reader left, not an error
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


if __name__ == "__main__":
    sys.exit(main())
