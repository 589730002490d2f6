"""The step kernel compiled by numba and the same functions run as Python give identical floats.

Both variants run the same command sequences (EV launches, engine cranking and firing, hard
braking to a stop, the sun lock, saturating commands that hit every clamp and the battery limits,
coasting and reversing) in separate interpreters, one with HYBRID_SIM_JIT=0; every field of every
State must be equal, bit for bit."""

from __future__ import annotations

import json
import os
import subprocess
import sys

from hybrid_sim.model import kernel

SCRIPT = r'''
import dataclasses, json, random, sys, warnings
from hybrid_sim.model import Command, Powertrain, kernel, load_params
from hybrid_sim.model.params import ParameterWarning
warnings.simplefilter("ignore", ParameterWarning)

def commands(seed, periods):
    rng = random.Random(seed)
    for k in range(periods):
        phase = (k // 40) % 6
        if phase == 0:
            yield Command(0.0, 0.0, rng.uniform(50, 300))
        elif phase == 1:
            yield Command(rng.uniform(0, 100), rng.uniform(-60, 60), rng.uniform(-50, 200))
        elif phase == 2:
            yield Command(0.0, 0.0, rng.uniform(-200, 0), rng.uniform(500, 3000) if k % 7 else 1e5)
        elif phase == 3:
            yield Command(rng.uniform(0, 120), 0.0, rng.uniform(0, 100), 0.0, True)
        elif phase == 4:
            yield Command(rng.uniform(-10, 200), rng.uniform(-500, 500), rng.uniform(-500, 500),
                          rng.uniform(0, 50), rng.random() < 0.2)
        else:
            yield Command(0.0, rng.uniform(-20, 20), rng.uniform(-150, 20), 0.0)

states = []
for vehicle in ("prius_gen2", "prius_gen4"):
    for seed, (speed, soc) in enumerate(((0.0, 0.6), (5.0, 0.41), (20.0, 0.79))):
        pt = Powertrain(load_params(vehicle))
        pt.reset(speed_mps=speed, soc=soc)
        for cmd in commands(seed, 480):
            s = dataclasses.asdict(pt.advance(cmd, 10))
            states.append({k: (repr(v) if isinstance(v, float) else v) for k, v in s.items()
                           if k != "ledger"} | {"ledger": {k: repr(v) for k, v in s["ledger"].items()}})
json.dump({"jit": kernel.jit_enabled(), "states": states}, sys.stdout)
'''


def _run(jit: bool) -> dict:
    env = dict(os.environ, HYBRID_SIM_JIT="1" if jit else "0")
    done = subprocess.run([sys.executable, "-c", SCRIPT], env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    return json.loads(done.stdout)


def test_numba_is_available_so_the_kernel_is_compiled() -> None:
    import numba  # noqa: F401  (a declared dependency: its absence is a failure, not a skip)

    assert kernel.jit_enabled() or os.environ.get("HYBRID_SIM_JIT") == "0"


def test_compiled_and_interpreted_kernels_give_identical_states() -> None:
    compiled, interpreted = _run(True), _run(False)
    assert compiled["jit"] is True and interpreted["jit"] is False
    a, b = compiled["states"], interpreted["states"]
    assert len(a) == len(b) == 2 * 3 * 480
    # the sequences exercise what the kernel does besides free motion
    assert any(s["engine_held"] for s in a) and any(s["engine_fuelled"] for s in a)
    assert any(s["mg1_locked"] for s in a) and any(s["wheel_held"] for s in a)
    assert {c for s in a for c in s["clamped"]} == {"battery_power", "brake_nm", "engine_nm", "mg1_nm", "mg2_nm"}
    differing = [(k, s["steps"]) for k, (s, t) in enumerate(zip(a, b)) if s != t]
    assert not differing, f"{len(differing)} states differ, first at {differing[:3]}"


def test_map_evaluation_with_a_cell_hint_gives_the_bisection_cell_and_value() -> None:
    """kernel.map2_near tries a hinted grid cell first: whatever the hint (none, right, wrong, the
    last cell, out of range), the cell and the value are the bisection's, bit for bit, at points
    inside, on the grid lines, on the edges and outside the grid."""
    import random

    import numpy as np

    from hybrid_sim.model import maps

    xs = [0.0, 50.0, 120.0, 200.0, 310.0, 400.0]
    ys = [-60.0, -20.0, 0.0, 15.0, 60.0]
    rng = random.Random(3)
    z = [[rng.uniform(-5.0, 900.0) for _ in ys] for _ in xs]
    packed = maps.as_kernel_array(maps.pack(xs, ys, z))
    points = [(rng.uniform(-50.0, 450.0), rng.uniform(-80.0, 80.0)) for _ in range(300)]
    points += [(x, y) for x in xs for y in ys] + [(-1.0, -70.0), (400.0, 60.0), (1e9, -1e9)]
    for x, y in points:
        bisected, i, j = kernel.map2_near(packed, 0, x, y, -1, -1)
        assert 0 <= i <= len(xs) - 2 and 0 <= j <= len(ys) - 2
        assert xs[i] <= min(max(x, xs[0]), xs[-1]) and ys[j] <= min(max(y, ys[0]), ys[-1])
        assert bisected == kernel.map2(packed, 0, x, y)
        for gi in (-1, 0, i - 1, i, i + 1, len(xs) - 2, len(xs) - 1, 99):
            for gj in (-1, 0, j, j + 1, len(ys) - 2, 99):
                value, hi, hj = kernel.map2_near(packed, 0, x, y, gi, gj)
                assert (hi, hj) == (i, j)
                assert np.float64(value).tobytes() == np.float64(bisected).tobytes()
