#!/usr/bin/env python3
"""Micro-experiment: the CPU a Dask worker process's other threads (its event loop, monitors and
statistical profiler) take while a task runs: three UDDS points at 10 ms in one task, the worker
process's CPU time against the task thread's own, with ``distributed.worker.profile.enabled`` on
and off in alternating rounds (a fresh LocalCluster each). Runs under ``python -m
hybrid_sim.isolation`` (loopback only).

    python -m hybrid_sim.isolation python benchmarks/experiments/sweep_worker_threads.py [WORKERS [STRATEGY]]
"""

from __future__ import annotations

import sys


def three_points(inputs: dict) -> tuple[float, float, float]:
    """(process CPU, this thread's CPU, wall) of three runs of the point, s."""
    import time

    from hybrid_sim.sweep.point import run_point

    p0, t0, w0 = time.process_time(), time.thread_time(), time.perf_counter()
    for _ in range(3):
        run_point(0, "threads", inputs)
    return time.process_time() - p0, time.thread_time() - t0, time.perf_counter() - w0


def main() -> None:
    import dask
    from distributed import Client, LocalCluster

    workers = int(sys.argv[1]) if len(sys.argv) > 1 else 1
    inputs = {"vehicle": "prius_gen4", "cycle": "udds", "dt": 0.01, "strategy": sys.argv[2] if len(sys.argv) > 2 else None}
    for enabled in (True, False, True, False):
        with dask.config.set({"distributed.worker.profile.enabled": enabled}):
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                                   dashboard_address=None)
            client = Client(cluster)
            client.submit(three_points, inputs, pure=False).result()  # the kernels loaded
            results = [f.result() for f in [client.submit(three_points, inputs, pure=False) for _ in range(workers)]]
            client.close()
            cluster.close()
        for process, thread, wall in results:
            print(f"profiler {'on ' if enabled else 'off'}: process CPU {process:.3f} s, task thread {thread:.3f} s, "
                  f"other threads {process - thread:.3f} s ({(process - thread) / thread * 100:.1f} %), wall {wall:.3f} s")


if __name__ == "__main__":
    main()
