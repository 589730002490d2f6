"""``hybrid-sim sweep`` on real Dask clusters: the embedded LocalCluster (one worker process per
core), an external ``dask scheduler`` with two ``dask worker`` processes on loopback, and one
worker; the same table from each (figures identical whatever the number of workers), error rows
for invalid points, resume, Parquet = CSV, the plot. No mock: every point is a real headless run
(a 30 s trace at a 10 ms step). Runs inside the project's network isolation (``bash tools/test``).
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from hybrid_sim.sweep import load_spec, run_sweep
from hybrid_sim.sweep.table import PARQUET_NAME
from hybrid_sim.sweep.point import TIMING_KEYS

CLI = [sys.executable, "-c", "import sys; from hybrid_sim.cli import main; sys.exit(main())", "sweep"]

SPEC = """\
base: {cycle: trace.csv, dt: 0.01}
grid:
  vehicle.mass_kg: [1300, 1600, -5]
  vehicle: [prius_gen2, prius_gen4]
points:
  - {vehicle: prius_gen4, soc0: 0.5}
  - {vehicle: prius_gen4, cycle: no_such_cycle}
plot: {figure: fuel_l_per_100km, x: vehicle.mass_kg, by: vehicle}
"""


def read_table(out: Path) -> list[dict]:
    """The rows of a sweep's Parquet table, as a reader of the results would load them."""
    import pyarrow.parquet as pq

    return pq.read_table(out / PARQUET_NAME).to_pylist()


@pytest.fixture(scope="module")
def spec_file(tmp_path_factory) -> Path:
    from hybrid_sim.cycles import load_cycle

    folder = tmp_path_factory.mktemp("spec")
    c = load_cycle("udds").window(20.0, 50.0)  # a launch, a cruise and a stop
    rows = "".join(f"{float(t)!r},{float(v)!r}\n" for t, v in zip(c.time_s, c.speed_mps))
    (folder / "trace.csv").write_text("time_s,speed_mps\n" + rows)
    (folder / "sweep.yaml").write_text(SPEC)
    return folder / "sweep.yaml"


def comparable(rows: list[dict]) -> list[dict]:
    """The rows without the timing columns (the only ones that depend on the machine)."""
    return [{k: v for k, v in r.items() if k not in TIMING_KEYS} for r in rows]


@pytest.fixture(scope="module")
def embedded(spec_file: Path, tmp_path_factory):
    out = tmp_path_factory.mktemp("embedded")
    outcome = run_sweep(load_spec(spec_file), out, progress=False)
    return out, outcome


def test_embedded_default_runs_every_point(embedded) -> None:
    out, outcome = embedded
    import os

    assert outcome.workers == (os.cpu_count() or 1)
    assert outcome.ran == 8 and outcome.skipped == 0 and not outcome.interrupted
    rows = read_table(out)
    assert [r["index"] for r in rows] == list(range(8))
    status = [r["status"] for r in rows]
    assert status == ["ok", "ok", "ok", "ok", "error", "error", "ok", "error"]
    # invalid parameter values fail in the model's validation, one line naming the parameter
    assert "vehicle.mass_kg' = -5 must be > 0" in rows[4]["error"]
    assert rows[4]["vehicle.mass_kg"] == -5 and rows[4]["fuel_g"] is None
    assert "no_such_cycle" in rows[7]["error"] and "\n" not in rows[7]["error"]
    ok = [r for r in rows if r["status"] == "ok"]
    for r in ok:
        assert r["error"] is None
        assert r["duration_s"] == pytest.approx(30.0)
        assert r["fuel_g"] > 0 and r["distance_m"] > 200 and math.isfinite(r["mpg_us"])
        assert r["regime_time_s.POWER_SPLIT"] >= 0.0 and r["dt"] == 0.01
    # a heavier car burns more on the same trace
    assert rows[2]["fuel_g"] > rows[0]["fuel_g"] and rows[3]["fuel_g"] > rows[1]["fuel_g"]
    assert rows[6]["soc0"] == 0.5 and rows[6]["soc_start"] == pytest.approx(0.5)
    assert rows[6]["vehicle.mass_kg"] is None  # not overridden: the vehicle's own mass
    assert (out / "fuel_l_per_100km.png").stat().st_size > 10_000


