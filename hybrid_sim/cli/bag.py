"""``hybrid-sim bag repair|info BAG``: bag maintenance without ROS (docs/bags.md)."""

from __future__ import annotations

import argparse
import json

from hybrid_sim.bag.errors import BagError

from hybrid_sim.cli import fail


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="action", metavar="ACTION", required=True)
    rep = sub.add_parser("repair", help="rebuild the summary, indexes and metadata.yaml of a bag cut short by a crash")
    rep.add_argument("bag", help="bag folder or .mcap file")
    rep.add_argument("--no-backup", action="store_true", help="do not keep the original file as <file>.orig (numbered .orig.N when one exists)")
    rep.add_argument("--force", action="store_true", help="rewrite the file even if it is complete")
    info = sub.add_parser("info", help="print what a bag holds")
    info.add_argument("bag", help="bag folder or .mcap file")
    info.add_argument("--json", action="store_true", help="print one JSON object")


def _repair(args: argparse.Namespace) -> int:
    from hybrid_sim.bag.repair import repair_bag

    result = repair_bag(args.bag, keep_original=not args.no_backup, force=args.force)
    for note in result.notes:
        print(f"note: {note}")
    if result.was_complete and not result.rewritten:
        print(f"{result.mcap_path}: complete ({result.messages} messages); metadata.yaml rewritten")
        return 0
    expected = f" of {result.summary_message_count} in the original summary" if result.summary_message_count else ""
    print(f"{result.mcap_path}: {'rewritten' if result.was_complete else 'repaired'}: "
          f"{result.messages} messages{expected} kept from {result.chunks_read} chunks; "
          f"{len(result.dropped)} damaged region(s), {result.dropped_bytes} bytes dropped")
    for region in result.dropped:
        lost = sum(region.lost_messages.values())
        lost_text = f", {lost} messages by its index" if lost else ""
        print(f"  dropped bytes {region.start}-{region.end} ({region.size} bytes{lost_text}): {region.reason}")
    if result.orphan_messages:
        print(f"  {result.orphan_messages} messages dropped: their channel record was lost")
    if result.backup_path is not None:
        print(f"original kept as {result.backup_path}")
    if result.metadata_backup_path is not None:
        print(f"previous metadata.yaml kept as {result.metadata_backup_path}")
    print(f"wrote {result.mcap_path.parent / 'metadata.yaml'}")
    return 0


def _info(args: argparse.Namespace) -> int:
    from hybrid_sim.bag.reader import read_bag_info

    info = read_bag_info(args.bag)
    duration_s = (info.end_ns - info.start_ns) / 1e9 if info.start_ns is not None and info.end_ns is not None else 0.0
    if args.json:
        print(json.dumps({
            "file": str(info.mcap_path),
            "complete": info.complete,
            "problem": info.problem,
            "profile": info.profile,
            "library": info.library,
            "messages": info.message_count,
            "chunks": info.chunks,
            "start_ns": info.start_ns,
            "end_ns": info.end_ns,
            "duration_s": duration_s,
            "topics": {t: {"type": ty, "count": info.message_counts.get(t, 0)} for t, ty in info.topics.items()},
            "has_metadata_yaml": info.metadata_yaml is not None,
        }, indent=2))
        return 0
    print(f"File:      {info.mcap_path} ({info.file_size} bytes, profile {info.profile!r}, library {info.library!r})")
    print(f"Complete:  {'yes' if info.complete else 'NO - ' + (info.problem or '?') + ' (run hybrid-sim bag repair)'}")
    print(f"Messages:  {info.message_count} in {info.chunks} chunks, duration {duration_s:.3f} s")
    print(f"metadata.yaml: {'present' if info.metadata_yaml is not None else 'missing'}")
    width = max((len(t) for t in info.topics), default=0)
    for topic, type_name in info.topics.items():
        print(f"  {topic:<{width}}  {type_name:<36} {info.message_counts.get(topic, 0):>8}")
    return 0


def main(args: argparse.Namespace) -> int:
    try:
        return _repair(args) if args.action == "repair" else _info(args)
    except BagError as exc:
        return fail(f"bag {args.action}", str(exc))
