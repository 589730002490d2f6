"""Imported once by the embedded cluster's fork server, before it forks the workers
(``runner.WORKER_PRELOAD``): hybrid_sim, its compiled closed loop and the kernels loaded from numba's
cache by one short point. Each forked worker starts with them in memory, so that its first point
does not import the package and load the cache itself (docs/sweep.md, "The cluster"; the times in
benchmarks/README.md)."""

from hybrid_sim.sweep.point import run_point

WARM_UP_INPUTS = {"vehicle": "prius_gen4", "cycle": "accel_0_100", "dt": 0.01}
"""The point run at import: the 48 s 0-100 km/h scenario at 10 ms, the code path of every sweep point."""

run_point(0, "warm-up", WARM_UP_INPUTS)  # never raises: a failure is its row's error, and the points report their own
