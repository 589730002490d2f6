"""Round trip through the ROS graph: the sample bag replayed (``hybrid-sim replay --clock``) and
recorded by this project's recorder (use_sim_time) analyses to the same figures as the original:
payloads unchanged (Fast DDS may pad them to 4 bytes), log times on the replayed sim clock."""

from __future__ import annotations

import signal
import sys
from pathlib import Path

import pytest

from hybrid_sim.analysis import analyze_bag

pytestmark = pytest.mark.ros

REPO = Path(__file__).resolve().parents[2]
SAMPLE = REPO / "bags" / "sample"
CLI = [sys.executable, "-c", "import sys; from hybrid_sim.cli import main; sys.exit(main())"]


def test_replayed_and_recorded_sample_gives_the_same_figures(tmp_path, start_process, ros_isolated):
    rec = start_process([sys.executable, "-m", "hybrid_sim.nodes.recorder_node", "--ros-args",
                         "-p", f"bag_dir:={tmp_path}", "-p", "name:=rec", "-p", "use_sim_time:=true",
                         "-p", "chunk_duration_s:=0.2", "-p", "discovery_period_s:=0.1"], name="recorder")
    # the replay waits for the recorder's subscriptions, and at the end for its acknowledgements
    rep = start_process([*CLI, "replay", str(SAMPLE), "--rate", "1", "--clock", "--wait-subscribers", "30"],
                        name="replay")
    assert rep.wait(120.0) == 0, rep.output()
    assert rec.stop(signal.SIGINT, timeout_s=20) == 0, rec.output()
    bag = tmp_path / "rec"
    assert (bag / "metadata.yaml").is_file(), rec.output()

    a = analyze_bag(SAMPLE)
    b = analyze_bag(bag)
    assert b.message_counts["/powertrain/joint_states"] == a.message_counts["/powertrain/joint_states"]
    for key in ("duration_s", "distance_m", "fuel_g", "soc_start", "soc_end", "speed_error_max_mps",
                "speed_error_rms_mps", "kinematic_residual_max_rad_s", "energy_residual_rel", "gear_ratio_i"):
        assert getattr(b, key) == getattr(a, key), key
    assert b.vehicle == a.vehicle == "prius_gen2"
    # regimes (unstamped): log time = receive time on the replayed /clock, mapped through the joint
    # states' log times; what is left is the recorder's callback jitter (a few periods when the
    # machine is quiet, more under heavy load): each entry within 20 periods
    assert set(b.regime_time_s) == set(a.regime_time_s) and b.regime_count == a.regime_count
    assert sum(b.regime_time_s.values()) == pytest.approx(b.duration_s, abs=1e-9)
    for name, t in a.regime_time_s.items():
        assert b.regime_time_s[name] == pytest.approx(t, abs=0.2 * a.regime_count[name] + 1e-9), name
