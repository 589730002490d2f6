"""``hybrid-sim analyze`` (table, --json, --report) and ``hybrid-sim export --csv`` on foreign bags."""

from __future__ import annotations

import csv
import json
import struct
import subprocess
import sys
from pathlib import Path

import pytest

from hybrid_sim.interface import topics as T
from hybrid_sim.cli import main as cli

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "analysis"))
from synthetic_bag import write_synthetic_bag  # noqa: E402


CLI = [sys.executable, "-c", "import sys; from hybrid_sim.cli import main; sys.exit(main())"]


@pytest.fixture(scope="module")
def bag(tmp_path_factory):
    path = tmp_path_factory.mktemp("cli") / "run"
    return path, write_synthetic_bag(path, duration_s=8.0, residual_rad_s=0.02)


def test_json_output(bag, capsys):
    path, exp = bag
    assert cli(["analyze", str(path), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["distance_m"] == pytest.approx(exp.distance_m, rel=1e-9)
    assert d["fuel_g"] == pytest.approx(exp.fuel_g, rel=1e-12)
    assert d["kinematic_residual_max_rad_s"] == pytest.approx(0.02, abs=1e-9)
    assert d["regime_time_s"] == pytest.approx(exp.regime_time_s, abs=1e-9)
    assert d["soc_end"] == pytest.approx(exp.soc_end, abs=1e-7)


def test_table_output(bag, capsys):
    path, exp = bag
    assert cli(["analyze", str(path)]) == 0
    out = capsys.readouterr().out
    assert f"{exp.distance_m / 1000:.4f} km" in out
    assert f"{exp.fuel_g:.2f} g" in out
    assert "regime: cruise" in out and "kinematic residual" in out


def test_bare_mcap_file(bag, capsys):
    path, exp = bag
    mcap = next(path.glob("*.mcap"))
    assert cli(["analyze", str(mcap), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["fuel_g"] == pytest.approx(exp.fuel_g, rel=1e-12)


def test_error_is_one_line_exit_2_without_traceback(tmp_path):
    bad = tmp_path / "broken.mcap"
    bad.write_bytes(b"\x89MCAP0\r\n" + b"\x00" * 10)
    p = subprocess.run([*CLI, "analyze", str(bad)], capture_output=True, text=True)
    assert p.returncode == 2
    assert p.stdout == ""
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "broken.mcap" in lines[0] and "Traceback" not in p.stderr


def _png_size(path: Path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    w, h = struct.unpack(">II", data[16:24])
    return w, h


def test_report_renders(bag, tmp_path, capsys):
    path, _ = bag
    out = tmp_path / "report"
    assert cli(["analyze", str(path), "--report", str(out)]) == 0
    assert "report.html" in capsys.readouterr().out
    from hybrid_sim.analysis.report import PLOTS

    for name in PLOTS:
        png = out / f"{name}.png"
        assert png.is_file(), name
        w, h = _png_size(png)
        assert 600 <= w <= 2000 and 250 <= h <= 1500, (name, w, h)
        assert png.stat().st_size > 10_000, name  # not a blank canvas
    page = (out / "report.html").read_text()
    assert page.count("data:image/png;base64,") == len(PLOTS)
    assert "<img" in page and 'src="http' not in page  # self-contained


def test_export_csv(bag, tmp_path, capsys):
    path, exp = bag
    out = tmp_path / "csv"
    assert cli(["export", str(path), "--csv", str(out)]) == 0
    files = {p.name for p in out.glob("*.csv")}
    assert files == {t.strip("/").replace("/", "__") + ".csv" for t in T.TOPIC_TYPES if t not in T.RECORD_TOPICS}  # synthetic: no record
    with open(out / "powertrain__joint_states.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == exp.counts[T.JOINT_STATES]
    assert rows[0]["name[3]"] == "mg2"
    last = rows[-1]
    assert float(last["velocity[3]"]) == pytest.approx(4.113 * float(last["velocity[4]"]), rel=1e-12)
    assert int(rows[5]["header.stamp.sec"]) * 10**9 + int(rows[5]["header.stamp.nanosec"]) == int(rows[5]["log_time_ns"])
    with open(out / "powertrain__odometry.csv", newline="") as fh:
        odo = list(csv.DictReader(fh))
    assert float(odo[-1]["pose.pose.position.x"]) == pytest.approx(exp.distance_m, rel=1e-12)
    with open(out / "controller__regime.csv", newline="") as fh:
        assert [r["data"] for r in csv.DictReader(fh)] == ["ev", "hybrid", "cruise", "regen"]
    with open(out / "diagnostics.csv", newline="") as fh:
        diag = list(csv.DictReader(fh))
    assert len(diag) == exp.counts[T.DIAGNOSTICS]
    assert diag[-1]["status[0].name"] == "powertrain/ledger"
    assert diag[-1]["status[0].values[20].key"] == "residual_j"


def test_export_error(tmp_path):
    p = subprocess.run([*CLI, "export", str(tmp_path / "none"), "--csv", str(tmp_path / "o")], capture_output=True, text=True)
    assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1


def test_allow_truncated_flag(bag, tmp_path):
    path, _ = bag
    data = next(path.glob("*.mcap")).read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: int(len(data) * 0.7)])
    p = subprocess.run([*CLI, "analyze", str(cut), "--json"], capture_output=True, text=True)
    assert p.returncode == 2 and "--allow-truncated" in p.stderr
    p = subprocess.run([*CLI, "analyze", str(cut), "--json", "--allow-truncated"], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    d = json.loads(p.stdout)
    assert d["truncated"] is True and 0 < d["duration_s"] < 8.0
    assert "truncated file read up to its last complete chunk" in p.stderr
