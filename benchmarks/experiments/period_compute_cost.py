#!/usr/bin/env python3
"""Micro-experiment: the CPU of one lockstep control period without ROS, split as the nodes spend
it: the controller's observation (``observation_from_messages``) and ``Controller.command``, the
nine encodes of a period (``Encoder``), and the powertrain loop's ``advance_period`` (10 model steps
at 1 kHz). Thread CPU over the first 120 s of UDDS, prius_gen2.

    python benchmarks/experiments/period_compute_cost.py [TREE ...]

Each TREE (a checkout, default this one) is measured in a child process, in the order given: pass
two checkouts twice each (A B A B) to compare commits under the same load.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

CHILD = r'''
import sys, time
from hybrid_sim.control.controller import Controller, ControllerSettings
from hybrid_sim.control.observation import observation_from_messages
from hybrid_sim.cycles import load_cycle
from hybrid_sim.interface import topics
from hybrid_sim.interface.encoder import Encoder
from hybrid_sim.interface.messages import battery_message, command_efforts, joint_state_message
from hybrid_sim.model import Powertrain, load_params
from hybrid_sim.sim.loop import LoopConfig, PowertrainLoop

p = load_params("prius_gen2")
ctrl = Controller(p, load_cycle("udds").window(0.0, 120.0), ControllerSettings())
loop = PowertrainLoop(Powertrain(p, dt_s=0.001), LoopConfig(mode="lockstep"))
enc = Encoder(p)
t = [0.0, 0.0, 0.0, 0.0]
n = 0
while True:
    s, stamp = loop.state, loop.stamp_ns
    a = time.thread_time()
    obs = observation_from_messages(joint_state_message(s, stamp), battery_message(s, p, stamp), ctrl.wheel_radius_m)
    b = time.thread_time()
    cmd, out = ctrl.command(obs)
    c = time.thread_time()
    for data in (enc.torque_cmd(cmd, stamp), enc.target_speed(out, stamp), enc.demand(out, stamp), enc.clock(stamp),
                 enc.battery(s, stamp), enc.odometry(s, stamp), enc.fuel(s, stamp), enc.ledger(s, stamp),
                 enc.joint_states(s, stamp)):
        pass
    d = time.thread_time()
    n += 1
    if out.done:
        break
    loop.offer_command(topics.COMMAND_NAMES, command_efforts(cmd), stamp)
    loop.advance_period()
    e = time.thread_time()
    for i, dt in enumerate((b - a, c - b, d - c, e - d)):
        t[i] += dt
print(f"{n} periods, CPU per period: observation {t[0] / n * 1e6:.0f} us, Controller.command {t[1] / n * 1e6:.0f} us, "
      f"9 encodes {t[2] / n * 1e6:.0f} us, advance_period {t[3] / n * 1e6:.0f} us")
'''


def main(argv: list[str]) -> int:
    trees = [Path(a).resolve() for a in argv] or [Path(__file__).resolve().parents[2]]
    for tree in trees:
        head = subprocess.run(["git", "-C", str(tree), "log", "--oneline", "-1"], capture_output=True, text=True)
        out = subprocess.run([sys.executable, "-c", CHILD], cwd=tree, capture_output=True, text=True,
                             env={"PYTHONPATH": str(tree), "PATH": "/usr/bin:/bin"})
        line = (out.stdout.strip().splitlines() or [out.stderr.strip()[-300:]])[-1]
        print(f"{head.stdout.strip()[:40]}: {line}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
