"""Running a sweep on Dask distributed: one task per point (``run_point``), each finished point
stored as it arrives, the table and the plot written at the end (docs/sweep.md, "The cluster")."""

from __future__ import annotations

import logging
import multiprocessing
import os
import sys
import threading
import time
import uuid
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hybrid_sim.sweep.point import STATUS_ERROR, TIMING_KEYS, error_text, run_point
from hybrid_sim.sweep.spec import PlotSpec, Point, SweepSpec
from hybrid_sim.sweep.table import load_points, save_point, write_table

DEFAULT_FIGURE = "fuel_l_per_100km"
"""The figure plotted when the spec and the command line name none."""

CLOSE_TIMEOUT_S = 30.0
"""How long closing the client and the embedded cluster may take."""

WORKER_WAIT_S = 60.0
"""How long a sweep on an external scheduler waits for its first worker."""

WORKER_PRELOAD = ("distributed", "hybrid_sim.sweep.worker_preload")
"""What the embedded cluster's fork server imports before it forks the workers."""

EMBEDDED_CONFIG = {"distributed.worker.profile.enabled": False}
"""Dask settings of the embedded cluster: no statistical profiler in the workers. It samples the
task's thread every 10 ms for a dashboard this cluster does not start, and took a few percent of a
worker's CPU during a point (measured: benchmarks/README.md)."""


@dataclass
class SweepOutcome:
    rows: list[dict[str, Any]]  # every point of the spec, in spec order (finished ones only)
    ran: int  # points run by this call
    skipped: int  # points found finished in the output folder
    errors: int
    workers: int
    wall_s: float
    parquet: Path | None = None
    csv: Path | None = None
    plot: Path | None = None
    interrupted: bool = False
    missing: list[int] = field(default_factory=list)  # indices of points without a row


def _costs(points: list[Point]) -> dict[str, float]:
    """A rough cost of each point by id, to start the longest first (a shorter tail on several
    workers): the cycle's duration (the controller's 100 Hz dominates), a little more for finer
    steps. Each distinct cycle is loaded once; one that does not load costs 0 (it fails fast on its
    worker)."""
    from hybrid_sim.cycles import load_cycle

    durations: dict[Any, float] = {}
    costs = {}
    for point in points:
        cycle = point.inputs["cycle"]
        if cycle not in durations:
            try:
                durations[cycle] = load_cycle(cycle).duration_s
            except Exception:  # noqa: BLE001 - the point's own run reports it
                durations[cycle] = 0.0
        dt = point.inputs.get("dt") or 0.001
        costs[point.point_id] = durations[cycle] * (1.0 + 0.0005 / dt)
    return costs


def _start_fork_server() -> bool:
    """Start multiprocessing's fork server with WORKER_PRELOAD imported (in its own process, beside
    this one's start of the cluster), for the embedded cluster's nannies to fork warm workers from;
    False where the platform has no fork server. A server already running in this process (an
    earlier sweep's) is used as it is: its workers see the environment of its start."""
    if "forkserver" not in multiprocessing.get_all_start_methods():
        return False
    from multiprocessing import forkserver

    multiprocessing.get_context("forkserver").set_forkserver_preload(list(WORKER_PRELOAD))
    forkserver.ensure_running()
    return True


def _client(scheduler: str | None, workers: int | None, forked: bool = False):
    """(client, cluster or None, worker count); ``forked``: the embedded cluster's nannies fork
    their workers from the fork server (``_start_fork_server``)."""
    import dask
    from distributed import Client, LocalCluster

    if scheduler is not None:
        client = Client(scheduler, timeout="30s")
        try:
            client.wait_for_workers(1, timeout=WORKER_WAIT_S)
        except Exception:
            client.close()
            raise
        return client, None, len(client.scheduler_info()["workers"])
    n = workers or os.cpu_count() or 1
    # loopback only; no dashboard, and the scheduler's HTTP endpoint (always started) on a free port
    # rather than 8787, which another cluster on the machine may hold
    method = {"distributed.worker.multiprocessing-method": "forkserver"} if forked else {}
    # the nannies keep the settings for their workers; the method is read when a nanny starts its
    # worker, so a restarted one is spawned
    with dask.config.set({**EMBEDDED_CONFIG, **method}):
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                               dashboard_address=None, scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
                               silence_logs=logging.ERROR)
    return Client(cluster), cluster, n


