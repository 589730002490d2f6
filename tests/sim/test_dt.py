"""The physics step of headless runs (``dt_s``, ``--dt``): a 10 ms step agrees with the node's 1 ms
on every shipped cycle, within 0.01 % in fuel, final SOC and the regime sequence (the licence for
``--dt 0.01`` in batch work), and invalid steps are refused with one line.

Eight whole cycles (four at each step; about 10-25 s each on 2 shared cores): marked ``slow``.
"""

from __future__ import annotations


import pytest

from hybrid_sim.cycles import CYCLE_NAMES
from hybrid_sim.sim.headless import run_headless, steps_per_period

pytestmark = pytest.mark.filterwarnings("ignore::hybrid_sim.model.params.ParameterWarning")  # plausibility notes

AGREEMENT = 1e-4  # 0.01 %
VEHICLE = "prius_gen4"


@pytest.mark.slow
@pytest.mark.parametrize("cycle", sorted(CYCLE_NAMES))
def test_10ms_step_agrees_with_1ms(cycle: str) -> None:
    fine = run_headless(VEHICLE, cycle, dt_s=0.001)
    coarse = run_headless(VEHICLE, cycle, dt_s=0.01)
    f, c = fine.summary, coarse.summary
    assert f["dt_s"] == 0.001 and c["dt_s"] == 0.01
    assert f["fuel_g"] > 0.0
    assert abs(c["fuel_g"] - f["fuel_g"]) <= AGREEMENT * f["fuel_g"], (c["fuel_g"], f["fuel_g"])
    assert abs(c["soc_end"] - f["soc_end"]) <= AGREEMENT * f["soc_end"], (c["soc_end"], f["soc_end"])
    assert abs(c["distance_m"] - f["distance_m"]) <= AGREEMENT * f["distance_m"]
    # the regime sequence at the control instants: the same length, and at most 0.01 % of the
    # instants in another regime
    assert len(coarse.regimes) == len(fine.regimes)
    differ = sum(1 for a, b in zip(fine.regimes, coarse.regimes) if a != b)
    assert differ <= AGREEMENT * len(fine.regimes), f"{differ} of {len(fine.regimes)} control instants differ"


def test_the_step_is_a_whole_fraction_of_the_control_period() -> None:
    assert steps_per_period(0.001) == 10
    assert steps_per_period(0.01) == 1
    assert steps_per_period(0.0005) == 20
    assert steps_per_period(0.002) == 5
    for bad in (0.003, 0.02, 0.0, -0.001, float("nan"), float("inf"), 1e-7):
        with pytest.raises(ValueError, match="dt"):
            steps_per_period(bad)


def test_cli_dt(tmp_path) -> None:
    import json
    import subprocess
    import sys

    cli = [sys.executable, "-c", "import sys; from hybrid_sim.cli import main; sys.exit(main())", "run", "--headless"]
    ok = subprocess.run([*cli, "--json", "--dt", "0.01", "--cycle", "udds", "--window", "0", "20"],
                        capture_output=True, text=True, timeout=120)
    assert ok.returncode == 0, ok.stderr
    assert json.loads(ok.stdout)["dt_s"] == 0.01
    bad = subprocess.run([*cli, "--dt", "0.003"], capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2
    assert bad.stderr.strip().splitlines() == [
        "hybrid-sim run: error: --dt: dt 0.003 s must divide the control period 0.01 s into whole steps of whole ns"]
