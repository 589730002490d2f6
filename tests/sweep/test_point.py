"""One sweep point without Dask: its row (inputs, figures, one-line errors) and its optional bag,
whose analysis (``hybrid-sim analyze``) gives the row's fuel and distance."""

from __future__ import annotations

from pathlib import Path

import pytest

from hybrid_sim.sweep.point import figures, run_point


@pytest.fixture(scope="module")
def trace(tmp_path_factory) -> str:
    from hybrid_sim.cycles import load_cycle

    c = load_cycle("udds").window(20.0, 45.0)
    path = tmp_path_factory.mktemp("trace") / "trace.csv"
    path.write_text("time_s,speed_mps\n" + "".join(f"{float(t)!r},{float(v)!r}\n" for t, v in zip(c.time_s, c.speed_mps)))
    return str(path)


def inputs(trace: str, **kw) -> dict:
    return {"vehicle": "prius_gen4", "cycle": trace, "strategy": None, "soc0": None, "dt": 0.01, **kw}


def test_figures_flatten_dict_figures() -> None:
    row = figures({"vehicle": "v", "cycle": "c", "fuel_g": 1.5, "regime_time_s": {"EV_LAUNCH": 2.0}, "wall_s": 3.0,
                   "dt_s": 0.01})
    assert row == {"fuel_g": 1.5, "regime_time_s.EV_LAUNCH": 2.0}


def test_a_point_with_a_bag_matches_its_analysis(trace: str, tmp_path: Path) -> None:
    from hybrid_sim.analysis import analyze_bag

    row = run_point(3, "abc", inputs(trace, **{"vehicle.mass_kg": 1450.0}), bag_dir=str(tmp_path))
    assert row["status"] == "ok", row["error"]
    assert (row["index"], row["point_id"], row["vehicle.mass_kg"]) == (3, "abc", 1450.0)
    res = analyze_bag(tmp_path / "abc")
    assert res.fuel_g == pytest.approx(row["fuel_g"], rel=1e-6)
    assert res.distance_m == pytest.approx(row["distance_m"], rel=1e-6)
    assert res.soc_end == pytest.approx(row["soc_end"], rel=1e-6)
    # the bag records the point's own parameter set (the override included) and its strategy
    from hybrid_sim.analysis.metrics import recorded_vehicle
    from hybrid_sim.analysis.series import load_run

    assert res.vehicle_source == "bag record" and res.strategy == "rule"
    assert recorded_vehicle(load_run(tmp_path / "abc")).vehicle.mass_kg == 1450.0


@pytest.mark.parametrize("extra, needle", [
    ({"vehicle.mass_kg": -5}, "ParameterError: "),
    ({"vehicle.no_such_key": 1.0}, "no_such_key"),
    ({"dt": 0.003}, "must divide the control period"),
    ({"strategy": "foo"}, "foo"),
    ({"vehicle": "no_such_vehicle"}, "no_such_vehicle"),
])
def test_a_bad_point_is_an_error_row(trace: str, extra: dict, needle: str) -> None:
    row = run_point(0, "bad", inputs(trace, **extra))
    assert row["status"] == "error"
    assert needle in row["error"] and "\n" not in row["error"]
    assert "fuel_g" not in row and row["wall_s"] >= 0.0
    for key, value in extra.items():
        assert row[key] == value


def test_a_row_says_when_and_where_its_point_ran(trace: str) -> None:
    import os
    import socket
    import time

    before = time.time()
    row = run_point(0, "when", inputs(trace))
    after = time.time()
    assert row["status"] == "ok", row["error"]
    assert before <= row["started_unix_s"] <= after - row["wall_s"] + 1e-3
    assert row["worker"] == f"{socket.gethostname()}:{os.getpid()}"