def _close(client, cluster) -> None:
    """Close the client and the embedded cluster; a close that fails or times out (workers still
    busy, e.g. after Ctrl-C) is reported, not raised: the finished rows are already stored."""
    for closing in (client, cluster):
        if closing is None:
            continue
        try:
            closing.close(timeout=CLOSE_TIMEOUT_S)
        except (Exception, KeyboardInterrupt) as exc:  # noqa: BLE001
            print(f"hybrid-sim sweep: warning: closing {type(closing).__name__}: {type(exc).__name__}", file=sys.stderr)


def run_sweep(spec: SweepSpec, out: str | Path, *, scheduler: str | None = None, workers: int | None = None,
              progress: bool = True, retry_failed: bool = False, bag: bool | None = None,
              plot: PlotSpec | None = None) -> SweepOutcome:
    """Run every point of ``spec`` not already finished in ``out``; write the table and the plot.

    ``scheduler``: the address of an existing Dask scheduler (default: an embedded LocalCluster of
    ``workers`` processes, default one per core). ``retry_failed``: re-run stored error rows too.
    ``bag``: record a bag per point under OUT/bags (default: the spec's ``bag``).
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    stored = load_points(out)
    done = {pid for pid, row in stored.items() if not (retry_failed and row.get("status") == STATUS_ERROR)}
    todo = [p for p in spec.points if p.point_id not in done]
    t0 = time.perf_counter()
    forked = bool(todo) and scheduler is None and _start_fork_server()  # first: it loads beside the rest
    costs = _costs(todo)
    todo.sort(key=lambda p: costs[p.point_id], reverse=True)
    bag_dir = str(out / "bags") if (spec.bag if bag is None else bag) else None
    n_workers, interrupted, ran = 0, False, 0
    closing = None  # the embedded cluster's shut-down, while the table and the plot are written
    if todo:
        from distributed import as_completed
        from tqdm import tqdm

        client, cluster, n_workers = _client(scheduler, workers, forked)
        run_id = uuid.uuid4().hex[:8]
        bar = tqdm(total=len(todo), unit="pt", desc=f"sweep ({n_workers} workers)", disable=not progress,
                   file=sys.stderr, dynamic_ncols=True)
        errors = 0
        try:
            futures = {client.submit(run_point, p.index, p.point_id, p.inputs, bag_dir,
                                     key=f"hybrid-sim-point-{p.point_id}-{run_id}"): p for p in todo}
            for future in as_completed(futures):
                point = futures[future]
                try:
                    row = future.result()
                except Exception as exc:  # noqa: BLE001 - the worker died or the task was lost
                    row = {"point_id": point.point_id, "index": point.index, "status": STATUS_ERROR,
                           "error": error_text(exc), **point.inputs, **dict.fromkeys(TIMING_KEYS)}
                save_point(out, row)
                stored[point.point_id] = row
                ran += 1
                errors += row["status"] == STATUS_ERROR
                bar.update(1)
                if errors:
                    bar.set_postfix(errors=errors)
        except KeyboardInterrupt:
            interrupted = True
        finally:
            bar.close()
            if interrupted or sys.exc_info()[0] is not None:
                _close(client, cluster)
            else:
                closing = threading.Thread(target=_close, args=(client, cluster), name="hybrid_sim sweep close")
                closing.start()
    rows = [stored[p.point_id] for p in spec.points if p.point_id in stored]
    outcome = SweepOutcome(
        rows=rows, ran=ran, skipped=len(spec.points) - len(todo),
        errors=sum(r["status"] == STATUS_ERROR for r in rows), workers=n_workers,
        wall_s=time.perf_counter() - t0, interrupted=interrupted,
        missing=[p.index for p in spec.points if p.point_id not in stored])
    try:
        if rows:
            outcome.parquet, outcome.csv = write_table(rows, spec.input_keys, out)
            chosen = plot or spec.plot or default_plot(spec)
            if chosen is not None:
                from hybrid_sim.sweep.plot import plot_sweep

                outcome.plot = plot_sweep(rows, chosen.figure, chosen.x, out / f"{chosen.figure}.png",
                                          by=chosen.by, swept=spec.swept)
    finally:
        if closing is not None:
            closing.join()
    return outcome


def default_plot(spec: SweepSpec) -> PlotSpec | None:
    """Fuel economy against the first swept input, by the second (None when nothing is swept)."""
    if not spec.swept:
        return None
    return PlotSpec(DEFAULT_FIGURE, spec.swept[0], spec.swept[1] if len(spec.swept) > 1 else None)
