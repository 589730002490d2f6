"""Repro of the open lockstep start-up bug (RELIABILITY.md, bug 3): the recorder and the powertrain
are up first, the controller starts last (the powertrain starts t = 0 as soon as it sees it). The
bag should hold every period of every topic from t = 0; today the first commands (and sometimes the
first /clock or battery message) are missing because nobody waits for the recorder to match the
controller's publishers.

    python -m hybrid_sim.isolation python tests/reliability/repro/check_lockstep_start.py

Exit 0 when every topic starts at t = 0 with no hole; 1 otherwise (prints the first stamps).
Not a pytest test on purpose (it fails until the start-up handshake is fixed).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[2]
sys.path[:0] = [str(REPO), str(HERE.parent)]


def main() -> int:
    from hybrid_sim.bag.reader import iter_messages
    from hybrid_sim.isolation import assert_isolated
    from reliability_helpers import SHORT_CYCLE, ros_argv, ros_env, write_cycle

    assert_isolated()
    work = Path(tempfile.mkdtemp(prefix="lockstep_start_"))
    cycle = write_cycle(work / "short.csv", SHORT_CYCLE)
    env = ros_env()
    procs = []

    def start(argv):
        procs.append(subprocess.Popen(argv, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                      start_new_session=True))
        return procs[-1]

    try:
        rec = start(ros_argv("recorder", bag_dir=str(work), name="bag"))
        pt = start(ros_argv("powertrain", mode="lockstep", lockstep_start_subscribers=2))
        time.sleep(2.0)
        ctl = start(ros_argv("controller", cycle=str(cycle), progress_period_s=0.0))
        ctl.wait(timeout=120)
        os.killpg(pt.pid, signal.SIGINT)
        pt.wait(timeout=20)
        time.sleep(2.0)
        os.killpg(rec.pid, signal.SIGINT)
        rec.wait(timeout=20)
    finally:
        for p in procs:
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGKILL)
    first: dict[str, int] = {}
    counts: dict[str, int] = {}
    for m in iter_messages(work / "bag", decode=False):
        if m.topic == "/controller/regime":
            continue
        first.setdefault(m.topic, m.publish_time_ns)
        counts[m.topic] = counts.get(m.topic, 0) + 1
    bad = {t: f"first at {s / 1e9:.2f} s, {counts[t]} messages" for t, s in first.items() if s != 0}
    print(f"bag {work / 'bag'}: {counts}")
    print("late topics:", bad or "none")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
