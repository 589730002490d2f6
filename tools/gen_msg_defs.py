#!/usr/bin/env python3
"""Regenerate ``msg_defs/`` from the installed ROS messages.

For every type in ``hybrid_sim.interface.topics.TOPIC_TYPES`` it writes ``msg_defs/<pkg>__msg__<Type>.msg``,
the concatenated definition exactly as rosbag2 Jazzy builds it (see ``hybrid_sim.bag.msgdefs``).
The RIHS01 hashes come from rosbags (``hybrid_sim.bag.msgdefs.type_hash``).
The ``.msg`` files are found under ``$AMENT_PREFIX_PATH/share`` (a sourced ROS) or
``sys.prefix/share`` (the PyPI wheels).

    python tools/gen_msg_defs.py            # rewrite the files
    python tools/gen_msg_defs.py --check    # exit 1 if they differ from the installed ROS
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from hybrid_sim.bag import msgdefs  # noqa: E402
from hybrid_sim.interface.topics import TOPIC_TYPES  # noqa: E402

MSG_DEFS = ROOT / "msg_defs"


def expected_files() -> dict[Path, bytes]:
    types = sorted(set(TOPIC_TYPES.values()))
    out: dict[Path, bytes] = {}
    for type_name in types:
        out[MSG_DEFS / msgdefs.definition_file_name(type_name)] = msgdefs.installed_full_text(type_name).encode()
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="only compare, exit 1 on a difference")
    args = parser.parse_args(argv)
    files = expected_files()
    differing = [p for p, data in files.items() if not p.is_file() or p.read_bytes() != data]
    if args.check:
        for path in differing:
            print(f"differs from the installed ROS: {path.relative_to(ROOT)}")
        return 1 if differing else 0
    MSG_DEFS.mkdir(exist_ok=True)
    stale = {p for p in MSG_DEFS.glob("*.msg")} - set(files)
    for path in stale:
        path.unlink()
        print(f"removed {path.relative_to(ROOT)}")
    for path in differing:
        path.write_bytes(files[path])
        print(f"wrote {path.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
