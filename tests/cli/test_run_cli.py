"""``hybrid-sim run``: headless summary, bag output, one-line errors with exit code 2."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

CLI = [sys.executable, "-c", "import sys; from hybrid_sim.cli import main; sys.exit(main())", "run"]


def run(*args: str, timeout: float = 120.0) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*CLI, *args], capture_output=True, text=True, timeout=timeout)


def test_headless_reverse_summary():
    r = run("--headless", "--quiet", "--cycle", "reverse", "--vehicle", "prius_gen2")
    assert r.returncode == 0, r.stderr
    out = r.stdout
    for needle in ("distance", "fuel economy", "SOC start / end", "speed error", "transitions", "REVERSE"):
        assert needle in out
    line = next(x for x in out.splitlines() if x.startswith("regime: REVERSE"))
    assert float(line.split()[2]) > 10.0  # seconds spent reversing


def test_headless_json_window():
    r = run("--headless", "--json", "--cycle", "udds", "--vehicle", "prius_gen4", "--window", "0", "30")
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    assert s["duration_s"] == pytest.approx(30.0)
    from hybrid_sim.cycles import load_cycle

    assert s["distance_m"] == pytest.approx(load_cycle("udds").window(0, 30).distance_m, rel=0.03)
    assert 0.0 < s["speed_error_max_mps"] < 0.894
    assert set(s["regime_time_s"]) == {"EV_LAUNCH", "ENGINE_START", "POWER_SPLIT", "MG1_LOCKED", "MAX_POWER",
                                       "REGEN_BRAKING", "REVERSE"}


@pytest.mark.parametrize(("option", "chunk_compression"), [((), "zstd"), (("--bag-compression", "lz4"), "lz4")])
def test_headless_out_writes_a_bag(tmp_path: Path, option: tuple[str, ...], chunk_compression: str):
    bag = tmp_path / "run1"
    r = run("--headless", "--quiet", "--cycle", "udds", "--vehicle", "prius_gen2", "--window", "0", "25", "--out", str(bag),
            *option)
    assert r.returncode == 0, r.stderr
    assert (bag / "metadata.yaml").is_file() and (bag / "run1_0.mcap").is_file()
    from mcap.reader import make_reader

    counts: dict[str, int] = {}
    with open(bag / "run1_0.mcap", "rb") as f:
        reader = make_reader(f)
        for _schema, channel, _msg in reader.iter_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
        summary = reader.get_summary()
    assert summary is not None and {c.compression for c in summary.chunk_indexes} == {chunk_compression}
    n = 25 * 100 + 1  # one state set and one command per control period
    for topic in ("/clock", "/powertrain/joint_states", "/powertrain/battery", "/powertrain/torque_cmd",
                  "/controller/target_speed", "/controller/demand"):
        assert counts[topic] == n, topic
    assert 1 <= counts["/controller/regime"] < 10  # published on change only


def test_headless_out_records_the_run_strategy(tmp_path: Path):
    """`run --strategy ecms --out` records the settings it ran with, not the default rule strategy;
    `analyze --json` reports it."""
    import yaml

    from hybrid_sim.bag.metadata import read_metadata_yaml
    from hybrid_sim.bag.record import CONTROLLER_KEY

    bag = tmp_path / "ecms"
    r = run("--headless", "--quiet", "--strategy", "ecms", "--cycle", "udds", "--window", "0", "5", "--out", str(bag))
    assert r.returncode == 0, r.stderr
    controller = yaml.safe_load(read_metadata_yaml(bag).custom_data[CONTROLLER_KEY])
    assert controller["energy"]["strategy"] == "ecms"
    analyzed = subprocess.run([*CLI[:-1], "analyze", "--json", str(bag)], capture_output=True, text=True, timeout=120)
    assert analyzed.returncode == 0, analyzed.stderr
    assert json.loads(analyzed.stdout)["strategy"] == "ecms"


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--cycle", "udds"], "hybrid-sim demo"),                         # no --headless
        (["--headless", "--cycle", "nope"], "no such cycle or file"),
        (["--headless", "--vehicle", "prius_gen9"], "prius_gen9"),
        (["--headless", "--soc0", "2"], "--soc0"),
        (["--headless", "--bag-compression", "lz4"], "--bag-compression is for --out"),
    ],
)
def test_errors_are_one_line_exit_2(args, needle):
    r = run(*args)
    assert r.returncode == 2
    lines = [x for x in r.stderr.splitlines() if x.strip() and "Warning" not in x and "return params" not in x]
    assert len(lines) == 1 and needle in lines[0], r.stderr
    assert "Traceback" not in r.stderr


def test_bad_csv_line_named(tmp_path: Path):
    p = tmp_path / "bad.csv"
    p.write_text("time_s,speed_mps\n0,0\n1,2\n1,3\n")
    r = run("--headless", "--cycle", str(p))
    assert r.returncode == 2 and "line 4" in r.stderr and "Traceback" not in r.stderr


def test_headless_run_freezes_its_imports_and_keeps_the_collector_on():
    """`run --headless` pauses the cyclic collector during its imports and freezes what they made
    (gc.freeze), so later collections skip numba's objects; the collector is on again after."""
    code = ("import gc, json, sys; from hybrid_sim.cli import main; "
            "rc = main(['run', '--headless', '--quiet', '--json', '--cycle', 'udds', '--window', '0', '2']); "
            "print(json.dumps([rc, gc.get_freeze_count(), gc.isenabled()]))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    rc, frozen, enabled = json.loads(r.stdout.splitlines()[-1])
    assert rc == 0 and enabled is True
    assert frozen > 50_000  # numba's and numpy's set-up
