#!/usr/bin/env python3
"""Micro-experiment: the controller node's own ``main()`` with ``/controller/target_speed`` not
published, i.e. one controller message fewer per control period besides the torque command: what
folding target_speed and demand into one message would save (the one message left, a
WrenchStamped, is about the size the folded one would be). Used by ``bench_lockstep.py --controller
fold``; run only through it (it re-execs itself isolated if started alone). Not for real runs: the
bag then lacks the target speed.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from _common import ensure_isolated  # noqa: E402


def main() -> int:
    ensure_isolated()
    from hybrid_sim.nodes import controller_node

    original = controller_node.ControllerNode.__init__

    def init_without_target(self, *args, **kwargs) -> None:
        original(self, *args, **kwargs)
        self.pub_target.publish = lambda _msg: None  # the publisher stays (the start handshake counts it)

    controller_node.ControllerNode.__init__ = init_without_target
    return controller_node.main()


if __name__ == "__main__":
    sys.exit(main())