def test_csv_holds_the_parquet_table(embedded) -> None:
    import pyarrow.csv as pcsv

    out, _ = embedded
    parquet = read_table(out)
    csv = pcsv.read_csv(out / "results.csv").to_pylist()
    assert len(csv) == len(parquet)
    assert list(csv[0]) == list(parquet[0])
    for a, b in zip(parquet, csv):
        assert a["point_id"] == b["point_id"]
        assert a["fuel_g"] == b["fuel_g"] or (a["fuel_g"] is None and b["fuel_g"] is None)


def test_one_worker_and_resume_give_the_same_table(embedded, spec_file: Path, tmp_path: Path) -> None:
    out0, _ = embedded
    spec = load_spec(spec_file)
    out = tmp_path / "resumed"
    first = run_sweep(spec, out, workers=1, progress=False)
    assert (first.ran, first.skipped, first.workers) == (8, 0, 1)
    assert comparable(read_table(out)) == comparable(read_table(out0))
    done = run_sweep(spec, out, progress=False)  # nothing left: no cluster started
    assert (done.ran, done.skipped, done.workers) == (0, 8, 0)
    for index in (0, 3):  # an interrupted sweep: two finished points lost
        (out / "points" / f"{spec.points[index].point_id}.json").unlink()
    again = run_sweep(spec, out, workers=1, progress=False, retry_failed=True)
    assert (again.ran, again.skipped) == (5, 3)  # the two lost points and the three error rows
    assert comparable(read_table(out)) == comparable(read_table(out0))


def test_external_scheduler_with_two_workers_gives_the_same_table(embedded, spec_file: Path, tmp_path: Path,
                                                                  start_process, find_executable) -> None:
    import time

    from distributed import Client

    dask = find_executable("dask")
    address_file = tmp_path / "scheduler.json"
    scheduler = start_process([dask, "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                               "--scheduler-file", str(address_file)], name="dask-scheduler")
    deadline = time.monotonic() + 60.0
    while not address_file.exists() and scheduler.returncode is None and time.monotonic() < deadline:
        time.sleep(0.05)
    assert address_file.exists(), scheduler.output()
    address = json.loads(address_file.read_text())["address"]
    assert address.startswith("tcp://127.0.0.1:")
    workers = [start_process([dask, "worker", "--scheduler-file", str(address_file), "--nthreads", "1",
                              "--nworkers", "1", "--no-dashboard", "--host", "127.0.0.1",
                              "--local-directory", str(tmp_path / f"w{k}")], name=f"dask-worker-{k}")
               for k in range(2)]
    with Client(address, timeout="30s") as client:
        client.wait_for_workers(2, timeout=120)
        assert len(client.scheduler_info()["workers"]) == 2
    out = tmp_path / "external"
    r = subprocess.run([*CLI, str(spec_file), "--out", str(out), "--scheduler", address, "--quiet"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 1, r.stderr  # some points failed (their rows say why)
    assert "8 (8 run on 2 workers" in r.stdout
    assert "failed   3" in r.stdout
    out0, _ = embedded
    assert comparable(read_table(out)) == comparable(read_table(out0))
    # both workers ran points: every point is one task
    with Client(address, timeout="30s") as client:
        executed = client.run(lambda dask_worker: dask_worker.state.executed_count)
    assert len(executed) == 2 and sum(executed.values()) == 8 and min(executed.values()) >= 1, executed
    assert all(w.returncode is None for w in workers), [w.output() for w in workers]


def test_embedded_workers_are_forked_with_the_package_loaded_and_no_profiler() -> None:
    """The embedded cluster's workers come from the fork server, which imported hybrid_sim and ran a
    warm-up point before forking them: not children of this process (a nanny's spawned worker is).
    They run without Dask's statistical profiler."""
    import os

    from hybrid_sim.sweep import runner

    forked = runner._start_fork_server()
    assert forked  # Linux has a fork server
    client, cluster, n = runner._client(None, 2, forked)
    try:
        loaded = client.run(lambda dask_worker: ("hybrid_sim.sweep.worker_preload" in sys.modules, os.getppid(),
                                                 "profile" in dask_worker.periodic_callbacks))
    finally:
        runner._close(client, cluster)
    assert n == 2 and len(loaded) == 2
    assert all(preloaded for preloaded, _, _ in loaded.values()), loaded
    assert all(parent != os.getpid() for _, parent, _ in loaded.values()), loaded
    assert not any(profiling for _, _, profiling in loaded.values()), loaded
