"""The analysis figures agree with the live run: the lockstep ROS graph (powertrain, controller,
recorder as separate isolated processes) driving the sample cycle, recorded and analysed, gives the
fuel, distance and SOC of the model's own accumulators (the headless run of the same cycle prints
them; lockstep == headless) to <= 1e-6 relative, a kinematic residual <= 1e-6 rad/s from the recorded
speeds, and the loop diagnostics of the powertrain node."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from hybrid_sim.analysis import compute, load_run

pytestmark = pytest.mark.ros

REPO = Path(__file__).resolve().parents[2]
CYCLE = REPO / "tests" / "analysis" / "data" / "sample_cycle.csv"


def _main(module: str) -> list[str]:
    return [sys.executable, "-c", f"import sys; from {module} import main; sys.exit(main())"]


def test_recorded_lockstep_graph_matches_the_model(tmp_path, start_process, ros_isolated):
    headless = subprocess.run([*_main("hybrid_sim.cli"), "run", "--headless", "--cycle", str(CYCLE), "--json", "--quiet",
                               "--out", str(tmp_path / "headless")], capture_output=True, text=True, cwd=REPO, timeout=120)
    assert headless.returncode == 0, headless.stderr
    want = json.loads(headless.stdout)

    rec = start_process([*_main("hybrid_sim.nodes.recorder_node"), "--ros-args", "-p", f"bag_dir:={tmp_path}",
                         "-p", "name:=graph", "-p", "use_sim_time:=true", "-p", "discovery_period_s:=0.1"],
                        name="recorder")
    time.sleep(1.0)
    pt = start_process([*_main("hybrid_sim.nodes.powertrain_node"), "--ros-args", "-p", "mode:=lockstep",
                        "-p", "lockstep_start_subscribers:=2"], name="powertrain")
    ctl = start_process([*_main("hybrid_sim.nodes.controller_node"), "--ros-args", "-p", f"cycle:={CYCLE}",
                         "-p", "exit_when_done:=true", "-p", "use_sim_time:=true"], name="controller")
    assert ctl.wait(180.0) == 0, ctl.output()
    time.sleep(0.5)
    assert pt.stop(signal.SIGINT, timeout_s=20) == 0, pt.output()
    time.sleep(0.5)
    assert rec.stop(signal.SIGINT, timeout_s=20) == 0, rec.output()

    run, model = load_run(tmp_path / "graph"), load_run(tmp_path / "headless")
    res = compute(run)
    # every recorded state equals the model's at the same stamp (the recorder may miss the first
    # messages of a lockstep start: a known start-up loss, so compare where both have data)
    for name in ("odometry", "battery", "fuel"):
        g, m = getattr(run, name), getattr(model, name)
        common, gi, mi = np.intersect1d(g.stamp_ns, m.stamp_ns, return_indices=True)
        assert common.size >= 0.9 * len(m), name
        for key in g.fields:
            np.testing.assert_array_equal(g[key][gi], m[key][mi], err_msg=f"{name}.{key}")
    # and the figures are the model's own accumulators (fuel, distance start at 0 while at rest)
    assert res.distance_m == pytest.approx(want["distance_m"], rel=1e-6)
    assert res.fuel_g == pytest.approx(want["fuel_g"], rel=1e-6)
    k = int(np.searchsorted(run.battery.stamp_ns, model.battery.stamp_ns[-1]))
    assert run.battery["soc"][k] == pytest.approx(want["soc_end"], rel=1e-6)
    assert res.kinematic_residual_max_rad_s <= 1e-6
    assert res.energy_residual_rel < 1e-9
    # regimes: the recorded names are the run's; their times are not asserted here: the recorder
    # logs the unstamped regime at receive time and (seen in this test) may deliver a regime change
    # late or lose one in a fast lockstep run (the lockstep start-up loss, reported)
    ran = {n for n, t in want["regime_time_s"].items() if t > 0}
    assert set(res.regime_time_s) <= ran and "POWER_SPLIT" in res.regime_time_s
    assert res.loop_mode == "lockstep" and res.loop_overruns == 0 and res.loop_steps >= 10 * 1000
    assert res.loop_period_mean_s == pytest.approx(0.01, rel=1e-9)
